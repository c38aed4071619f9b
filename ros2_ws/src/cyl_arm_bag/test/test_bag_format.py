"""The bag files themselves: definitions, metadata.yaml, MCAP layout, independent readers.

No ROS graph here: messages are serialized with rclpy and written with BagWriter, then read
back with BagReader and with two independent readers, `rosbags` (strict about metadata.yaml
and CDR lengths) and `mcap_ros2` (decodes with the stored `ros2msg` schemas).
"""

import os

from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
import yaml

from cyl_arm_bag import BagReader
from cyl_arm_bag import BagWriter
from cyl_arm_bag import cdr
from cyl_arm_bag import definitions
from cyl_arm_bag import qos


T0 = 1_700_000_000_123_456_789
SEPARATOR = '=' * 80


def msg_text(package, name):
    path = os.path.join(get_package_share_directory(package), 'msg', name + '.msg')
    with open(path, encoding='utf-8') as stream:
        return stream.read()


def joint_state(i):
    message = JointState(name=['shoulder', 'elbow'], position=[0.01 * i, -0.01 * i],
                         velocity=[1.0, 2.0], effort=[])
    message.header.stamp.sec, message.header.stamp.nanosec = 100 + i, 5
    return message


def write_bag(path, count=50, **writer_options):
    """JointState every 10 ms and a Float64MultiArray 5 ms after each."""
    profile = qos.profile(history='unknown', depth=0, reliability='reliable')
    with BagWriter(path, **writer_options) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [profile])
        for i in range(count):
            message = joint_state(i)  # the bytes a raw subscription would receive
            bag.write('/joint_states', cdr.trim(serialize_message(message), message),
                      T0 + i * 10**7, T0 + i * 10**7 - 1000)
            bag.write_message('/effort_controller/commands',
                              Float64MultiArray(data=[float(i), 2.0 * i]), T0 + i * 10**7 + 5)
        return bag.metadata


