"""The main job end to end, as a user runs it: `ros2 run cyl_arm_ga optimizer`.

Real processes over real DDS: the optimizer spawns its sim + smc workers, evaluates over ROS,
writes the run directory and the bag; the best gains file then drives a fresh smc.
"""

import csv
import json
import os
import signal
import subprocess
import time

import pytest
from rosbags.rosbag2 import Reader

from cyl_arm_ga.workers.episode_runner import RosEpisodeRunner
from cyl_arm_ga.workers.processes import executable
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import GENE_NAMES


RESULT_KEYS = {'best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason',
               'wall_time_s', 'scenario', 'seed', 'evaluation'}


def optimizer(output_dir, *parameters):
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args',
               '-p', f'output_dir:={output_dir}']
    for parameter in parameters:
        command += ['-p', parameter]
    return command


def run_optimizer(output_dir, *parameters, timeout=240):
    return subprocess.run(optimizer(output_dir, *parameters), capture_output=True, text=True,
                          timeout=timeout)


def small_run(*parameters):
    return ('scenario:=1khz_quick', 'population_size:=6', 'max_generations:=3', 'seed:=7',
            *parameters)


@pytest.fixture(scope='module')
def ros_run(tmp_path_factory):
    """A small GA over ROS on two spawned workers, recording the best episode."""
    output = tmp_path_factory.mktemp('ros_run') / 'run'
    result = run_optimizer(output, *small_run('evaluation:=ros', 'workers:=2', 'record:=best'))
    assert result.returncode == 0, result.stdout + result.stderr
    return output, result


