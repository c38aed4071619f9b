"""`ros2 topic hz TOPIC`: the receiving rate, printed about once a second as ros2topic does."""

import argparse
import math
import threading

import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.qos import qos_profile_sensor_data

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.topic import message_class


DESCRIPTION = 'Print the average receiving rate to screen'
DEFAULT_WINDOW_SIZE = 10000


def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be a positive integer')
    return value


def add_arguments(parser):
    parser.description = (
        'Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the '
        'receiving rate on subscription, which might be affected by platform resources and '
        "QoS configuration, and may not exactly match the publisher's rate.")
    parser.add_argument(
        'topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument(
        '--window', '-w', dest='window_size', type=positive_int, default=DEFAULT_WINDOW_SIZE,
        metavar='WINDOW',
        help='window size, in # of messages, for calculating rate '
             f'(default: {DEFAULT_WINDOW_SIZE})')
    parser.add_argument(
        '--filter', dest='filter_expr', default=None, metavar='EXPR',
        help='only measure messages matching the specified Python expression')
    parser.add_argument(
        '--wall-time', dest='use_wtime', default=False, action='store_true',
        help='calculates rate using wall time which can be helpful when clock is not '
             'published during simulation')
    graph.add_arguments(parser)


class TopicHz:
    """Receive times of the last `window_size` messages and their statistics (in ns)."""

    def __init__(self, clock, window_size, filter_fn=None):
        self.lock = threading.Lock()
        self.clock = clock
        self.window_size = window_size
        self.filter_fn = filter_fn
        self.last_printed_tn = 0
        self.msg_t0 = -1
        self.msg_tn = 0
        self.times = []

    def callback(self, msg):
        if self.filter_fn is not None and not self.filter_fn(msg):
            return
        with self.lock:
            now = self.clock.now().nanoseconds
            if now == 0:  # ROS time reset (e.g. a simulator started over)
                if self.times:
                    print('time has reset, resetting counters')
                    self.times = []
                return
            if self.msg_t0 < 0 or self.msg_t0 > now:
                self.msg_t0 = now
                self.msg_tn = now
                self.times = []
            else:
                self.times.append(now - self.msg_tn)
                self.msg_tn = now
            if len(self.times) > self.window_size:
                self.times.pop(0)

    def statistics(self):
        """(rate, min, max, std dev, window) once a second, None in between."""
        if not self.times:
            return None
        if self.last_printed_tn == 0:
            self.last_printed_tn = self.msg_tn
            return None
        if self.msg_tn < self.last_printed_tn + 1e9:
            return None
        with self.lock:
            n = len(self.times)
            mean = sum(self.times) / n
            rate = 1.0 / mean if mean > 0.0 else 0
            std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.times) / n)
            self.last_printed_tn = self.msg_tn
            return rate, min(self.times), max(self.times), std_dev, n

    def print_hz(self):
        stats = self.statistics()
        if stats is None:
            return
        rate, min_delta, max_delta, std_dev, window = stats
        print('average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %s'
              % (rate * 1e9, min_delta * 1e-9, max_delta * 1e-9, std_dev * 1e-9, window))


def main(args):
    filter_fn = None
    if args.filter_expr:
        code = compile(args.filter_expr, '<filter>', 'eval')
        filter_fn = lambda m: eval(code, {}, {'m': m})  # noqa: E731
    with graph.DirectNode(args, spin_time=0.0) as node:
        message_type = message_class(args, node, args.topic_name, args.spin_time,
                                     blocking=True)
        if message_type is None:  # interrupted while waiting
            return 0
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()
        hz = TopicHz(clock, args.window_size, filter_fn)
        node.create_subscription(
            message_type, args.topic_name, hz.callback, qos_profile_sensor_data)
        while rclpy.ok():
            rclpy.spin_once(node.node, timeout_sec=0.1)
            hz.print_hz()
    return 0
