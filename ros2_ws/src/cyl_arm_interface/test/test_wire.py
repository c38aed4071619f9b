"""cyl_arm_interface.wire against rmw_fastrtps's own serialization: the bytes packed for a
JointState and a Float64MultiArray are exactly what an rclpy publisher of the same message
puts on the wire (received raw over real DDS), rclpy reads them as that message, and what
unpack reads back is what was packed; a layout unpack does not read says None."""

import math
import time

import pytest
import rclpy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from cyl_arm_interface.wire import JointStateWire
from cyl_arm_interface.wire import pack_float64_array
from cyl_arm_interface.wire import unpack_float64_array


pytestmark = pytest.mark.ros  # messages received over real DDS


NAMES = ['theta1', 'q2', 'q3']
POSITION = (0.1, -2.5e-300, math.pi)
VELOCITY = (-0.0, 1e300, 7.0)
EFFORT = (math.inf, -math.inf, 3.25)
STAMP_NS = 4_000_123_456_789
RECEIVE_TIMEOUT = 20.0
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def joint_state(names=NAMES, position=POSITION, velocity=VELOCITY, effort=EFFORT,
                stamp_ns=STAMP_NS, frame_id=''):
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity),
                     effort=list(effort))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.header.frame_id = frame_id
    return msg


def command(values, labels):
    msg = Float64MultiArray(data=list(values))
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=7)
                      for label in labels]
    msg.layout.data_offset = 5
    return msg


@pytest.fixture(scope='module')
def wire_node():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('wire_test', context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def received_raw(node, message, topic):
    """The bytes a raw subscription receives when an rclpy publisher sends `message`."""
    received = []
    subscription = node.create_subscription(type(message), topic, received.append, QOS,
                                            raw=True)
    publisher = node.create_publisher(type(message), topic, QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + RECEIVE_TIMEOUT
    try:
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        publisher.publish(message)
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)
        node.destroy_publisher(publisher)
        node.destroy_subscription(subscription)
    assert received, f'no {topic} message came back within {RECEIVE_TIMEOUT} s'
    return received[0]


def test_a_packed_joint_state_is_the_bytes_rmw_fastrtps_sends(wire_node):
    wire = JointStateWire(NAMES)
    packed = wire.pack(STAMP_NS, POSITION, VELOCITY, EFFORT)
    assert packed == received_raw(wire_node, joint_state(), 'wire_test/joint_states')
    assert deserialize_message(packed, JointState) == joint_state()


def test_a_position_only_joint_state_as_the_smc_s_diagnostics(wire_node):
    wire = JointStateWire(NAMES, fields=('position',))
    packed = wire.pack(STAMP_NS, POSITION)
    expected = joint_state(velocity=(), effort=())
    assert packed == received_raw(wire_node, expected, 'wire_test/diagnostics')
    assert wire.unpack(packed) == (STAMP_NS, (POSITION,))


def test_unpack_reads_back_what_was_packed():
    wire = JointStateWire(NAMES)
    for stamp in (0, 1, 999_999_999, 1_000_000_000, STAMP_NS):
        assert wire.unpack(wire.pack(stamp, POSITION, VELOCITY, EFFORT)) == (
            stamp, (POSITION, VELOCITY, EFFORT))


def test_unpack_says_none_for_a_layout_it_does_not_read():
    wire = JointStateWire(NAMES)
    others = [joint_state(names=['q2', 'theta1', 'q3']), joint_state(frame_id='base'),
              joint_state(effort=()), joint_state(names=['theta1', 'q2', 'q4'])]
    for other in others:
        # serialize_message's buffer can be longer than the CDR (its estimate): cut it to
        # what a raw subscription would receive, the length of our own layout when equal
        data = serialize_message(other)
        assert wire.unpack(data[:wire.size]) is None, other
        assert wire.unpack(data) is None, other
    big_endian = b'\x00\x00' + wire.pack(0, POSITION, VELOCITY, EFFORT)[2:]
    assert wire.unpack(big_endian) is None
    assert wire.unpack(b'') is None


def test_a_packed_command_is_the_bytes_rmw_fastrtps_sends(wire_node):
    for label in ('theta1,q2,q3@0', 'theta1,q2,q3@4000123456789', 'ab', 'abc'):
        packed = pack_float64_array((1.5, -2.0, 1e-310), label)
        expected = Float64MultiArray(data=[1.5, -2.0, 1e-310])
        expected.layout.dim = [MultiArrayDimension(label=label, size=3, stride=3)]
        assert packed == received_raw(wire_node, expected, 'wire_test/commands'), label
        assert deserialize_message(packed, Float64MultiArray) == expected
        assert unpack_float64_array(packed) == ((1.5, -2.0, 1e-310), label)


@pytest.mark.parametrize('labels', [[], [''], ['x'], ['theta1,q2,q3@12', 'second'],
                                    ['abc', 'defgh', 'ij']])
@pytest.mark.parametrize('values', [(), (1.0,), (1.0, 2.0, 3.0), tuple(range(7))])
def test_any_little_endian_float64_multi_array_is_read(values, labels):
    data = serialize_message(command([float(v) for v in values], labels))
    assert unpack_float64_array(data) == (tuple(float(v) for v in values),
                                          labels[0] if labels else None)


def test_a_command_not_read_says_none():
    packed = pack_float64_array((1.0, 2.0, 3.0), 'theta1,q2,q3@5')
    assert unpack_float64_array(b'\x00\x00' + packed[2:]) is None  # big endian
    assert unpack_float64_array(packed[:-1]) is None  # cut short
    assert unpack_float64_array(packed[:6]) is None
    assert unpack_float64_array(b'') is None