def test_ros_run_writes_the_run_directory(ros_run):
    output, completed = ros_run
    for name in ('best_gains.yaml', 'result.json', 'history.csv', 'checkpoint.json'):
        assert (output / name).is_file(), name
    result = json.loads((output / 'result.json').read_text())
    assert RESULT_KEYS <= set(result)
    assert set(result['best_genes']) == set(GENE_NAMES)
    assert result['evaluation'] == 'ros' and result['scenario'] == '1khz_quick'
    assert result['generations'] == 3 and result['stop_reason'] == 'max_generations'
    with open(output / 'history.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert [int(r['generation']) for r in rows] == [0, 1, 2, 3]
    assert float(rows[-1]['best']) == result['best_fitness']
    # MATLAB-style iterative display and the closing line.
    assert 'Func-count' in completed.stdout
    assert 'ga stopped because' in completed.stdout
    # The final verification compared ROS with the twin.
    assert result['verification'][-1]['max_relative_difference'] <= 1e-9


def test_ros_run_equals_the_twin_run_with_the_same_seed(ros_run, tmp_path):
    output, _ = ros_run
    twin = run_optimizer(tmp_path / 'twin', *small_run('evaluation:=twin', 'verify:=none',
                                                       'record:=none'))
    assert twin.returncode == 0, twin.stderr
    over_ros = json.loads((output / 'result.json').read_text())
    in_process = json.loads((tmp_path / 'twin' / 'result.json').read_text())
    assert over_ros['best_genes'] == in_process['best_genes']
    assert over_ros['best_fitness'] == in_process['best_fitness']


def test_a_run_on_separate_sim_and_smc_processes_equals_the_run_on_composed_workers(
        ros_run, tmp_path):
    """By default each spawned worker is one `pair` process (its log says so); with
    compose_workers:=false a `sim` and an `smc` process, and the run, its verification and
    its recording come out as on the composed workers."""
    output, _ = ros_run
    assert len(list(output.glob('*_pair.log'))) == 2, sorted(p.name for p in output.iterdir())
    assert not list(output.glob('*_sim.log')) and not list(output.glob('*_smc.log'))
    separate = tmp_path / 'separate'
    completed = run_optimizer(separate, *small_run('evaluation:=ros', 'workers:=2',
                                                   'record:=best', 'compose_workers:=false'))
    assert completed.returncode == 0, completed.stdout + completed.stderr
    logs = sorted(p.name for p in separate.glob('*.log'))
    assert [len(list(separate.glob(f'*_{node}.log'))) for node in ('sim', 'smc', 'pair')] == \
        [2, 2, 0], logs
    composed = json.loads((output / 'result.json').read_text())
    result = json.loads((separate / 'result.json').read_text())
    assert result['best_genes'] == composed['best_genes']
    assert result['best_fitness'] == composed['best_fitness']
    assert result['verification'][-1]['max_relative_difference'] <= 1e-9
    assert (separate / 'bag' / 'metadata.yaml').is_file()


def test_best_gains_file_drives_smc_to_the_same_ise(ros_run, processes, ros_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    output, _ = ros_run
    result = json.loads((output / 'result.json').read_text())
    namespace = '/replay'
    processes.start([executable('cyl_arm_sim', 'sim'), '--ros-args', '-r',
                     f'__ns:={namespace}', '-p', 'scenario:=1khz_quick', '-p', 'mode:=lockstep',
                     '-p', 'autostart:=false'])
    processes.start([executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', f'__ns:={namespace}',
                     '--params-file', str(output / 'best_gains.yaml')])
    node = rclpy.create_node('replay_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    runner = RosEpisodeRunner(node, namespace, get_scenario('1khz_quick'), stall_timeout=30)
    try:
        deadline = time.monotonic() + 60
        while not runner.services_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert runner.services_ready(), f'no {namespace}/sim/reset or smc parameter service'
        runner.start(None)  # the gains the smc loaded from best_gains.yaml
        while not runner.poll():
            executor.spin_once(timeout_sec=0.05)
        episode = runner.result()
        assert episode.metrics['ise'] == result['best_fitness']
    finally:  # the node must leave the graph: later tests list every node of the domain
        runner.close()
        executor.shutdown()
        node.destroy_node()


def test_a_run_along_another_reference_is_verified_over_ros_along_it(tmp_path):
    """The reference the optimizer is given reaches the worker's smc: the verification's
    episode over ROS equals the twin's along it (to 1e-9), which it would not if the smc
    followed its own default."""
    result = run_optimizer(tmp_path / 'run', *small_run(
        'verify:=final', 'record:=none', 'reference.amplitude:=[0.5, 0.5, 0.5]',
        'reference.offset:=[0.2, 0.0, 0.1]'))
    assert result.returncode == 0, result.stdout + result.stderr
    written = json.loads((tmp_path / 'run' / 'result.json').read_text())
    assert written['reference']['reference.offset'] == [0.2, 0.0, 0.1]
    (verification,) = written['verification']
    assert verification['max_relative_difference'] <= 1e-9, verification
    assert verification['ros_fitness'] == pytest.approx(written['best_fitness'], rel=1e-9)


def test_ros_run_bag_holds_progress_and_the_best_episode(ros_run):
    output, _ = ros_run
    with Reader(output / 'bag') as bag:
        counts = {c.topic: c.msgcount for c in bag.connections}
    assert counts['/optimizer/best_fitness'] == 4
    assert counts['/optimizer/episode'] >= 1
    steps = get_scenario('1khz_quick').steps
    assert counts['/w1/joint_states'] >= steps + 1 or counts.get('/w2/joint_states', 0) >= steps


def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path, processes):
    settings = ('scenario:=paper', 'population_size:=10', 'max_generations:=40', 'seed:=3',
                'verify:=none', 'record:=none', 'stall_generations:=100')
    reference = run_optimizer(tmp_path / 'whole', *settings)
    assert reference.returncode == 0, reference.stderr
    killed = processes.start(optimizer(tmp_path / 'killed', *settings))
    checkpoint = tmp_path / 'killed' / 'checkpoint.json'
    deadline = time.monotonic() + 120
    generation = -1
    while time.monotonic() < deadline and generation < 10:
        time.sleep(0.05)
        try:
            generation = json.loads(checkpoint.read_text())['ga']['generation']
        except (OSError, ValueError):
            pass  # not written yet (it is replaced atomically, never half-written)
    assert 10 <= generation < 40, 'the run finished before it could be killed'
    os.killpg(killed.pid, signal.SIGKILL)
    killed.wait(timeout=10)
    resumed = run_optimizer(tmp_path / 'killed', *settings, 'resume:=true')
    assert resumed.returncode == 0, resumed.stderr
    whole = json.loads((tmp_path / 'whole' / 'result.json').read_text())
    again = json.loads((tmp_path / 'killed' / 'result.json').read_text())
    for key in ('best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason'):
        assert again[key] == whole[key], key
    assert (tmp_path / 'killed' / 'history.csv').read_text().count('\n') == 42


@pytest.mark.parametrize('parameter, message', [
    ('evaluation:=bogus', 'parameter evaluation'),
    ('scenario:=nowhere', 'parameter scenario'),
    ('population_size:=1', 'population_size'),
    ('record:=everything', 'parameter record'),
])
def test_bad_settings_exit_2_naming_the_parameter(tmp_path, parameter, message):
    result = run_optimizer(tmp_path / 'bad', parameter, timeout=60)
    assert result.returncode == 2
    assert message in result.stderr
    assert not (tmp_path / 'bad' / 'checkpoint.json').exists()


def test_unwritable_output_dir_is_refused_before_any_work(tmp_path):
    locked = tmp_path / 'locked'
    locked.mkdir()
    (locked / 'file').write_text('x')
    result = run_optimizer(locked / 'file' / 'run', timeout=60)
    assert result.returncode == 2
    assert 'output_dir' in result.stderr


@pytest.mark.parametrize('content, why', [
    (b'{"settings": {"scenario": "paper"}, "ga": {"generat', 'it ends early (truncated?)'),
    (b'generation 12\n', 'Expecting value at line 1 column 1'),
], ids=['truncated', 'not-json'])
def test_resume_from_an_unreadable_checkpoint_exits_2_naming_it_and_keeps_it(
        tmp_path, content, why):
    checkpoint = tmp_path / 'run' / 'checkpoint.json'
    checkpoint.parent.mkdir()
    checkpoint.write_bytes(content)
    before = checkpoint.stat()
    result = run_optimizer(tmp_path / 'run', 'resume:=true', timeout=60)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f'optimizer: resume: {checkpoint} is not JSON: {why}'], result.stderr
    assert checkpoint.read_bytes() == content
    assert checkpoint.stat().st_mtime_ns == before.st_mtime_ns
