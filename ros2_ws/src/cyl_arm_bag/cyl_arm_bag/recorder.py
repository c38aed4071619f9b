"""Recording live topics of an rclpy node into a BagWriter, as rosbag2's recorder does.

Topics are discovered from the graph every `polling_interval` seconds; each is subscribed raw
(the middleware's CDR bytes are written as received) with a QoS that matches all of its
publishers (reliable / transient_local only if every publisher offers it), and the
publishers' offered QoS and type hash go into the bag. A message's `log_time` is its receive
time (the node's ROS time when `use_sim_time` is set), `publish_time` its source time.
"""

import re
import threading
import time

from cyl_arm_bag import definitions
from cyl_arm_bag import qos as qos_format


RECORD_DEPTH = 10_000  # far deeper than rosbag2's 10: a Python callback lags a lockstep loop


def is_hidden(topic):
    """Topics with a name component starting with `_` (and service event topics)."""
    return any(part.startswith('_') for part in topic.split('/') if part)


class Recorder:
    """Subscribes to `topics` (None: every topic) on `node` and writes them into `writer`.

    `include` / `exclude`: regexes of topic names to record / not to record (when `topics` is
    None). Hidden topics are skipped unless `include_hidden_topics`. A topic enters the bag
    once it has a publisher (so that the subscription matches its QoS); requested topics that
    do not exist yet are waited for. The node may already be spinning in another thread.
    """

    def __init__(self, node, writer, topics=None, include=None, exclude=None,
                 include_hidden_topics=False, polling_interval=0.1, callback_group=None):
        self._node = node
        self._writer = writer
        self._requested = None if topics is None else [self._absolute(t) for t in topics]
        self._include = re.compile(include) if include else None
        self._exclude = re.compile(exclude) if exclude else None
        self._include_hidden = include_hidden_topics
        self._callback_group = callback_group
        self._subscriptions = {}
        # the timer's discovery may run in a spinning thread while the first one runs here:
        # unserialized, both would subscribe to a topic and every message would be written twice
        self._discovery_lock = threading.Lock()
        self._logger = node.get_logger()
        with self._discovery_lock:  # a first tick waits until the timer is known
            self._timer = node.create_timer(polling_interval, self._discover,
                                            callback_group=callback_group)
        self._discover()

    def _absolute(self, topic):
        if topic.startswith('/'):
            return topic
        namespace = self._node.get_namespace().rstrip('/')
        return f'{namespace}/{topic}'

    @property
    def subscribed_topics(self):
        return list(self._subscriptions)

    @property
    def all_subscribed(self):
        return self._requested is not None and set(self._requested) <= set(self._subscriptions)

    def _wanted(self, topic):
        if self._requested is not None:
            return topic in self._requested
        if self._include is not None and not self._include.search(topic):
            return False
        if self._exclude is not None and self._exclude.search(topic):
            return False
        return self._include_hidden or not is_hidden(topic)

    def _discover(self):
        with self._discovery_lock:
            if self._timer is not None:
                self._discover_new_topics()

    def _discover_new_topics(self):
        for topic, types in self._node.get_topic_names_and_types():
            if topic in self._subscriptions or not self._wanted(topic) or not types:
                continue
            infos = self._node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            if len(types) > 1:
                self._logger.warning(
                    f"Topic '{topic}' has several types {types}; recording '{types[0]}'")
            self._subscribe(topic, types[0], infos)
        if self.all_subscribed:
            self._logger.info('All requested topics are subscribed. Stopping discovery...')
            self._stop_discovery()

    def _subscribe(self, topic, type_name, infos):
        try:
            message_class = definitions.message_class(type_name)
        except (ValueError, ModuleNotFoundError):
            self._logger.warning(f"Unknown message type '{type_name}' of topic '{topic}'")
            self._subscriptions[topic] = None
            return
        offers = [qos_format.from_rclpy(info.qos_profile) for info in infos]
        type_hash = next((str(i.topic_type_hash) for i in infos
                          if str(getattr(i, 'topic_type_hash', '')).startswith('RIHS01_')),
                         None)
        self._writer.add_topic(topic, type_name, offers, type_description_hash=type_hash)
        request = qos_format.request_for_offers(offers)
        request['depth'] = RECORD_DEPTH
        self._subscriptions[topic] = self._node.create_subscription(
            message_class, topic, lambda data, info: self._write(topic, data, info),
            qos_format.to_rclpy(request), raw=True, callback_group=self._callback_group)
        self._logger.info(f"Subscribed to topic '{topic}'")

    def _receive_time(self, info):
        clock = self._node.get_clock()
        if getattr(clock, 'ros_time_is_active', False):
            return clock.now().nanoseconds
        return info.get('received_timestamp') or time.time_ns()

    def _write(self, topic, data, info):
        log_time = self._receive_time(info)
        self._writer.write(topic, data, log_time, info.get('source_timestamp') or log_time)

    def _stop_discovery(self):
        if self._timer is not None:
            self._node.destroy_timer(self._timer)
            self._timer = None

    def stop(self):
        """Stop discovering and receiving (the writer stays open)."""
        with self._discovery_lock:
            self._stop_discovery()
        for subscription in self._subscriptions.values():
            if subscription is not None:
                self._node.destroy_subscription(subscription)
        self._subscriptions = {topic: None for topic in self._subscriptions}
