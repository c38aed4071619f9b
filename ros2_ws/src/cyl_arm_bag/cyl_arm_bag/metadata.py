"""The `metadata.yaml` of a rosbag2 bag directory (version 9, as rosbag2 Jazzy writes it).

Times are integer nanoseconds (since the epoch for starting times). A bag or file without
messages starts at `MAX_TIME`, as rosbag2 leaves it.
"""

from dataclasses import dataclass
from dataclasses import field
import os

from cyl_arm_bag import qos as qos_format
from cyl_arm_bag import yaml_format


METADATA_FILENAME = 'metadata.yaml'
VERSION = 9
MAX_TIME = 2**63 - 1
TOP_KEY = 'rosbag2_bagfile_information'


@dataclass
class TopicInfo:
    """One recorded topic and its message count."""

    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list = field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0

    def to_dict(self):
        return {
            'topic_metadata': {
                'name': self.name,
                'type': self.type,
                'serialization_format': self.serialization_format,
                'offered_qos_profiles': [dict(p) for p in self.offered_qos_profiles],
                'type_description_hash': self.type_description_hash,
            },
            'message_count': self.message_count,
        }


@dataclass
class FileInfo:
    """One storage file of the bag."""

    path: str
    starting_time: int = MAX_TIME
    duration: int = 0
    message_count: int = 0

    def to_dict(self):
        return {
            'path': self.path,
            'starting_time': {'nanoseconds_since_epoch': self.starting_time},
            'duration': {'nanoseconds': self.duration},
            'message_count': self.message_count,
        }


@dataclass
class BagMetadata:
    """Everything `metadata.yaml` holds, with the keys in rosbag2's order."""

    topics: list = field(default_factory=list)
    files: list = field(default_factory=list)
    starting_time: int = MAX_TIME
    duration: int = 0
    message_count: int = 0
    custom_data: dict = field(default_factory=dict)
    ros_distro: str = field(default_factory=lambda: os.environ.get('ROS_DISTRO', ''))
    storage_identifier: str = 'mcap'
    compression_format: str = ''
    compression_mode: str = ''
    version: int = VERSION

    @property
    def relative_file_paths(self):
        return [f.path for f in self.files]

    @property
    def end_time(self):
        return self.starting_time + self.duration

    def topic(self, name):
        return next((t for t in self.topics if t.name == name), None)

    def to_dict(self):
        return {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': self.duration},
            'starting_time': {'nanoseconds_since_epoch': self.starting_time},
            'message_count': self.message_count,
            'topics_with_message_count': [t.to_dict() for t in self.topics],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': self.relative_file_paths,
            'files': [f.to_dict() for f in self.files],
            # yaml-cpp writes an empty map node as `~`.
            'custom_data': {str(k): str(v) for k, v in self.custom_data.items()} or None,
            'ros_distro': self.ros_distro,
        }

    def dumps(self):
        """The text of `metadata.yaml`."""
        return yaml_format.dump({TOP_KEY: self.to_dict()})

    def serialized(self):
        """The metadata without its top key (the MCAP `rosbag2` metadata record's value)."""
        return yaml_format.dump(self.to_dict())

    def write(self, directory):
        """Write `metadata.yaml` into `directory` atomically."""
        path = os.path.join(directory, METADATA_FILENAME)
        temporary = path + '.tmp'
        with open(temporary, 'w', encoding='utf-8') as stream:
            stream.write(self.dumps())
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
        return path

    @classmethod
    def from_dict(cls, info):
        """From the map under the top key; raises ValueError naming a missing key."""
        try:
            version = int(info['version'])
            topics = []
            for entry in info['topics_with_message_count']:
                meta = entry['topic_metadata']
                profiles = meta.get('offered_qos_profiles') or []
                if isinstance(profiles, str):
                    profiles = qos_format.loads(profiles)
                else:
                    profiles = [qos_format.normalize(p) for p in profiles]
                topics.append(TopicInfo(
                    name=meta['name'], type=meta['type'],
                    serialization_format=meta['serialization_format'],
                    offered_qos_profiles=profiles,
                    type_description_hash=meta.get('type_description_hash') or '',
                    message_count=int(entry['message_count'])))
            paths = list(info['relative_file_paths'])
            files = [FileInfo(path=f['path'],
                              starting_time=int(f['starting_time']['nanoseconds_since_epoch']),
                              duration=int(f['duration']['nanoseconds']),
                              message_count=int(f['message_count']))
                     for f in info.get('files') or []]
            if not files:
                files = [FileInfo(path=p) for p in paths]
            return cls(
                topics=topics, files=files,
                starting_time=int(info['starting_time']['nanoseconds_since_epoch']),
                duration=int(info['duration']['nanoseconds']),
                message_count=int(info['message_count']),
                custom_data=dict(info.get('custom_data') or {}),
                ros_distro=info.get('ros_distro') or '',
                storage_identifier=info['storage_identifier'],
                compression_format=info.get('compression_format') or '',
                compression_mode=info.get('compression_mode') or '',
                version=version)
        except KeyError as error:
            raise ValueError(f'metadata key missing: {error}') from None

    @classmethod
    def load(cls, directory):
        """Read `<directory>/metadata.yaml`."""
        import yaml

        with open(os.path.join(directory, METADATA_FILENAME), encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
        if not isinstance(document, dict) or TOP_KEY not in document:
            raise ValueError(f'{directory}: no {TOP_KEY} in {METADATA_FILENAME}')
        return cls.from_dict(document[TOP_KEY])