def test_full_definition_has_each_dependency_once_depth_first():
    assert definitions.message_definition('sensor_msgs/msg/JointState') == (
        msg_text('sensor_msgs', 'JointState')
        + f'\n{SEPARATOR}\nMSG: std_msgs/Header\n' + msg_text('std_msgs', 'Header')
        + f'\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n'
        + msg_text('builtin_interfaces', 'Time'))
    # bare names get their package; Odometry reaches Vector3 twice and Header's Time once
    odometry = definitions.message_definition('nav_msgs/msg/Odometry')
    headers = [line for line in odometry.splitlines() if line.startswith('MSG: ')]
    assert headers == [
        'MSG: geometry_msgs/PoseWithCovariance', 'MSG: geometry_msgs/Pose',
        'MSG: geometry_msgs/Point', 'MSG: geometry_msgs/Quaternion',
        'MSG: geometry_msgs/TwistWithCovariance', 'MSG: geometry_msgs/Twist',
        'MSG: geometry_msgs/Vector3', 'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert odometry.count(SEPARATOR) == len(headers)


def test_type_hash_comes_from_the_installed_type_description():
    assert definitions.type_description_hash('sensor_msgs/msg/JointState') == (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e')
    assert definitions.type_description_hash('no_such_pkg/msg/Nothing') == ''


def test_metadata_yaml_is_what_rosbag2_writes(tmp_path):
    bag = tmp_path / 'episode'
    write_bag(bag, count=3)
    infinite = '\n'.join(['              sec: 9223372036', '              nsec: 854775807'])
    expected = f'''rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 20000005
  starting_time:
    nanoseconds_since_epoch: {T0}
  message_count: 6
  topics_with_message_count:
    - topic_metadata:
        name: /joint_states
        type: sensor_msgs/msg/JointState
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
{infinite}
            lifespan:
{infinite}
            liveliness: system_default
            liveliness_lease_duration:
{infinite}
            avoid_ros_namespace_conventions: false
        type_description_hash: {definitions.type_description_hash('sensor_msgs/msg/JointState')}
      message_count: 3
    - topic_metadata:
        name: /effort_controller/commands
        type: std_msgs/msg/Float64MultiArray
        serialization_format: cdr
        offered_qos_profiles: []
        type_description_hash: {definitions.type_description_hash('std_msgs/Float64MultiArray')}
      message_count: 3
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - episode_0.mcap
  files:
    - path: episode_0.mcap
      starting_time:
        nanoseconds_since_epoch: {T0}
      duration:
        nanoseconds: 20000005
      message_count: 6
  custom_data: ~
  ros_distro: jazzy'''
    assert (bag / 'metadata.yaml').read_text() == expected
    assert sorted(os.listdir(bag)) == ['episode_0.mcap', 'metadata.yaml']


def test_mcap_file_has_rosbag2_layout(tmp_path):
    write_bag(tmp_path / 'b', count=20)
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        records = list(reader.iter_metadata())
    assert summary.statistics.message_count == 40
    assert summary.chunk_indexes and all(c.message_index_length for c in summary.chunk_indexes)
    assert {s.encoding for s in schemas.values()} == {'ros2msg'}
    assert schemas['sensor_msgs/msg/JointState'].data.decode() == (
        definitions.message_definition('sensor_msgs/msg/JointState'))
    channels = {c.topic: c for c in summary.channels.values()}
    joint_channel = channels['/joint_states']
    assert joint_channel.message_encoding == 'cdr'
    assert joint_channel.metadata['topic_type_hash'].startswith('RIHS01_')
    assert qos.loads(joint_channel.metadata['offered_qos_profiles'])[0]['reliability'] == (
        'reliable')
    assert channels['/effort_controller/commands'].metadata['offered_qos_profiles'] == '[]'
    rosbag2_record = [r for r in records if r.name == 'rosbag2'][-1]
    assert rosbag2_record.metadata['ROS_DISTRO'] == 'jazzy'
    serialized = yaml.safe_load(rosbag2_record.metadata['serialized_metadata'])
    assert serialized['version'] == 9 and serialized['ros_distro'] == 'jazzy'


def test_round_trip_through_independent_readers(tmp_path):
    bag = tmp_path / 'round_trip'
    write_bag(bag, count=50)
    # ours
    reader = BagReader(bag)
    messages = list(reader.deserialized())
    assert [t for t, _, _ in messages[:2]] == ['/joint_states', '/effort_controller/commands']
    joints = [m for t, m, _ in messages if t == '/joint_states']
    assert joints == [joint_state(i) for i in range(50)]
    raw = next(reader.messages(topics=['/joint_states']))
    assert (raw.log_time, raw.publish_time) == (T0, T0 - 1000)
    # rosbags: metadata.yaml, counts, strict CDR
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(bag) as bag_reader:
        assert {c.topic: (c.msgtype, c.msgcount) for c in bag_reader.connections} == {
            '/joint_states': ('sensor_msgs/msg/JointState', 50),
            '/effort_controller/commands': ('std_msgs/msg/Float64MultiArray', 50)}
        assert bag_reader.duration == 49 * 10**7 + 5 + 1  # rosbags counts the end inclusive
        decoded = [(c.topic, typestore.deserialize_cdr(data, c.msgtype))
                   for c, _, data in bag_reader.messages()]
    commands = [m.data.tolist() for t, m in decoded if t == '/effort_controller/commands']
    assert commands == [[float(i), 2.0 * i] for i in range(50)]
    positions = [m.position.tolist() for t, m in decoded if t == '/joint_states']
    assert positions == [[0.01 * i, -0.01 * i] for i in range(50)]
    # mcap_ros2: decodes with the stored ros2msg schemas
    decoded = list(read_ros2_messages(str(bag / 'round_trip_0.mcap')))
    assert len(decoded) == 100
    assert [list(d.ros_msg.position) for d in decoded if d.channel.topic == '/joint_states'] == (
        positions)
    assert decoded[0].ros_msg.header.stamp.sec == 100


def test_split_by_size_and_duration(tmp_path):
    by_size = write_bag(tmp_path / 'by_size', count=200, max_bagfile_size=16000,
                        chunk_size=4096)
    assert len(by_size.files) > 3
    assert by_size.relative_file_paths == [f'by_size_{i}.mcap' for i in range(len(by_size.files))]
    assert sum(f.message_count for f in by_size.files) == by_size.message_count == 400
    starts = [f.starting_time for f in by_size.files]
    assert starts == sorted(starts) and starts[0] == T0
    reader = BagReader(tmp_path / 'by_size')
    times = [m.log_time for m in reader.messages()]
    assert len(times) == 400 and times == sorted(times)
    for name in by_size.relative_file_paths:  # each file stands on its own
        assert BagReader(tmp_path / 'by_size' / name).metadata.message_count > 0
    by_duration = write_bag(tmp_path / 'by_duration', count=100, max_bagfile_duration=0.25)
    assert len(by_duration.files) == 4 and by_duration.message_count == 200
    assert all(0.24e9 <= f.duration <= 0.25e9 for f in by_duration.files[:-1])


def test_written_messages_are_the_canonical_cdr_bytes(tmp_path):
    """serialize_message pads to an estimate and leaves alignment padding uninitialized;
    subscribers never see that and rosbags refuses it: write_message stores exact bytes,
    the ones rosbags' own serializer produces."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    message = JointState(name=['a'], position=[1.0])
    message.header.frame_id = 'base'
    padded = serialize_message(message)
    exact = cdr.trim(padded, message)
    assert len(exact) < len(padded)
    decoded = typestore.deserialize_cdr(exact, 'sensor_msgs/msg/JointState')
    assert decoded.position.tolist() == [1.0] and decoded.header.frame_id == 'base'
    assert bytes(typestore.serialize_cdr(decoded, 'sensor_msgs/msg/JointState')) == exact
    with BagWriter(tmp_path / 'b') as bag:
        bag.write_message('/j', message, T0)
    assert next(BagReader(tmp_path / 'b').messages()).data == exact


def test_refuses_an_existing_directory_and_tiny_splits(tmp_path):
    (tmp_path / 'taken').mkdir()
    with pytest.raises(FileExistsError, match='already exists'):
        BagWriter(tmp_path / 'taken')
    with pytest.raises(ValueError, match='greater than 1024'):
        BagWriter(tmp_path / 'tiny', max_bagfile_size=100)
    assert not (tmp_path / 'tiny').exists()


def test_a_directory_without_metadata_does_not_open_but_a_bare_file_does(tmp_path):
    write_bag(tmp_path / 'b', count=5)
    os.remove(tmp_path / 'b' / 'metadata.yaml')
    with pytest.raises(ValueError, match='reindex'):
        BagReader(tmp_path / 'b')
    bare = BagReader(tmp_path / 'b' / 'b_0.mcap')
    assert {t.name: t.message_count for t in bare.topics} == {
        '/joint_states': 5, '/effort_controller/commands': 5}
    assert bare.metadata.starting_time == T0 and bare.metadata.ros_distro == 'jazzy'
