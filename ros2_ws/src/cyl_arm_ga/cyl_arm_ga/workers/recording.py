"""Recording workers' episodes into a bag without lagging their lockstep loop.

The bag Recorder is executor-driven: one callback per executor round is far slower than the
sim + smc loop produces messages on a loaded machine, and once its queue is full the loop's
reliable writers stall (workers make no progress mid-episode). A tap instead
takes every message (raw CDR bytes, with the middleware's receive and source timestamps)
straight from the subscriptions of a node of its own that no executor spins, whenever it is
drained: by the caller's episode loop (the optimizer) or by a thread of its own (compare).
"""

import collections
import itertools
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import ParameterEvent
import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_bag import qos as qos_format
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import match_counts
from cyl_arm_interface.topics import READERS_IN_STATUS
from cyl_arm_interface.topics import RECORDER_QOS
from cyl_arm_interface.topics import SIM_STATUS
from cyl_arm_interface.topics import SMC_REFERENCE
from cyl_arm_interface.topics import SMC_SLIDING_SURFACE
from cyl_arm_interface.topics import SMC_TRACKING_ERROR
from cyl_arm_interface.topics import STATUS_QOS


# What a bag records of each worker (relative to the worker's namespace).
WORKER_TOPICS = {
    JOINT_STATES: JointState,
    COMMANDS: Float64MultiArray,
    SMC_REFERENCE: JointState,
    SMC_TRACKING_ERROR: JointState,
    SMC_SLIDING_SURFACE: JointState,
    SIM_STATUS: DiagnosticStatus,
}
# Volatile: the tap wants what is published from now on, not the last state kept for late
# joiners; deep enough for a whole 20000-step episode between two drains.
TAP_QOS = RECORDER_QOS
MATCH_TIMEOUT = 10.0  # s for every tapped topic's writer to be matched with the tap
# A worker reads two of its own topics (its smc the states, its sim the commands), so a
# writer's count of readers that includes the tap is at least one more. Without this floor,
# a tap whose process has not yet discovered the smc's reader takes the sim's count of one
# (the smc alone) for its own, and under load a recording can start late and miss states.
WORKER_OWN_READERS = {JOINT_STATES: 1, COMMANDS: 1}
DRAIN_PERIOD = 0.002  # s between two drains of the drain thread
# The smc answers each state with one command, so a complete recording holds at least as
# many states as commands, less the one state a command may answer from before `open`.
STATES_BEFORE_OPEN = 1

_tap_numbers = itertools.count(1)


