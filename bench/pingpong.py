"""The transport baseline of figure 3: a plain rclpy publish/subscribe ping-pong.

Two processes, each one default rclpy node spun by an executor:

    python bench/pingpong.py pong --executor single            # answers every ping
    python bench/pingpong.py ping --executor single --count 2000 --repeats 5

`ping` publishes on `bench/ping`, `pong` answers each one on `bench/pong` (relative names:
`--namespace` keeps concurrent pairs apart), and `ping` sends the next one from its pong
callback: one round trip per exchange, the same shape as one lockstep control step. The
messages are those of the step (`--messages lockstep`, the default): a sensor_msgs/JointState
with the three joint names and three positions, velocities and efforts out, a
std_msgs/Float64MultiArray of three values back; `--messages float64` sends a
Float64MultiArray both ways. Reliable QoS, depth 10, volatile, default nodes: the plainest
form, none of the nodes' own QoS choices. `ping` prints one JSON line: the round-trip time in
microseconds of each repeat (`count` exchanges after `warmup` untimed ones).

`--wire objects` (the default) publishes and receives rclpy message objects; `--wire raw`
sends the same two messages as CDR bytes packed once (cyl_arm_interface.wire, the bytes the
lockstep nodes send: the JointState as the sim writes it, the command with its stamp
label) and subscribes raw, nobody reading what arrives: the transport alone, the limit of
any loop that exchanges these two messages over rclpy.
"""

import argparse
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_interface.topics import command_label
from cyl_arm_interface.topics import STATE_WIRE
from cyl_arm_interface.wire import pack_float64_array


QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
PING_TYPES = {'lockstep': JointState, 'float64': Float64MultiArray}


def ping_message(messages, wire):
    if wire == 'raw':
        if messages == 'lockstep':
            return STATE_WIRE.pack(0, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
        return pong_message(wire)
    if messages == 'lockstep':
        return JointState(name=['theta1', 'q2', 'q3'], position=[0.0] * 3, velocity=[0.0] * 3,
                          effort=[0.0] * 3)
    return Float64MultiArray(data=[0.0] * 3)


def pong_message(wire):
    if wire == 'raw':
        return pack_float64_array((0.0,) * 3, command_label(0))
    return Float64MultiArray(data=[0.0] * 3)


def make_executor(name, context):
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


class Pong:
    def __init__(self, node, messages, wire):
        self.publisher = node.create_publisher(Float64MultiArray, 'bench/pong', QOS)
        self.subscription = node.create_subscription(
            PING_TYPES[messages], 'bench/ping', self.ping_callback, QOS, raw=wire == 'raw')
        self.answer = pong_message(wire)

    def ping_callback(self, msg):
        self.publisher.publish(self.answer)


class Ping:
    def __init__(self, node, messages, wire):
        self.node = node
        self.publisher = node.create_publisher(PING_TYPES[messages], 'bench/ping', QOS)
        self.subscription = node.create_subscription(
            Float64MultiArray, 'bench/pong', self.pong_callback, QOS, raw=wire == 'raw')
        self.message = ping_message(messages, wire)
        self.left = 0
        self.done = None

    def matched(self):
        return (self.publisher.get_subscription_count() > 0
                and self.subscription.get_publisher_count() > 0)

    def exchange(self, executor, count, timeout=60.0):
        """`count` round trips; returns the mean time of one, in seconds."""
        self.left = count
        self.done = Future()
        start = time.perf_counter()
        self.publisher.publish(self.message)
        executor.spin_until_future_complete(self.done, timeout_sec=timeout)
        if not self.done.done():
            raise RuntimeError(f'ping-pong stalled with {self.left} of {count} exchanges left')
        return (time.perf_counter() - start) / count

    def pong_callback(self, msg):
        self.left -= 1
        if self.left <= 0:
            self.done.set_result(True)
            return
        self.publisher.publish(self.message)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('role', choices=('ping', 'pong'))
    parser.add_argument('--executor', choices=('single', 'events'), default='single')
    parser.add_argument('--count', type=int, default=2000)
    parser.add_argument('--warmup', type=int, default=200)
    parser.add_argument('--repeats', type=int, default=5,
                        help='rounds to time; 0: one round per line read on stdin')
    parser.add_argument('--messages', choices=tuple(PING_TYPES), default='lockstep',
                        help='lockstep: JointState out, Float64MultiArray back (the step)')
    parser.add_argument('--wire', choices=('objects', 'raw'), default='objects',
                        help='objects: rclpy messages; raw: CDR bytes, subscriptions raw')
    parser.add_argument('--namespace', default='/', help='of the node and its topics')
    parser.add_argument('--match-timeout', type=float, default=30.0)
    args = parser.parse_args(argv)

    rclpy.init()
    node = rclpy.create_node(f'bench_{args.role}', namespace=args.namespace)
    # Every entity exists before the node is added (the EventsExecutor only sees those).
    make_role = Pong if args.role == 'pong' else Ping
    role = make_role(node, args.messages, args.wire)
    executor = make_executor(args.executor, node.context)
    executor.add_node(node)
    try:
        if args.role == 'pong':
            # What executor.spin() does; the EventsExecutor's own spin() processes nothing in
            # this Jazzy build (bench/README.md), its spin_once() works.
            while rclpy.ok(context=node.context):
                executor.spin_once(timeout_sec=0.1)
            return 0
        ping = role
        deadline = time.monotonic() + args.match_timeout
        while not ping.matched():
            if time.monotonic() > deadline:
                print(json.dumps({'error': 'no pong matched'}), flush=True)
                return 1
            executor.spin_once(timeout_sec=0.05)
        # Matching is not symmetric in time: let the pong side see us too.
        settle = time.monotonic() + 0.5
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        ping.exchange(executor, args.warmup)
        if args.repeats > 0:
            round_trips = [ping.exchange(executor, args.count) * 1e6
                           for _ in range(args.repeats)]
            print(json.dumps({'executor': args.executor, 'wire': args.wire,
                              'count': args.count,
                              'round_trip_us': round_trips}), flush=True)
            return 0
        # --repeats 0: one round per line on stdin (so that a caller can interleave rounds
        # with its own measurements), until stdin closes.
        print(json.dumps({'ready': True}), flush=True)
        for _ in sys.stdin:
            round_trip = ping.exchange(executor, args.count) * 1e6
            print(json.dumps({'round_trip_us': round_trip}), flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
