"""Recorder and Player on real rclpy nodes (own context, DDS on localhost, no mocks)."""

import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String

from cyl_arm_bag import BagReader
from cyl_arm_bag import BagWriter
from cyl_arm_bag import definitions
from cyl_arm_bag.player import Player
from cyl_arm_bag.recorder import Recorder


class Spinner:
    """An executor of the test's context spinning `nodes` in a thread."""

    def __init__(self, context, *nodes):
        self.executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self.executor.add_node(node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def stop(self):
        self.executor.shutdown()
        self.thread.join(5)


def joint_state(i):
    return JointState(name=['shoulder', 'elbow'], position=[0.01 * i, -0.02 * i])


def test_recorder_records_live_topics_with_their_publishers_qos(tmp_path, ros_context,
                                                                 wait_until):
    talker = rclpy.create_node('talker', context=ros_context)
    joints = talker.create_publisher(JointState, '/joint_states', 7)
    commands = talker.create_publisher(
        Float64MultiArray, '/effort_controller/commands',
        QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT))
    latched = talker.create_publisher(
        String, '/robot_description',
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='<robot/>'))  # before the recorder exists
    recorder_node = rclpy.create_node('recorder', context=ros_context)
    writer = BagWriter(tmp_path / 'live')
    spinner = Spinner(ros_context, talker, recorder_node)
    try:
        recorder = Recorder(recorder_node, writer, topics=[
            '/joint_states', 'effort_controller/commands', '/robot_description'])
        # discovery within one process is quick, but the machine may be loaded: wide bounds
        assert wait_until(lambda: recorder.all_subscribed, 15), recorder.subscribed_topics
        assert wait_until(lambda: joints.get_subscription_count()
                          and commands.get_subscription_count(), 15), 'recorder not matched'
        for i in range(50):
            joints.publish(joint_state(i))
            commands.publish(Float64MultiArray(data=[float(i)]))
            time.sleep(0.004)
        counts = {t.name: t for t in writer.topics}
        assert wait_until(lambda: counts['/joint_states'].message_count == 50, 15), counts
        assert wait_until(lambda: counts['/robot_description'].message_count == 1, 15), counts
        graph_hash = str(recorder_node.get_publishers_info_by_topic(
            '/joint_states')[0].topic_type_hash)
        recorder.stop()
    finally:
        spinner.stop()
        writer.close()
    reader = BagReader(tmp_path / 'live')
    topics = {t.name: t for t in reader.topics}
    assert topics['/joint_states'].type == 'sensor_msgs/msg/JointState'
    assert topics['/joint_states'].type_description_hash == graph_hash == (
        definitions.type_description_hash('sensor_msgs/msg/JointState'))
    offered = {name: topic.offered_qos_profiles[0] for name, topic in topics.items()}
    assert offered['/joint_states']['reliability'] == 'reliable'
    assert offered['/effort_controller/commands']['reliability'] == 'best_effort'
    assert offered['/robot_description']['durability'] == 'transient_local'
    assert 0 < topics['/effort_controller/commands'].message_count <= 50
    recorded = [(t, m, stamp) for t, m, stamp in reader.deserialized()]
    assert [m for t, m, _ in recorded if t == '/joint_states'] == [
        joint_state(i) for i in range(50)]
    assert [m.data for t, m, _ in recorded if t == '/robot_description'] == ['<robot/>']
    for message in reader.messages(topics=['/joint_states']):
        assert 0 <= message.log_time - message.publish_time < 10**9  # receive after source


