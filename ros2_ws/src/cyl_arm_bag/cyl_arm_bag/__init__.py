"""rosbag2 (Jazzy) bags with MCAP storage, without rosbag2: write, read, recover, record, play.

    from cyl_arm_bag import BagWriter, BagReader, reindex
    with BagWriter('run_bag') as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState', qos_profiles)
        bag.write('/joint_states', serialized_bytes, log_time_ns)
    for message in BagReader('run_bag').messages():
        ...

`Recorder` and `Player` (rclpy) live in `cyl_arm_bag.recorder` / `cyl_arm_bag.player`,
imported on demand so that the file-format modules stay free of rclpy.
"""

from cyl_arm_bag.metadata import BagMetadata
from cyl_arm_bag.metadata import FileInfo
from cyl_arm_bag.metadata import TopicInfo
from cyl_arm_bag.reader import BagMessage
from cyl_arm_bag.reader import BagReader
from cyl_arm_bag.recover import recover_file
from cyl_arm_bag.recover import reindex
from cyl_arm_bag.writer import BagWriter


def __getattr__(name):
    if name == 'Recorder':
        from cyl_arm_bag.recorder import Recorder
        return Recorder
    if name == 'Player':
        from cyl_arm_bag.player import Player
        return Player
    raise AttributeError(name)


__all__ = ['BagMessage', 'BagMetadata', 'BagReader', 'BagWriter', 'FileInfo', 'Player',
           'Recorder', 'TopicInfo', 'recover_file', 'reindex']