class WorkerTap:
    """Records the topics of the workers in `namespaces` (and optionally /parameter_events,
    where every gain change shows) into `bag`, a thread-safe BagWriter.

    `open(spin_once, logger)` waits until the tap and the writers are matched, registers
    the topics with their publishers' QoS and starts recording; then either call `drain()`
    from the episode loop, or pass `threaded=True` to drain from a thread. `close()` ends it.
    """

    def __init__(self, context, bag, namespaces, *, parameter_events=False):
        self.bag = bag
        self.node = rclpy.create_node(
            f'_worker_tap_{os.getpid()}_{next(_tap_numbers)}', context=context,
            start_parameter_services=False, enable_rosout=False)
        self.topics = {f'{ns.rstrip("/")}/{name}': message_class for ns in namespaces
                       for name, message_class in WORKER_TOPICS.items()}
        if parameter_events:
            self.topics['/parameter_events'] = ParameterEvent
        self.subscriptions = {topic: self.node.create_subscription(
            message_class, topic, lambda _: None, TAP_QOS, raw=True)
            for topic, message_class in self.topics.items()}
        # The writers' half of the match, from the workers' latest sim/status and smc/status
        # (their last word, transient local): each tapped topic's status and count key.
        self.readers_in_status = {
            f'{ns.rstrip("/")}/{topic}': (f'{ns.rstrip("/")}/{status}', key)
            for ns in namespaces for topic, (status, key) in READERS_IN_STATUS.items()}
        self.fewest_readers = {  # the tap and the worker's own reader of the topic
            f'{ns.rstrip("/")}/{topic}': 1 + WORKER_OWN_READERS.get(topic, 0)
            for ns in namespaces for topic in READERS_IN_STATUS}
        self.status_subscriptions = {topic: self.node.create_subscription(
            DiagnosticStatus, topic, lambda _: None, STATUS_QOS)
            for topic in sorted({status for status, _ in self.readers_in_status.values()})}
        self._counts = {}  # status topic -> its newest match counts
        self.recorded = collections.Counter()  # topic -> messages written into the bag
        self._answers = [(f'{ns.rstrip("/")}/{JOINT_STATES}', f'{ns.rstrip("/")}/{COMMANDS}')
                         for ns in namespaces]
        self._logger = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None

    def matched(self):
        """True once every topic has a publisher (the tap's half of the match)."""
        return all(s.get_publisher_count() > 0 for s in self.subscriptions.values())

    def unseen(self):
        """The worker topics whose writer does not yet say it is matched with as many
        readers as this process's graph knows of, the tap's among them, and at least the tap
        and the worker's own reader (the writers' half).
        /parameter_events has no such count; its writers are the same processes, whose
        discovery of the tap these topics show."""
        for topic, subscription in self.status_subscriptions.items():
            with subscription.handle:
                while (message := subscription.handle.take_message(
                        DiagnosticStatus, False)) is not None:
                    self._counts.setdefault(topic, {}).update(match_counts(message[0]))
        return [topic for topic, (status, key) in self.readers_in_status.items()
                if self._counts.get(status, {}).get(key, 0)
                < max(self.node.count_subscribers(topic), self.fewest_readers[topic])]

    def open(self, spin_once, logger, *, threaded=False, timeout=MATCH_TIMEOUT):
        """Wait (serving the caller's executor with `spin_once(timeout_sec)`) until both
        halves are matched, then record: a writer sends a volatile reader only what it
        writes after it knows the reader. What came while matching (a transient-local
        publisher's last sample) is not recorded: the bag holds the episodes from now on."""
        self._logger = logger
        deadline = time.monotonic() + timeout
        while ((not self.matched() or self.unseen())
               and time.monotonic() < deadline):
            spin_once(timeout_sec=0.05)
        if not self.matched():
            logger.warning('recording: not every worker topic has a publisher')
        elif unseen := self.unseen():
            logger.warning(f'recording: the writers of {", ".join(unseen)} did not say they '
                           f'see the recorder within {timeout:g} s; their first messages '
                           f'may be missing')
        self._take_all(lambda topic, raw, info: None)
        for topic, message_class in self.topics.items():
            self._register(topic, message_class)
        if threaded:
            self._thread = threading.Thread(target=self._run, name='worker_tap', daemon=True)
            self._thread.start()

    def _register(self, topic, message_class):
        infos = self.node.get_publishers_info_by_topic(topic)
        type_hash = next((str(i.topic_type_hash) for i in infos
                          if str(getattr(i, 'topic_type_hash', '')).startswith('RIHS01_')),
                         None)
        type_name = f'{message_class.__module__.split(".")[0]}/msg/{message_class.__name__}'
        self.bag.add_topic(topic, type_name,
                           [qos_format.from_rclpy(i.qos_profile) for i in infos],
                           type_description_hash=type_hash)

    def _run(self):
        while not self._stop.wait(DRAIN_PERIOD):
            self.drain()

    def drain(self):
        """Write every message that arrived since the last drain; returns how many."""
        return self._take_all(self._write)

    def _write(self, topic, raw, info):
        received = info.get('received_timestamp') or time.time_ns()
        self.bag.write(topic, raw, received, info.get('source_timestamp') or received)
        self.recorded[topic] += 1

    def _take_all(self, handle_message):
        taken = 0
        with self._lock:
            for topic, subscription in self.subscriptions.items():
                with subscription.handle:
                    while True:
                        message = subscription.handle.take_message(self.topics[topic], True)
                        if message is None:
                            break
                        handle_message(topic, *message)
                        taken += 1
        return taken

    def states_missing(self):
        """The workers' state topics that hold fewer states than the commands answering
        them: states still on their way (a starved reader's transport drops messages, and a
        reliable writer sends them again only after its next heartbeat, seconds later)."""
        return [states for states, commands in self._answers
                if self.recorded[commands] > self.recorded[states] + STATES_BEFORE_OPEN]

    def drain_until_quiet(self, quiet=0.3, limit=10.0):
        """Drain until nothing new arrives for `quiet` seconds (an episode's tail) and no
        command is recorded without its state, for `limit` seconds at most."""
        deadline = time.monotonic() + limit
        last = time.monotonic()
        while time.monotonic() < deadline and (time.monotonic() - last < quiet
                                               or self.states_missing()):
            if self.drain():
                last = time.monotonic()
            time.sleep(0.02)
        if (missing := self.states_missing()) and self._logger is not None:
            self._logger.warning(
                f'recording: {", ".join(missing)} still lacks states that commands answered '
                f'after {limit:g} s; the bag misses them')

    def close(self):
        """Stop the drain thread, write what is left and destroy the tap's node."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        try:
            self.drain()
        finally:
            self.node.destroy_node()
