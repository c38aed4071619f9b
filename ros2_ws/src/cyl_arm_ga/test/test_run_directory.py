"""The run directory's checkpoint: a resume from a file that is not one is refused, clearly."""

import json

import pytest

from cyl_arm_ga.tuning.run_directory import CHECKPOINT
from cyl_arm_ga.tuning.run_directory import RunDirectory
from cyl_arm_ga.tuning.run_directory import RunDirectoryError


CHECKPOINT_TEXT = json.dumps({'settings': {'scenario': 'paper'}, 'ga': {'generation': 3},
                              'elapsed_s': 1.5, 'verified': []}, indent=2) + '\n'


def directory_with(tmp_path, content):
    (tmp_path / CHECKPOINT).write_bytes(content)
    return RunDirectory(tmp_path)


def test_a_whole_checkpoint_reads_back(tmp_path):
    directory = directory_with(tmp_path, CHECKPOINT_TEXT.encode())
    directory.prepare(resume=True)
    assert directory.read_checkpoint() == json.loads(CHECKPOINT_TEXT)


@pytest.mark.parametrize('content, why', [
    (CHECKPOINT_TEXT.encode()[:40], 'is not JSON: it ends early (truncated?)'),
    (b'', 'is not JSON: it ends early (truncated?)'),
    (b'generation 12\n', 'is not JSON: Expecting value at line 1 column 1'),
    (b'{"ga": {}} trailing', 'is not JSON: Extra data at line 1 column 12'),
    (b'\xff\xfe{}', 'is not JSON: not UTF-8 text at byte 0'),
    (b'[1, 2]', 'is not a checkpoint: not a JSON object'),
    (b'{}', 'is not a checkpoint: it lacks settings, elapsed_s, ga'),
    (b'{"settings": {}, "ga": {}}', 'is not a checkpoint: it lacks elapsed_s'),
    (b'{"objective": "pareto", "settings": {}, "ga": {}, "elapsed_s": 1}',
     'is not a checkpoint: it lacks nsga2'),
    (b'{"objective": "fastest", "settings": {}, "elapsed_s": 1}',
     "is not a checkpoint: unknown objective 'fastest'"),
], ids=['truncated', 'empty', 'text', 'extra-data', 'binary', 'a-list', 'an-empty-object',
        'lacks-a-key', 'pareto-lacks-its-state', 'unknown-objective'])
def test_a_checkpoint_that_is_not_one_is_refused_naming_the_file_and_left_as_it_is(
        tmp_path, content, why):
    directory = directory_with(tmp_path, content)
    with pytest.raises(RunDirectoryError) as refusal:
        directory.read_checkpoint()
    assert str(refusal.value) == f'resume: {tmp_path / CHECKPOINT} {why}'
    assert (tmp_path / CHECKPOINT).read_bytes() == content
