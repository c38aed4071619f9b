"""Reader of rosbag2 bag directories (or bare `.mcap` files) with MCAP storage.

A bag directory opens through its `metadata.yaml` (without it, run `recover.reindex`); a bare
`.mcap` file opens through its summary (Statistics and Channels stand in for the metadata).
Messages come out in receive-time (`log_time`) order across all files of the bag.
"""

import contextlib
import dataclasses
import heapq
import os
from typing import NamedTuple

from mcap.exceptions import McapError
from mcap.reader import make_reader
import yaml

from cyl_arm_bag import definitions
from cyl_arm_bag import qos as qos_format
from cyl_arm_bag.metadata import BagMetadata
from cyl_arm_bag.metadata import FileInfo
from cyl_arm_bag.metadata import METADATA_FILENAME
from cyl_arm_bag.metadata import TopicInfo


class BagMessage(NamedTuple):
    """One recorded message: topic, raw CDR bytes, receive and source time (ns)."""

    topic: str
    data: bytes
    log_time: int
    publish_time: int


def _open_mcap(path, stack):
    stream = stack.enter_context(open(path, 'rb'))
    return make_reader(stream)


def summarize_file(path):
    """BagMetadata of one complete `.mcap` file, from its summary and `rosbag2` records."""
    with contextlib.ExitStack() as stack:
        reader = _open_mcap(path, stack)
        try:
            summary = reader.get_summary()
        except McapError as error:
            raise ValueError(f'{path}: not a complete MCAP file ({error})') from None
        if summary is None:
            raise ValueError(f'{path}: MCAP file has no summary')
        counts = {}
        start, end = None, None
        if summary.statistics is not None:
            counts = dict(summary.statistics.channel_message_counts)
            if summary.statistics.message_count:
                start = summary.statistics.message_start_time
                end = summary.statistics.message_end_time
        else:
            for _, channel, message in reader.iter_messages(log_time_order=False):
                counts[channel.id] = counts.get(channel.id, 0) + 1
                start = message.log_time if start is None else min(start, message.log_time)
                end = message.log_time if end is None else max(end, message.log_time)
        topics = []
        for channel_id in sorted(summary.channels):
            channel = summary.channels[channel_id]
            schema = summary.schemas.get(channel.schema_id)
            topics.append(TopicInfo(
                name=channel.topic,
                type=schema.name if schema is not None else '',
                serialization_format=channel.message_encoding,
                offered_qos_profiles=qos_format.loads(
                    channel.metadata.get('offered_qos_profiles', '')),
                type_description_hash=channel.metadata.get('topic_type_hash', ''),
                message_count=counts.get(channel_id, 0)))
        metadata = BagMetadata(topics=topics, ros_distro='')
        for record in reader.iter_metadata():
            if record.name != 'rosbag2':
                continue
            metadata.ros_distro = record.metadata.get('ROS_DISTRO', metadata.ros_distro)
            serialized = record.metadata.get('serialized_metadata')
            if serialized:
                with contextlib.suppress(yaml.YAMLError, AttributeError):
                    custom = (yaml.safe_load(serialized) or {}).get('custom_data')
                    metadata.custom_data = dict(custom or {})
    total = sum(t.message_count for t in topics)
    info = FileInfo(path=os.path.basename(path), message_count=total)
    if total:
        info.starting_time, info.duration = start, end - start
        metadata.starting_time, metadata.duration = start, end - start
    metadata.message_count = total
    metadata.files = [info]
    return metadata


def merge_file_summaries(summaries):
    """Bag metadata of several files' metadata (topics merged by name, in order of appearance)."""
    merged = BagMetadata(ros_distro='')
    for summary in summaries:
        for topic in summary.topics:
            known = merged.topic(topic.name)
            if known is None:
                merged.topics.append(dataclasses.replace(topic))
            else:
                known.message_count += topic.message_count
        merged.files.extend(summary.files)
        merged.ros_distro = summary.ros_distro or merged.ros_distro
        merged.custom_data.update(summary.custom_data)
    with_messages = [f for f in merged.files if f.message_count]
    merged.message_count = sum(f.message_count for f in merged.files)
    if with_messages:
        merged.starting_time = min(f.starting_time for f in with_messages)
        merged.duration = (max(f.starting_time + f.duration for f in with_messages)
                           - merged.starting_time)
    return merged


class BagReader:
    """Opens a bag directory or a bare `.mcap` file for reading."""

    def __init__(self, path):
        self.path = os.path.normpath(os.fspath(path))
        if os.path.isdir(self.path):
            if not os.path.isfile(os.path.join(self.path, METADATA_FILENAME)):
                raise ValueError(
                    f"'{self.path}' has no {METADATA_FILENAME}; "
                    f'run `ros2 bag reindex {self.path}` to recover it')
            self.metadata = BagMetadata.load(self.path)
            if self.metadata.storage_identifier != 'mcap':
                raise ValueError(
                    f"storage '{self.metadata.storage_identifier}' is not supported (mcap only)")
            self.directory = self.path
            self.file_paths = [os.path.join(self.path, p)
                               for p in self.metadata.relative_file_paths]
            missing = [p for p in self.file_paths if not os.path.isfile(p)]
            if missing:
                raise ValueError(f'bag files missing: {missing}')
        elif os.path.isfile(self.path):
            self.metadata = summarize_file(self.path)
            self.metadata.files[0].path = os.fspath(path)  # rosbag2 lists the path as given
            self.directory = os.path.dirname(self.path)
            self.file_paths = [self.path]
        else:
            raise FileNotFoundError(f"No such bag: '{self.path}'")

    @property
    def topics(self):
        """TopicInfo of every recorded topic, in metadata order."""
        return list(self.metadata.topics)

    @property
    def bag_size(self):
        """Size in bytes as `ros2 bag info` counts it (all files of the bag directory)."""
        if os.path.isfile(self.path):
            return os.path.getsize(self.path)
        return sum(e.stat().st_size for e in os.scandir(self.path) if e.is_file())

    def messages(self, topics=None, start_time=None, end_time=None):
        """Iterate BagMessage in log_time order, optionally only `topics` and within
        `[start_time, end_time)` (ns)."""
        topics = None if topics is None else list(topics)
        with contextlib.ExitStack() as stack:
            streams = []
            for order, path in enumerate(self.file_paths):
                reader = _open_mcap(path, stack)
                streams.append(
                    ((message.log_time, order, index, channel.topic, message)
                     for index, (_, channel, message) in enumerate(reader.iter_messages(
                         topics=topics, starting_at=start_time, ending_before=end_time,
                         log_time_order=True))))
            for _, _, _, topic, message in heapq.merge(*streams):
                yield BagMessage(topic, message.data, message.log_time, message.publish_time)

    def deserialized(self, topics=None, start_time=None, end_time=None):
        """Iterate (topic, message object, log_time), deserialized with rclpy."""
        from rclpy.serialization import deserialize_message

        classes = {t.name: definitions.message_class(t.type) for t in self.topics
                   if topics is None or t.name in topics}
        for message in self.messages(topics, start_time, end_time):
            yield (message.topic, deserialize_message(message.data, classes[message.topic]),
                   message.log_time)
