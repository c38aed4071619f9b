"""`ros2 bag record | info | play | reindex` as processes over DDS on localhost.

The talker (JointState and Float64MultiArray at 50 Hz) is an rclpy node of the test's own
context; `ros2 bag` always runs as its own process. What it records is read back with the
independent `rosbags` library (strict about metadata.yaml and CDR lengths) and with
`mcap_ros2` (decodes with the bag's `ros2msg` schemas).
"""

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

from mcap_ros2.reader import read_ros2_messages
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_bag import BagWriter


ROS2 = shutil.which('ros2') or os.path.join(os.path.dirname(sys.executable), 'ros2')
JOINTS = '/joint_states'
COMMANDS = '/effort_controller/commands'
TYPES = {JOINTS: 'sensor_msgs/msg/JointState', COMMANDS: 'std_msgs/msg/Float64MultiArray'}
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
HISTORY_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def joint_state(i):
    return JointState(name=['theta1', 'q2'], position=[float(i), -0.5 * i],
                      velocity=[0.25 * i, 1.0], effort=[])


def command(i, width=2):
    return Float64MultiArray(data=[float(i)] + [0.5 * i] * (width - 1))


class Talker:
    """Publishes joint_state(i) and command(i) at 50 Hz from a node of the test's context."""

    def __init__(self, context, width=2):
        self.node = rclpy.create_node('talker', context=context)
        self.joints = self.node.create_publisher(JointState, JOINTS, 10)
        self.commands = self.node.create_publisher(Float64MultiArray, COMMANDS, 10)
        self.count = 0
        self.width = width
        self.node.create_timer(0.02, self.tick_callback)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def tick_callback(self):
        self.joints.publish(joint_state(self.count))
        self.commands.publish(command(self.count, self.width))
        self.count += 1

    def stop(self):
        if self.executor is not None:
            self.executor.shutdown()
            self.thread.join(5)
            self.node.destroy_node()
            self.executor = None


@pytest.fixture
def talker(ros_context):
    node = None

    def start(width=2):
        nonlocal node
        node = Talker(ros_context, width)
        return node
    yield start
    if node is not None:
        node.stop()


def record(processes, output_lines, bag, *options, seconds=2.0):
    """`ros2 bag record` the talker's topics for `seconds` after subscribing, then SIGINT."""
    recorder = processes.start([ROS2, 'bag', 'record', '-o', str(bag), JOINTS, COMMANDS,
                                *options])
    output = output_lines(recorder)
    for topic in (JOINTS, COMMANDS):
        assert output.wait_for(f"Subscribed to topic '{topic}'"), output.text()
    time.sleep(seconds)
    return recorder, output


def read_with_rosbags(bag):
    """{topic: [index of each message]} and {topic: (type, count)}, read with rosbags."""
    found = {JOINTS: [], COMMANDS: []}
    with RosbagsReader(bag) as reader:
        connections = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        for connection, _, data in reader.messages():
            message = TYPESTORE.deserialize_cdr(data, connection.msgtype)
            if connection.topic == JOINTS:
                i = int(message.position[0])
                assert message.position.tolist() == joint_state(i).position.tolist()
                assert message.velocity.tolist() == joint_state(i).velocity.tolist()
                assert list(message.name) == ['theta1', 'q2']
            else:
                i = int(message.data[0])
                assert message.data.tolist() == command(i, len(message.data)).data.tolist()
            found[connection.topic].append(i)
    return found, connections


def assert_contiguous(indices):
    assert indices and indices == list(range(indices[0], indices[0] + len(indices)))


class Listener:
    """Subscribes to both topics in the test's context; keeps (publish time ns, index)."""

    def __init__(self, context):
        self.node = rclpy.create_node('listener', context=context)
        self.received = {JOINTS: [], COMMANDS: []}
        # transient local, as the player's overridden offer (see play)
        self.node.create_subscription(JointState, JOINTS, self.joints_callback, HISTORY_QOS)
        self.node.create_subscription(Float64MultiArray, COMMANDS, self.commands_callback,
                                      HISTORY_QOS)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def joints_callback(self, message, info):
        i = int(message.position[0])
        assert list(message.position) == list(joint_state(i).position)
        self.received[JOINTS].append((info['source_timestamp'], i))

    def commands_callback(self, message, info):
        i = int(message.data[0])
        assert list(message.data) == list(command(i, len(message.data)).data)
        self.received[COMMANDS].append((info['source_timestamp'], i))

    def indices(self, topic):
        return [i for _, i in self.received[topic]]

    def stop(self):
        self.executor.shutdown()
        self.thread.join(5)
        self.node.destroy_node()


