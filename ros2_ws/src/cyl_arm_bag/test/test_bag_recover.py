"""Crash safety: a writer killed with SIGKILL leaves every complete chunk readable.

The writer runs in a child process that kills itself mid-bag; `reindex` then restores the
files and `metadata.yaml`, and the independent `rosbags` reader must accept the result.
"""

import os
import shutil
import signal
import sys
import textwrap

from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
from std_msgs.msg import Float64MultiArray

from cyl_arm_bag import BagReader
from cyl_arm_bag import BagWriter
from cyl_arm_bag import reindex
from cyl_arm_bag.recover import is_complete


T0 = 1_700_000_000_000_000_000

WRITER = textwrap.dedent('''
    import os, signal, sys
    from std_msgs.msg import Float64MultiArray
    from cyl_arm_bag import BagWriter

    interval = float(sys.argv[5]) if sys.argv[5] else None
    bag = BagWriter(sys.argv[1], chunk_size=int(sys.argv[2]), flush_interval=interval)
    for i in range(int(sys.argv[3])):
        bag.write_message('/values', Float64MultiArray(data=[float(i)] * 8), T0 + i * 1000)
        if i + 1 == int(sys.argv[4]):
            bag.flush()
    os.kill(os.getpid(), signal.SIGKILL)
''').replace('T0', str(T0))


def values(path):
    """First element of each message, read with rosbags (strict metadata and CDR checks)."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with RosbagsReader(path) as reader:
        return [int(typestore.deserialize_cdr(data, c.msgtype).data[0])
                for c, _, data in reader.messages()]


def killed_writer(processes, path, chunk_size, count, flush_after, flush_interval=''):
    child = processes.start([sys.executable, '-c', WRITER, str(path), str(chunk_size),
                             str(count), str(flush_after), str(flush_interval)])
    output, _ = child.communicate(timeout=30)
    assert child.returncode == -signal.SIGKILL, output


def test_kill_9_keeps_everything_flushed(tmp_path, processes):
    bag = tmp_path / 'killed'
    # one big chunk: only the 300 messages flushed before the kill are on disk
    killed_writer(processes, bag, chunk_size=1 << 20, count=350, flush_after=300)
    assert os.listdir(bag) == ['killed_0.mcap']
    assert not is_complete(bag / 'killed_0.mcap')
    metadata = reindex(bag)
    assert metadata.message_count == 300
    assert metadata.starting_time == T0 and metadata.duration == 299 * 1000
    assert metadata.topics[0].name == '/values'
    assert metadata.topics[0].type == 'std_msgs/msg/Float64MultiArray'
    assert metadata.topics[0].type_description_hash.startswith('RIHS01_')
    assert is_complete(bag / 'killed_0.mcap')
    assert values(bag) == list(range(300))


def test_small_chunks_survive_up_to_the_last_complete_one(tmp_path, processes):
    bag = tmp_path / 'chunks'
    killed_writer(processes, bag, chunk_size=2048, count=500, flush_after=0)
    kept = reindex(bag).message_count
    assert 400 < kept < 500  # only the open chunk (< 2 KiB of messages) is lost
    assert values(bag) == list(range(kept))


def test_a_flush_interval_bounds_the_loss(tmp_path, processes):
    bag = tmp_path / 'timed'
    killed_writer(processes, bag, chunk_size=1 << 20, count=200, flush_after=0,
                  flush_interval=0.0)  # a chunk per message: nothing is lost
    assert reindex(bag).message_count == 200
    assert values(bag) == list(range(200))


def test_a_file_cut_anywhere_recovers_a_prefix(tmp_path):
    with BagWriter(tmp_path / 'whole', chunk_size=4096) as bag:
        for i in range(400):
            bag.write_message('/values', Float64MultiArray(data=[float(i)] * 8), T0 + i)
    whole = (tmp_path / 'whole' / 'whole_0.mcap').read_bytes()
    kept = []
    for fraction in (0.05, 0.3, 0.55, 0.8, 0.97):
        cut = tmp_path / f'cut{int(fraction * 100)}'
        cut.mkdir()
        (cut / 'cut_0.mcap').write_bytes(whole[:int(len(whole) * fraction)])
        reindex(cut)
        kept.append(values(cut))
    counts = [len(k) for k in kept]
    assert counts == sorted(counts) and counts[-1] > 300
    assert all(k == list(range(len(k))) for k in kept)


def test_reindex_of_a_closed_bag_rebuilds_the_same_metadata(tmp_path):
    with BagWriter(tmp_path / 'b', chunk_size=4096, max_bagfile_size=8000) as bag:
        for i in range(300):
            bag.write_message('/values', Float64MultiArray(data=[float(i)] * 8), T0 + i)
    original = (tmp_path / 'b' / 'metadata.yaml').read_text()
    shutil.copytree(tmp_path / 'b', tmp_path / 'copy')
    os.remove(tmp_path / 'copy' / 'metadata.yaml')
    reindex(tmp_path / 'copy')
    assert (tmp_path / 'copy' / 'metadata.yaml').read_text() == original
    assert len(BagReader(tmp_path / 'copy').metadata.files) > 2
