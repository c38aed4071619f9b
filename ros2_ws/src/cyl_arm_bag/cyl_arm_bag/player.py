"""Replaying a bag on an rclpy node with its recorded timing, as `ros2 bag play` does.

Each topic is republished, as the recorded bytes, with a publisher of the recorded type and
the QoS its recorded publishers offered (rclcpp's default when they disagree or none was
recorded). Messages are paced on their receive time (`log_time`): a message recorded `t`
seconds after the start goes out `t / rate` seconds after playback starts, pauses excluded.
With `clock_hz` the bag time is also published on `/clock` (rosgraph_msgs/Clock) at that rate.
"""

import threading
import time

from cyl_arm_bag import definitions
from cyl_arm_bag import qos as qos_format


_POLL = 0.05  # s: how soon a pause or stop takes effect while waiting for a message


class Player:
    """Plays the messages of a BagReader through `node`.

    `topics`: only these topics; `remap`: {recorded name: published name};
    `start_offset` (s) skips the start of the bag; `delay` (s) waits before each pass;
    `start_paused` waits for `resume()` (or `toggle_paused()`) before the first message;
    `qos_overrides`: {recorded topic name: profile dict} offered instead of the recorded QoS.
    """

    def __init__(self, node, reader, rate=1.0, loop=False, topics=None, start_offset=0.0,
                 delay=0.0, clock_hz=None, remap=None, start_paused=False,
                 qos_overrides=None):
        if rate <= 0:
            raise ValueError('rate must be positive')
        self._node = node
        self._reader = reader
        self._rate = float(rate)
        self._loop = loop
        self._start_offset_ns = int(start_offset * 1e9)
        self._delay = float(delay)
        self._clock_hz = clock_hz
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._anchor = None  # (monotonic s, bag time ns at that instant) while playing
        self._paused_at = None  # bag time ns while paused (None: running)
        if start_paused:
            # paused before a publisher exists: a SPACE (or resume()) that comes as soon as
            # a subscriber sees them resumes, it does not pause a player that never started
            self.pause()
        self._publishers = {}
        remap = remap or {}
        for topic in reader.topics:
            if topics is not None and topic.name not in topics:
                continue
            message_class = definitions.message_class(topic.type)
            offer = (qos_overrides or {}).get(topic.name) or qos_format.offer_for_recorded(
                topic.offered_qos_profiles)
            self._publishers[topic.name] = node.create_publisher(
                message_class, remap.get(topic.name, topic.name), qos_format.to_rclpy(offer))
        self._clock_publisher = None
        if clock_hz:
            from rclpy.qos import QoSProfile
            from rclpy.qos import ReliabilityPolicy
            from rosgraph_msgs.msg import Clock
            self._clock_type = Clock
            # rclcpp::ClockQoS, which rclpy's and rclcpp's time sources subscribe with
            self._clock_publisher = node.create_publisher(
                Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))

    @property
    def topics(self):
        return list(self._publishers)

    def all_matched(self):
        """True when every topic's publisher has a subscription (start paused, wait for this,
        then resume, and no message is lost to discovery)."""
        return all(p.get_subscription_count() for p in self._publishers.values())

    # -- controls (any thread) ----------------------------------------------------------------

    def stop(self):
        """Make `play` return."""
        self._stop.set()

    @property
    def is_paused(self):
        return self._paused_at is not None

    def pause(self):
        with self._lock:
            if self._paused_at is None:
                self._paused_at = self._bag_time_unlocked() or 0
                self._node.get_logger().info('Pausing play.')

    def resume(self):
        with self._lock:
            if self._paused_at is not None:
                if self._anchor is not None:
                    self._anchor = (time.monotonic(), self._paused_at)
                self._paused_at = None
                self._node.get_logger().info('Resuming play.')

    def toggle_paused(self):
        if self.is_paused:
            self.resume()
        else:
            self.pause()

    def bag_time(self):
        """The current playback time in bag time (ns), None when not playing."""
        with self._lock:
            return self._bag_time_unlocked()

    def _bag_time_unlocked(self):
        if self._anchor is None:
            return None
        if self._paused_at is not None:
            return self._paused_at
        started, bag_ns = self._anchor
        return bag_ns + int((time.monotonic() - started) * self._rate * 1e9)

    # -- playing ------------------------------------------------------------------------------

    def play(self):
        """Publish the bag (again and again with `loop`); returns the number of messages sent."""
        clock_thread = None
        if self._clock_publisher is not None:
            clock_thread = threading.Thread(target=self._publish_clock, daemon=True)
            clock_thread.start()
        sent = 0
        try:
            while not (self._delay and self._stop.wait(self._delay)):
                if self._stop.is_set():
                    break
                sent += self._play_once()
                if not self._loop:
                    break
        finally:
            with self._lock:
                self._anchor = None
            self._wait_for_acks()
            if clock_thread is not None:
                self._stop.set()
                clock_thread.join()
        return sent

    def _play_once(self):
        start_ns = self._reader.metadata.starting_time + self._start_offset_ns
        with self._lock:
            self._anchor = (time.monotonic(), start_ns)
            if self._paused_at is not None:
                self._paused_at = start_ns
        sent = 0
        for message in self._reader.messages(topics=list(self._publishers),
                                             start_time=start_ns):
            if not self._wait_until(message.log_time):
                break
            self._publishers[message.topic].publish(message.data)
            sent += 1
        return sent

    def _wait_until(self, stamp):
        """Sleep until the bag time reaches `stamp`; False if stopped meanwhile."""
        while not self._stop.is_set():
            if self.is_paused:
                self._stop.wait(_POLL)
                continue
            remaining = (stamp - self.bag_time()) / 1e9 / self._rate
            if remaining <= 0:
                return True
            self._stop.wait(min(remaining, _POLL))
        return False

    def _publish_clock(self):
        period = 1.0 / self._clock_hz
        while not self._stop.wait(period):
            stamp = self.bag_time()
            if stamp is not None:
                message = self._clock_type()
                message.clock.sec, message.clock.nanosec = divmod(stamp, 10**9)
                self._clock_publisher.publish(message)

    def _wait_for_acks(self, timeout_s=1.0):
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        for publisher in self._publishers.values():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))

    def destroy(self):
        for publisher in self._publishers.values():
            self._node.destroy_publisher(publisher)
        if self._clock_publisher is not None:
            self._node.destroy_publisher(self._clock_publisher)
        self._publishers = {}
        self._clock_publisher = None