def play(processes, ros_context, wait_until, bag, expected, *options, timeout=30.0):
    """`ros2 bag play --start-paused` in its own process, heard by a Listener here.

    Discovery between two processes can take seconds on a loaded machine, so the player
    starts paused and SPACE (its keyboard control, on stdin) resumes it once the listener
    sees its publishers. The player's publishers may match the listener a moment later than
    the listener matches them (nothing here can see that side), so, as rosbag2's own
    end-to-end tests do, both sides are transient local with a history longer than the bag:
    what goes out before that match is delivered when it happens, with its publish time.
    Returns the listener (once it has `expected` messages or 5 s after the player ended), the
    system time (ns) just before resuming and the seconds from resuming to the end of the
    player.
    """
    overrides = bag.parent / f'{bag.name}_qos.yaml'
    overrides.write_text(''.join(
        f'{topic}:\n  depth: {HISTORY_QOS.depth}\n  durability: transient_local\n'
        for topic in TYPES))
    listener = Listener(ros_context)
    try:
        player = processes.start([ROS2, 'bag', 'play', str(bag), '--start-paused',
                                  '--qos-profile-overrides-path', str(overrides), *options],
                                 stdin=subprocess.PIPE)
        assert wait_until(lambda: all(listener.node.count_publishers(t) for t in TYPES), 20), \
            'the listener did not discover the player\'s publishers'
        began, resumed_at = time.monotonic(), time.time_ns()
        player.stdin.write(' ')
        player.stdin.flush()
        output, _ = player.communicate(timeout=timeout)
        took = time.monotonic() - began
        assert player.returncode == 0, output
        assert '[rosbag2_player]: Resuming play.' in output
        wait_until(lambda: sum(len(r) for r in listener.received.values()) >= expected, 5)
    finally:
        listener.stop()
    return listener, resumed_at, took


def test_record_is_read_by_rosbags_and_mcap_ros2_and_info(tmp_path, processes, talker,
                                                         output_lines, ros2):
    talk = talker()
    bag = tmp_path / 'live'
    recorder, output = record(processes, output_lines, bag)
    assert processes.stop(recorder) == 0
    talk.stop()
    log = output.text()
    assert re.search(r'^\[INFO\] \[\d+\.\d+\] \[rosbag2_recorder\]: Recording\.\.\.$', log,
                     re.MULTILINE), log
    assert '[rosbag2_recorder]: Recording stopped' in log
    assert sorted(os.listdir(bag)) == ['live_0.mcap', 'metadata.yaml']

    found, connections = read_with_rosbags(bag)
    assert connections == {t: (TYPES[t], len(found[t])) for t in TYPES}
    for topic in TYPES:  # reliable QoS: nothing lost between the first and the last
        assert len(found[topic]) > 50
        assert_contiguous(found[topic])
    decoded = {JOINTS: [], COMMANDS: []}
    for message in read_ros2_messages(str(bag / 'live_0.mcap')):
        decoded[message.channel.topic].append(
            int(message.ros_msg.position[0] if message.channel.topic == JOINTS
                else message.ros_msg.data[0]))
        assert message.schema.name == TYPES[message.channel.topic]
    assert decoded == found

    info = ros2('bag', 'info', str(bag))
    assert info.returncode == 0, info
    lines = info.stdout.split('\n')
    total = sum(len(v) for v in found.values())
    assert lines[0] == '' and lines[-1] == ''
    assert lines[1] == 'Files:             live_0.mcap'
    assert re.fullmatch(r'Bag size:          \d+\.\d KiB', lines[2])
    assert lines[3:5] == ['Storage id:        mcap', 'ROS Distro:        jazzy']
    with RosbagsReader(bag) as reader:  # the span of the receive times rosbags reads
        stamps = [stamp for _, stamp, _ in reader.messages()]
    span = max(stamps) - min(stamps)
    assert lines[5] == f'Duration:          {span // 10**9}.{span % 10**9:09d}s'
    stamp = r'[A-Z][a-z]{2} [ \d]\d \d{4} \d\d:\d\d:\d\d\.\d{9} \(\d+\.\d{9}\)'
    assert re.fullmatch('Start:             ' + stamp, lines[6])
    assert re.fullmatch('End:               ' + stamp, lines[7])
    assert lines[8] == f'Messages:          {total}'
    assert lines[9:14] == [
        f'Topic information: Topic: {COMMANDS} | Type: {TYPES[COMMANDS]} | '
        f'Count: {len(found[COMMANDS])} | Serialization Format: cdr',
        f'                   Topic: {JOINTS} | Type: {TYPES[JOINTS]} | '
        f'Count: {len(found[JOINTS])} | Serialization Format: cdr',
        'Service:           0',
        'Service information: ',
        '']


