"""`optimizer -p objective:=pareto` as a user runs it: the run directory (front.csv, the front
figure, best_gains.yaml that smc loads with its boundary layer, result.json), the progress
topics, refusals naming the parameter, and a killed run resuming to the uninterrupted result."""

import csv
import json
import os
import signal
import subprocess
import time

import pytest

from cyl_arm_ga.tuning.deployment import PARETO_GENE_NAMES
from cyl_arm_ga.workers.processes import executable
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import parameters_from_file


SMALL = ('objective:=pareto', 'plants:=2', 'population_size:=8', 'max_generations:=4',
         'seed:=3')


def optimizer(output_dir, *parameters):
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args',
               '-p', f'output_dir:={output_dir}']
    for parameter in parameters:
        command += ['-p', parameter]
    return command


def run_optimizer(output_dir, *parameters, timeout=240):
    return subprocess.run(optimizer(output_dir, *parameters), capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def small_run(tmp_path_factory):
    output = tmp_path_factory.mktemp('pareto') / 'run'
    completed = run_optimizer(output, *SMALL)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return output, completed


def test_a_pareto_run_writes_the_front_the_figure_and_the_choice(small_run):
    output, completed = small_run
    for name in ('front.csv', 'front.png', 'best_gains.yaml', 'result.json', 'history.csv',
                 'checkpoint.json'):
        assert (output / name).is_file(), name
    result = json.loads((output / 'result.json').read_text())
    assert result['objective'] == 'pareto' and result['scenario'] == '1khz_deploy'
    assert result['plants'] == 2 and result['plant_seed'] == 1
    assert result['generations'] == 4 and result['evaluations'] == 40
    limit = result['chattering_limit']
    assert limit == pytest.approx(result['presets']['fuzzy_smc']['mean_chattering'])
    with open(output / 'front.csv') as stream:
        rows = list(csv.DictReader(stream))
    assert list(rows[0])[:10] == list(PARETO_GENE_NAMES)
    assert {'mean_ise', 'mean_chattering', 'diverged_plants', 'diverged_plant_0',
            'diverged_plant_1', 'chosen'} <= set(rows[0])
    assert len(rows) == len(result['front'])
    # The chosen row: the lowest mean ISE among rows within the limit that never diverged.
    eligible = [r for r in rows if float(r['mean_chattering']) <= limit
                and int(r['diverged_plants']) == 0]
    best = min(eligible, key=lambda r: float(r['mean_ise']))
    assert best['chosen'] == '1' and sum(r['chosen'] == '1' for r in rows) == 1
    assert float(best['mean_ise']) == result['chosen']['mean_ise']
    # MATLAB gamultiobj-like display and the closing lines.
    assert 'Func-count' in completed.stdout and 'nsga-ii stopped because' in completed.stdout
    assert '-p scenario:=1khz_deploy' in completed.stdout
    # The chosen gains over ROS (lockstep, nominal plant) equal the twin's.
    (check,) = result['verification']
    assert check['max_relative_difference'] <= 1e-9
    assert 'verified over ROS' in completed.stdout


def test_best_gains_yaml_loads_with_its_boundary_layer(small_run):
    output, _ = small_run
    result = json.loads((output / 'result.json').read_text())
    path = output / 'best_gains.yaml'
    config = config_from_parameters(parameters_from_file(str(path)), source=str(path))
    genes = result['chosen']['genes']
    assert config.law == 'smc'
    assert config.boundary_layer == genes['boundary_layer'] > 0
    assert config.genes == tuple(genes[name] for name in PARETO_GENE_NAMES[:9])
    assert 'Tuned for deployment' in path.read_text().splitlines()[0]


def test_the_progress_topics_carry_the_chosen_point(tmp_path, ros_context, processes):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64
    from std_msgs.msg import Float64MultiArray
    node = rclpy.create_node('pareto_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    seen = {'chattering': [], 'genes': []}
    node.create_subscription(Float64, '/optimizer/best_chattering',
                             lambda m: seen['chattering'].append(m.data), 100)
    node.create_subscription(Float64MultiArray, '/optimizer/best_genes',
                             lambda m: seen['genes'].append(m), 100)
    # Long enough that discovery completes while it runs (each generation is published).
    try:
        process = processes.start(optimizer(tmp_path / 'run', *SMALL[:-2],
                                            'max_generations:=400', 'verify:=none'))
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (seen['chattering'] and seen['genes']):
            executor.spin_once(timeout_sec=0.1)
        os.killpg(process.pid, signal.SIGINT)
        process.wait(timeout=30)
    finally:  # the node must leave the graph: later tests list every node of the domain
        executor.shutdown()
        node.destroy_node()
    assert seen['chattering'], 'no /optimizer/best_chattering message arrived in 120 s'
    assert seen['genes'], 'no /optimizer/best_genes message arrived in 120 s'
    genes = seen['genes'][-1]
    assert genes.layout.dim[0].label == ','.join(PARETO_GENE_NAMES) and len(genes.data) == 10
    assert process.returncode == 130   # a stop keeps the checkpoint


def test_killed_pareto_run_resumes_to_the_uninterrupted_result(tmp_path, processes):
    settings = ('objective:=pareto', 'plants:=2', 'population_size:=10',
                'max_generations:=30', 'seed:=5', 'verify:=none')
    whole = run_optimizer(tmp_path / 'whole', *settings)
    assert whole.returncode == 0, whole.stderr
    killed = processes.start(optimizer(tmp_path / 'killed', *settings))
    checkpoint = tmp_path / 'killed' / 'checkpoint.json'
    deadline = time.monotonic() + 120
    generation = -1
    while time.monotonic() < deadline and generation < 5:
        time.sleep(0.02)
        try:
            generation = json.loads(checkpoint.read_text())['nsga2']['generation']
        except (OSError, ValueError):
            pass  # not written yet (replaced atomically, never half-written)
    assert 5 <= generation < 30, 'the run finished before it could be killed'
    os.killpg(killed.pid, signal.SIGKILL)
    killed.wait(timeout=10)
    resumed = run_optimizer(tmp_path / 'killed', 'resume:=true', 'verify:=none')
    assert resumed.returncode == 0, resumed.stderr
    a = json.loads((tmp_path / 'whole' / 'result.json').read_text())
    b = json.loads((tmp_path / 'killed' / 'result.json').read_text())
    for key in ('front', 'chosen', 'chattering_limit', 'generations', 'evaluations',
                'stop_reason', 'seed', 'plants'):
        assert b[key] == a[key], key   # the search settings came from the checkpoint
    assert ((tmp_path / 'killed' / 'front.csv').read_text()
            == (tmp_path / 'whole' / 'front.csv').read_text())
    assert (tmp_path / 'killed' / 'history.csv').read_text().count('\n') == 32


def assert_close(a, b, what):
    assert a == pytest.approx(b, rel=1e-9, abs=0.0), what


def assert_same_point(over_ros, in_process, what):
    assert set(over_ros['genes']) == set(PARETO_GENE_NAMES), what
    for name in PARETO_GENE_NAMES:
        assert_close(over_ros['genes'][name], in_process['genes'][name], f'{what}: {name}')
    for key in ('mean_ise', 'mean_chattering'):
        assert_close(over_ros[key], in_process[key], f'{what}: {key}')


ROS_BUDGET = ('objective:=pareto', 'scenario:=1khz_quick', 'plants:=2', 'population_size:=4',
              'max_generations:=1', 'seed:=3')


@pytest.fixture(scope='module')
def twin_result(tmp_path_factory):
    """result.json of the ROS_BUDGET run on the twin."""
    output = tmp_path_factory.mktemp('pareto_twin') / 'run'
    completed = run_optimizer(output, *ROS_BUDGET, 'verify:=none')
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return json.loads((output / 'result.json').read_text())


def assert_equals_the_twin_run(output, twin):
    """result.json in `output`: the twin run's front and chosen point, to 1e-9 relative."""
    result = json.loads((output / 'result.json').read_text())
    assert (result['evaluation'], twin['evaluation']) == ('ros', 'twin')
    assert result['episodes'] == 16
    assert result['chosen'] is not None, 'no gain set stayed bounded on both plants'
    assert_same_point(result['chosen'], twin['chosen'], 'chosen')
    assert result['chosen']['limit_met'] == twin['chosen']['limit_met']
    assert len(result['front']) == len(twin['front'])
    for k, (p, q) in enumerate(zip(result['front'], twin['front'])):
        assert_same_point(p, q, f'front point {k}')
        assert p['diverged_plants'] == q['diverged_plants']
    (check,) = result['verification']
    assert check['max_relative_difference'] <= 1e-9


def test_a_pareto_run_on_two_spawned_workers_equals_the_twin_run(tmp_path, twin_result):
    """Every (gain set, plant) pair an episode on one of two spawned workers."""
    completed = run_optimizer(tmp_path / 'ros', *ROS_BUDGET, 'evaluation:=ros', 'workers:=2')
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert len(list((tmp_path / 'ros').glob('*_pair.log'))) == 2
    assert_equals_the_twin_run(tmp_path / 'ros', twin_result)


def test_a_pareto_run_on_an_attached_worker_equals_the_twin_run(tmp_path, twin_result,
                                                                processes):
    """The plant set's episodes and the verification on a worker started by someone else."""
    namespace = f'/pareto_attached_{os.getpid()}'
    processes.start([executable('cyl_arm_ga', 'pair'), '--ros-args', '-r',
                     f'__ns:={namespace}', '-p', 'scenario:=1khz_quick', '-p',
                     'mode:=lockstep', '-p', 'autostart:=false'])
    completed = run_optimizer(tmp_path / 'ros', *ROS_BUDGET, 'evaluation:=ros',
                              'spawn_workers:=false', f"worker_namespaces:=['{namespace}']")
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert not list((tmp_path / 'ros').glob('*.log')), 'the run spawned workers of its own'
    assert_equals_the_twin_run(tmp_path / 'ros', twin_result)


@pytest.mark.parametrize('parameter, message', [
    ('objective:=fastest', "parameter objective: one of 'ise'"),
    ('plants:=0', 'parameter plants: an integer >= 1'),
    ('plant_seed:=-1', 'parameter plant_seed: an integer >= 0'),
    ('chattering_limit:=-5.0', 'parameter chattering_limit: a number >= 0'),
    ('chattering_limit:=.nan', 'parameter chattering_limit: a number >= 0'),
    ('chattering_limit:=lots', 'parameter chattering_limit: a number >= 0'),
    ('law:=fuzzy_smc', 'parameter law'),
])
def test_bad_pareto_settings_exit_2_naming_the_parameter(tmp_path, parameter, message):
    result = run_optimizer(tmp_path / 'bad', 'objective:=pareto', parameter, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr
    assert not (tmp_path / 'bad' / 'checkpoint.json').exists()


def test_ise_gains_say_they_were_tuned_without_delay_and_limits(tmp_path):
    completed = run_optimizer(tmp_path / 'ise', 'scenario:=1khz_quick', 'population_size:=6',
                              'max_generations:=2', 'verify:=none', 'record:=none')
    assert completed.returncode == 0, completed.stderr
    header = (tmp_path / 'ise' / 'best_gains.yaml').read_text()
    for text in (completed.stdout, header):
        assert 'Tuned without actuation delay or actuator limits' in text
        assert 'objective:=pareto' in text