def test_a_recorder_on_a_spinning_node_subscribes_to_a_topic_once(tmp_path, ros_context,
                                                                 wait_until):
    talker = rclpy.create_node('talker', context=ros_context)
    talker.create_publisher(JointState, '/joint_states', 7)
    recorder_node = rclpy.create_node('recorder', context=ros_context)
    assert wait_until(lambda: recorder_node.count_publishers('/joint_states'), 15), (
        'the recorder node never saw the talker')
    # Each discovery that has found the topic unsubscribed waits (up to 1 s) for a second one
    # to get as far: the polling timer (0.1 s) fires in the spinning thread meanwhile, so
    # discoveries that are not serialized would both subscribe.
    lookup, callers = recorder_node.get_publishers_info_by_topic, []
    both_found_it = threading.Barrier(2, timeout=1.0)

    def overlapping_lookup(topic):
        callers.append(threading.current_thread().name)
        try:
            both_found_it.wait()
        except threading.BrokenBarrierError:
            pass
        return lookup(topic)

    recorder_node.get_publishers_info_by_topic = overlapping_lookup
    writer = BagWriter(tmp_path / 'spinning')
    spinner = Spinner(ros_context, recorder_node)
    try:
        recorder = Recorder(recorder_node, writer, topics=['/joint_states'])
        assert wait_until(lambda: recorder.all_subscribed, 15), recorder.subscribed_topics
        subscriptions = [s for s in recorder_node.subscriptions
                         if s.topic_name == '/joint_states']
        assert len(subscriptions) == 1, f'{len(subscriptions)} subscriptions by {callers}'
        recorder.stop()
    finally:
        spinner.stop()
        writer.close()


def test_player_republishes_the_recorded_bytes_with_recorded_timing(tmp_path, ros_context,
                                                                    wait_until):
    start = time.time_ns()
    with BagWriter(tmp_path / 'episode') as bag:  # 21 messages over 1 s
        for i in range(21):
            bag.write_message('/joint_states', joint_state(i), start + i * 50_000_000)
    recorded = [m.data for m in BagReader(tmp_path / 'episode').messages()]
    listener = rclpy.create_node('listener', context=ros_context)
    received, clocks = [], []
    listener.create_subscription(  # with the player's publish time (system clock, ns)
        JointState, '/joint_states',
        lambda data, info: received.append((info['source_timestamp'], data)), 50, raw=True)
    listener.create_subscription(  # as rclpy's TimeSource subscribes (ClockQoS)
        Clock, '/clock', lambda m: clocks.append(m.clock),
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    player_node = rclpy.create_node('rosbag2_player', context=ros_context)
    player = Player(player_node, BagReader(tmp_path / 'episode'), rate=2.0, delay=0.5,
                    clock_hz=20, start_paused=True)
    spinner = Spinner(ros_context, listener)
    sent = []
    playing = threading.Thread(target=lambda: sent.append(player.play()))
    try:
        playing.start()
        assert wait_until(player.all_matched, 15)  # then no message is lost to discovery
        began, resumed_at = time.monotonic(), time.time_ns()
        player.resume()
        playing.join(10)
        took = time.monotonic() - began
        assert wait_until(lambda: len(received) == 21, 5)  # acknowledged, maybe not taken
    finally:
        player.stop()
        playing.join(5)
        spinner.stop()
        player.destroy()
    assert sent == [21]
    assert [data for _, data in received] == recorded
    # The recorded timing at rate 2 (every 25 ms from the resume): a player may publish late
    # on a loaded machine, never early; the delay was spent paused.
    for i, (published, _) in enumerate(received):
        assert published >= resumed_at + i * 25_000_000, (i, published - resumed_at)
    assert took >= 0.5  # 1 s of bag at rate 2
    stamps = [c.sec * 10**9 + c.nanosec for c in clocks]
    assert len(stamps) >= 5 and stamps == sorted(stamps)
    assert start <= stamps[0] and stamps[-1] <= start + 1.2e9


def test_a_player_started_paused_is_paused_before_it_plays(tmp_path, ros_context):
    """Paused from its construction: a resume that comes before play() (a SPACE sent as soon
    as a subscriber sees the publishers) resumes it; it once paused a player not yet playing,
    which then waited for ever."""
    with BagWriter(tmp_path / 'short') as bag:
        for i in range(3):
            bag.write_message('/joint_states', joint_state(i), 1_000_000_000 + i * 1_000_000)
    node = rclpy.create_node('rosbag2_player', context=ros_context)
    player = Player(node, BagReader(tmp_path / 'short'), start_paused=True)
    try:
        assert player.is_paused
        player.toggle_paused()  # the SPACE
        assert not player.is_paused
        sent = []
        playing = threading.Thread(target=lambda: sent.append(player.play()))
        playing.start()
        playing.join(10)
        assert not playing.is_alive(), 'the player did not play the resumed bag'
        assert sent == [3]
    finally:
        player.stop()
        player.destroy()
        node.destroy_node()
