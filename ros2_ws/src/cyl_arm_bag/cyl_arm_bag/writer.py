"""Writer of rosbag2 bag directories with MCAP storage, built on the `mcap` library.

A bag is a new directory `<dir>` holding `<dir>_0.mcap` (then `_1`, ... when split by size or
duration) and `metadata.yaml`, written on close. Each file has the `ros2` profile, one `ros2msg`
Schema per type with its full definition, one `cdr` Channel per topic carrying the offered QoS
and the type hash, chunked (768 KiB by default) and indexed, with a summary and Statistics.

Crash safety: a chunk goes to the operating system as soon as it is full (the file is written
unbuffered), so after a `kill -9` every complete chunk is on disk; `recover.reindex` restores
the files' summaries and `metadata.yaml`.
"""

import os
import threading
import time

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from cyl_arm_bag import cdr
from cyl_arm_bag import definitions
from cyl_arm_bag import qos as qos_format
from cyl_arm_bag.metadata import BagMetadata
from cyl_arm_bag.metadata import FileInfo
from cyl_arm_bag.metadata import TopicInfo


DEFAULT_CHUNK_SIZE = 768 * 1024
MINIMUM_SPLIT_SIZE = 1024
LIBRARY = 'cyl_arm_bag (mcap python)'
_COMPRESSION = {'': CompressionType.NONE, 'none': CompressionType.NONE,
                'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}


class _UnbufferedFile:
    """A write-only file whose every `write` reaches the operating system at once."""

    def __init__(self, path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data):
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += len(data)
        return len(data)

    def tell(self):
        return self._position

    def flush(self):
        pass

    def close(self):
        if self._fd >= 0:
            os.fsync(self._fd)
            os.close(self._fd)
            self._fd = -1


def storage_file_name(bag_path, index):
    """`<dirname>_<index>.mcap`, rosbag2's name for the index-th file of a bag."""
    return f'{os.path.basename(os.path.normpath(bag_path))}_{index}.mcap'


class BagWriter:
    """Writes serialized messages into a new rosbag2 (Jazzy) bag directory.

    `max_bagfile_size` (bytes) and `max_bagfile_duration` (seconds) split the bag into several
    files as `ros2 bag record -b/-d` does (0: no splitting). `chunk_size` (bytes) and
    `compression` (`none`, `zstd`, `lz4`) are the MCAP storage options. `flush_interval`
    (seconds, optional) also closes a chunk once it is that old, bounding what a crash can lose.
    Safe to use from several threads.
    """

    def __init__(self, path, max_bagfile_size=0, max_bagfile_duration=0,
                 chunk_size=DEFAULT_CHUNK_SIZE, compression='none', custom_data=None,
                 flush_interval=None):
        self.path = os.path.normpath(os.fspath(path))
        if os.path.isdir(self.path):
            raise FileExistsError(
                f"Bag directory already exists ({self.path}), can't overwrite existing bag")
        if max_bagfile_size and max_bagfile_size < MINIMUM_SPLIT_SIZE:
            raise ValueError(
                'Invalid bag splitting size given. Please provide a value greater than '
                f'{MINIMUM_SPLIT_SIZE}. Specified value of {max_bagfile_size}')
        if compression not in _COMPRESSION:
            raise ValueError(f"unknown compression '{compression}' (none, zstd or lz4)")
        self._max_size = int(max_bagfile_size)
        self._max_duration_ns = int(max_bagfile_duration * 1e9)
        self._chunk_size = int(chunk_size)
        self._compression = _COMPRESSION[compression]
        self._flush_interval = flush_interval
        self._lock = threading.RLock()
        self._metadata = BagMetadata(custom_data=dict(custom_data or {}))
        self._topics = {}  # name -> TopicInfo (shared with self._metadata.topics)
        self._schemas = {}  # type -> (encoding, data)
        self._file = None
        self._mcap = None
        self._channel_ids = {}
        self._schema_ids = {}
        self._last_flush = time.monotonic()
        self._closed = False
        os.makedirs(self.path)
        self._open_file()

    # -- topics -------------------------------------------------------------------------------

    def add_topic(self, name, type_name, qos_profiles=(), type_description_hash=None,
                  serialization_format='cdr'):
        """Register a topic (once; later calls for the same name are ignored).

        `qos_profiles`: the publishers' offered QoS as profile dicts (see `bag.qos`); empty
        means default QoS on playback. The definition and type hash come from the installed
        interface files.
        """
        with self._lock:
            self._check_open()
            if name in self._topics:
                return self._topics[name]
            type_name = definitions.normalize_type_name(type_name)
            if type_description_hash is None:
                type_description_hash = definitions.type_description_hash(type_name)
            info = TopicInfo(name=name, type=type_name,
                             serialization_format=serialization_format,
                             offered_qos_profiles=[dict(p) for p in qos_profiles],
                             type_description_hash=type_description_hash)
            if type_name not in self._schemas:
                try:
                    text = definitions.message_definition(type_name)
                    self._schemas[type_name] = ('ros2msg', text.encode())
                except definitions.DefinitionNotFound:
                    self._schemas[type_name] = ('', b'')
            self._topics[name] = info
            self._metadata.topics.append(info)
            self._register_channel(info)
            return info

    def _register_channel(self, info):
        if info.type not in self._schema_ids:
            encoding, data = self._schemas[info.type]
            self._schema_ids[info.type] = self._mcap.register_schema(
                name=info.type, encoding=encoding, data=data)
        self._channel_ids[info.name] = self._mcap.register_channel(
            topic=info.name, message_encoding=info.serialization_format,
            schema_id=self._schema_ids[info.type],
            metadata={'offered_qos_profiles': qos_format.dumps(info.offered_qos_profiles),
                      'topic_type_hash': info.type_description_hash})

    @property
    def topics(self):
        with self._lock:
            return list(self._topics.values())

    # -- messages -----------------------------------------------------------------------------

    def write(self, topic, data, log_time_ns, publish_time_ns=None):
        """Write one serialized message; `log_time_ns` is its receive time.

        `data`: the CDR bytes as a raw subscription receives them. For a message object use
        `write_message` (`serialize_message` returns a buffer padded to an estimated size).
        """
        with self._lock:
            self._check_open()
            if topic not in self._topics:
                raise KeyError(
                    f"Failed to write on topic '{topic}'. Call add_topic() before first write.")
            log_time_ns = int(log_time_ns)
            if self._should_split(log_time_ns):
                self._close_file()
                self._open_file()
                self._metadata.files[-1].starting_time = log_time_ns
            self._mcap.add_message(
                channel_id=self._channel_ids[topic], log_time=log_time_ns, data=bytes(data),
                publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns))
            self._topics[topic].message_count += 1
            for record in (self._metadata, self._metadata.files[-1]):
                self._extend(record, log_time_ns)
                record.message_count += 1
            if (self._flush_interval is not None
                    and time.monotonic() - self._last_flush >= self._flush_interval):
                self.flush()

    def write_message(self, topic, message, log_time_ns=None, publish_time_ns=None,
                      qos_profiles=()):
        """Serialize an rclpy message and write it, registering its topic on first use.

        The bytes are those a subscriber receives (serialize_message cut to the CDR length).
        """
        from rclpy.serialization import serialize_message

        with self._lock:
            if topic not in self._topics:
                self.add_topic(topic, definitions.type_name_of(message), qos_profiles)
            stamp = time.time_ns() if log_time_ns is None else log_time_ns
            data = cdr.trim(serialize_message(message), message)
            self.write(topic, data, stamp, publish_time_ns)

    def flush(self):
        """Close the open chunk now so that everything written so far survives a crash."""
        with self._lock:
            self._check_open()
            self._mcap.flush()
            self._last_flush = time.monotonic()

    @staticmethod
    def _extend(record, stamp):
        """Widen the time range of a BagMetadata or FileInfo to include `stamp`."""
        if not record.message_count:
            record.starting_time, record.duration = stamp, 0
            return
        end = max(record.starting_time + record.duration, stamp)
        record.starting_time = min(record.starting_time, stamp)
        record.duration = end - record.starting_time

    def _should_split(self, stamp):
        if not self._metadata.files[-1].message_count:
            return False
        if self._max_size and self._file.tell() >= self._max_size:
            return True
        if self._max_duration_ns:
            return stamp - self._metadata.files[-1].starting_time > self._max_duration_ns
        return False

    # -- files --------------------------------------------------------------------------------

    def _open_file(self):
        name = storage_file_name(self.path, len(self._metadata.files))
        self._file = _UnbufferedFile(os.path.join(self.path, name))
        self._mcap = McapWriter(self._file, chunk_size=self._chunk_size,
                                compression=self._compression)
        self._mcap.start(profile='ros2', library=LIBRARY)
        self._metadata.files.append(FileInfo(path=name))
        # as rosbag2 on opening a file; the full metadata follows when the file is closed
        self._mcap.add_metadata('rosbag2', {'ROS_DISTRO': self._metadata.ros_distro})
        self._channel_ids = {}
        self._schema_ids = {}
        for info in self._topics.values():
            self._register_channel(info)
        self._last_flush = time.monotonic()

    def _close_file(self):
        self._mcap.add_metadata('rosbag2', {
            'ROS_DISTRO': self._metadata.ros_distro,
            'serialized_metadata': self._metadata.serialized(),
        })
        self._mcap.finish()
        self._file.close()

    def _check_open(self):
        if self._closed:
            raise ValueError(f'bag {self.path} is closed')

    # -- closing ------------------------------------------------------------------------------

    @property
    def metadata(self):
        """The bag's metadata so far (a snapshot)."""
        with self._lock:
            return BagMetadata.from_dict(self._metadata.to_dict())

    @property
    def custom_data(self):
        """The `custom_data` string map of `metadata.yaml` (may be changed until close)."""
        return self._metadata.custom_data

    def close(self):
        """Finish the open file and write `metadata.yaml`; returns the final metadata."""
        with self._lock:
            if self._closed:
                return self._metadata
            self._closed = True
            self._close_file()
            self._metadata.write(self.path)
            return self._metadata

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