def test_play_is_heard_in_another_process_with_the_recorded_timing(tmp_path, processes,
                                                                   ros_context, wait_until,
                                                                   ros2):
    """A bag as the optimizer writes it (BagWriter, no recorder): a 2 s episode at 50 Hz."""
    start = time.time_ns()
    with BagWriter(tmp_path / 'episode', custom_data={'episode': '1'}) as bag:
        for i in range(101):
            bag.write_message(JOINTS, joint_state(i), start + i * 20_000_000)
            bag.write_message(COMMANDS, command(i), start + i * 20_000_000 + 1_000_000)
    info = ros2('bag', 'info', str(tmp_path / 'episode'))
    assert f'Topic: {JOINTS} | Type: {TYPES[JOINTS]} | Count: 101 |' in info.stdout
    assert 'Duration:          2.001000000s' in info.stdout
    listener, resumed_at, took = play(processes, ros_context, wait_until,
                                      tmp_path / 'episode', 202)
    for topic in TYPES:
        assert listener.indices(topic) == list(range(101))
    # the recorded timing (every 20 ms): a loaded player publishes late, never early
    for published, i in listener.received[JOINTS]:
        assert published >= resumed_at + i * 20_000_000, (i, published - resumed_at)
    assert took >= 2.0  # recorded: 2.0 s


def test_kill_9_then_reindex(tmp_path, processes, talker, output_lines, ros2):
    talker()
    bag = tmp_path / 'crashed'
    config = tmp_path / 'mcap.yaml'
    config.write_text('chunkSize: 4096\n')
    recorder, _ = record(processes, output_lines, bag, '--storage-config-file', str(config),
                         seconds=1.5)
    os.killpg(recorder.pid, signal.SIGKILL)
    recorder.wait(5)
    assert os.listdir(bag) == ['crashed_0.mcap']
    refused = ros2('bag', 'info', str(bag))
    assert refused.returncode == 1 and 'reindex' in refused.stderr
    reindexed = ros2('bag', 'reindex', str(bag))
    assert reindexed.returncode == 0, reindexed
    found, connections = read_with_rosbags(bag)
    for topic in TYPES:  # all but the chunk that was open (< 4 KiB) when it was killed
        assert len(found[topic]) > 25 and connections[topic] == (TYPES[topic],
                                                                 len(found[topic]))
        assert_contiguous(found[topic])


def test_split_by_size_plays_back_whole(tmp_path, processes, talker, ros_context,
                                        output_lines, wait_until, ros2):
    talk = talker(width=100)  # 800-byte commands
    bag = tmp_path / 'split'
    config = tmp_path / 'mcap.yaml'
    config.write_text('chunkSize: 4096\n')
    recorder, _ = record(processes, output_lines, bag, '--max-bag-size', '12000',
                         '--storage-config-file', str(config), seconds=1.5)
    assert processes.stop(recorder) == 0
    talk.stop()
    found, _ = read_with_rosbags(bag)
    files = sorted(n for n in os.listdir(bag) if n.endswith('.mcap'))
    assert len(files) >= 3
    info = ros2('bag', 'info', str(bag))
    listed = info.stdout.split('Bag size:')[0].split('Files:')[1].split()
    assert listed == [f'split_{i}.mcap' for i in range(len(files))]
    listener, _, _ = play(processes, ros_context, wait_until, bag,
                       sum(len(indices) for indices in found.values()))
    for topic in TYPES:
        assert listener.indices(topic) == found[topic]


def test_play_refuses_bad_input_with_one_line(tmp_path, ros2_many):
    with BagWriter(tmp_path / 'short') as bag:
        bag.write_message(JOINTS, joint_state(0), 1_000_000_000)
    cases = {
        'durability: forever': "[ERROR] [ros2bag]: '{}': invalid QoS of topic "
                               "'/joint_states': unknown QoS policy value 'forever'",
        '[1, 2': "[ERROR] [ros2bag]: '{}' is not YAML",
        '- depth: 3': "[ERROR] [ros2bag]: '{}' is not a map of topic names to QoS policies",
    }
    files = {}
    for i, entry in enumerate(cases):
        files[entry] = tmp_path / f'qos_{i}.yaml'
        text = f'{JOINTS}:\n  {entry}\n' if entry.startswith('durability') else entry + '\n'
        files[entry].write_text(text)
    *refusals, missing, rate = ros2_many(  # each at once
        [('bag', 'play', str(tmp_path / 'short'), '--qos-profile-overrides-path', str(path))
         for path in [*files.values(), tmp_path / 'absent.yaml']]
        + [('bag', 'play', str(tmp_path / 'short'), '--rate', '0')])
    for (entry, expected), refused in zip(cases.items(), refusals):
        assert refused.returncode == 1, refused
        assert refused.stderr.startswith(expected.format(files[entry])), refused.stderr
        assert len(refused.stderr.strip().splitlines()) == 1, refused
    assert missing.returncode == 1 and 'absent.yaml' in missing.stderr, missing
    assert (rate.returncode, rate.stderr) == (1, 'Invalid rate: must be positive\n'), rate
