"""Recovery of a bag whose writer died (`kill -9`, power cut of the process): `reindex`.

A killed writer leaves `.mcap` files without summary or footer, the last chunk possibly cut
short, and no `metadata.yaml`. `recover_file` rewrites such a file from its complete records
(every chunk whose length and CRC check out, plus the schemas, channels and metadata records),
so that any MCAP reader opens it; `reindex` then rebuilds `metadata.yaml` from the files, as
`ros2 bag reindex` does.
"""

import io
import os
import re
import struct

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel
from mcap.records import Chunk
from mcap.records import Header
from mcap.records import Message
from mcap.records import Metadata
from mcap.records import Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from cyl_arm_bag.metadata import METADATA_FILENAME
from cyl_arm_bag.reader import merge_file_summaries
from cyl_arm_bag.reader import summarize_file
from cyl_arm_bag.writer import DEFAULT_CHUNK_SIZE


MAGIC = b'\x89MCAP0\r\n'
_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4


def is_complete(path):
    """True if the file ends with an MCAP footer and magic (it was closed properly)."""
    size = os.path.getsize(path)
    if size < 2 * len(MAGIC) + _FOOTER_SIZE:
        return False
    with open(path, 'rb') as stream:
        stream.seek(size - len(MAGIC) - _FOOTER_SIZE)
        tail = stream.read()
    return tail.endswith(MAGIC) and tail[0] == Opcode.FOOTER


def _read(record_type, body, *args):
    return record_type.read(ReadDataStream(io.BytesIO(body)), *args)


def complete_records(path):
    """The Header and the readable records of a (possibly truncated) MCAP file, in file order.

    Chunks are opened into their schemas, channels and messages; reading stops at the first
    record that is cut short or whose chunk fails its checks.
    """
    with open(path, 'rb') as stream:
        data = stream.read()
    if not data.startswith(MAGIC):
        raise ValueError(f'{path}: not an MCAP file')
    records = []
    position = len(MAGIC)
    while position + 9 <= len(data):
        opcode = data[position]
        (length,) = struct.unpack_from('<Q', data, position + 1)
        end = position + 9 + length
        if end > len(data):
            break  # cut short by the crash
        body = data[position + 9:end]
        try:
            if opcode == Opcode.HEADER:
                records.append(_read(Header, body))
            elif opcode == Opcode.SCHEMA:
                records.append(_read(Schema, body))
            elif opcode == Opcode.CHANNEL:
                records.append(_read(Channel, body))
            elif opcode == Opcode.MESSAGE:
                records.append(_read(Message, body, length))
            elif opcode == Opcode.METADATA:
                records.append(_read(Metadata, body))
            elif opcode == Opcode.CHUNK:
                chunk = _read(Chunk, body)
                records.extend(breakup_chunk(chunk, validate_crc=chunk.uncompressed_crc != 0))
            elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                break
        except Exception:  # noqa: B902 - any damaged record ends the readable part
            break
        position = end
    if not records or not isinstance(records[0], Header):
        raise ValueError(f'{path}: no MCAP header')
    return records


def recover_file(path, chunk_size=DEFAULT_CHUNK_SIZE):
    """Rewrite an incomplete MCAP file in place from its complete records; returns the number
    of messages kept. A complete file is left alone (returns None)."""
    if is_complete(path):
        return None
    records = complete_records(path)
    header = records[0]
    temporary = path + '.recovering'
    kept = 0
    with open(temporary, 'wb') as stream:
        writer = McapWriter(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        writer.start(profile=header.profile, library=header.library)
        schema_ids = {0: 0}
        channel_ids = {}
        for record in records[1:]:
            if isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data)
            elif isinstance(record, Channel) and record.id not in channel_ids:
                if record.schema_id in schema_ids:
                    channel_ids[record.id] = writer.register_channel(
                        record.topic, record.message_encoding, schema_ids[record.schema_id],
                        dict(record.metadata))
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time,
                                   record.data, record.publish_time, record.sequence)
                kept += 1
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(temporary, path)
    return kept


def _file_index(name):
    match = re.search(r'_(\d+)\.mcap$', name)
    return (int(match.group(1)) if match else -1, name)


def storage_files(directory):
    """The `.mcap` files of a bag directory, in split order (`_0`, `_1`, ...)."""
    names = [n for n in os.listdir(directory) if n.endswith('.mcap')]
    return [os.path.join(directory, n) for n in sorted(names, key=_file_index)]


def reindex(directory):
    """Recover the files of a bag directory and (re)write its `metadata.yaml`.

    Returns the new BagMetadata. Raises ValueError if the directory holds no `.mcap` file.
    """
    directory = os.path.normpath(os.fspath(directory))
    paths = storage_files(directory)
    if not paths:
        raise ValueError(f"'{directory}' holds no .mcap file")
    for path in paths:
        recover_file(path)
    metadata = merge_file_summaries(summarize_file(path) for path in paths)
    if not metadata.ros_distro:
        metadata.ros_distro = os.environ.get('ROS_DISTRO', '')
    metadata.write(directory)
    return metadata


__all__ = ['METADATA_FILENAME', 'complete_records', 'is_complete', 'recover_file', 'reindex',
           'storage_files']
