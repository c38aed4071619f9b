"""The printed model's singular inertia met for real, over ROS and on the twin.

Model `paper` (SPEC 1.2) is singular on the paper's own reference: every episode on it ends as
diverged with the reason `singular_inertia`. Shown with the executables as a user runs them:
`evaluate --model paper` reports the same divergence time over ROS as on the twin, and the
optimizer over ROS on that plant gives every such episode the divergence fitness, logs it,
keeps its workers and goes on to the twin's result.
"""

import csv
import json
import os
import re
import subprocess

from cyl_arm_ga.workers.processes import executable


RUN_TIMEOUT = 300.0  # s: seconds alone, minutes on a loaded machine
DIVERGENCE_KEYS = ('diverged', 'reason', 'diverged_at', 'steps')


def diverged_rows(run_directory):
    """The rows of a run's diverged.csv (one per diverged episode)."""
    with open(run_directory / 'diverged.csv', newline='') as stream:
        return list(csv.DictReader(stream))


def start_evaluate(processes, *arguments, env=None):
    return processes.start([executable('cyl_arm_ga', 'evaluate'), *arguments],
                           stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)


def report_of(process):
    stdout, stderr = process.communicate(timeout=RUN_TIMEOUT)
    assert process.returncode == 0, stdout + stderr
    return json.loads(stdout)


PRINTED_MODEL = ('--scenario', 'paper', '--model', 'paper')
PRESETS = ('conventional_smc', 'table2')


def test_evaluate_on_the_printed_model_diverges_at_the_same_time_over_ros_and_on_the_twin(
        processes, spare_domains):
    # every report at once: the twin's, and the ROS ones each on a domain of its own (each
    # spawns its worker in the same namespace)
    twins = [start_evaluate(processes, *PRINTED_MODEL, '--preset', preset, '--backend', 'twin')
             for preset in PRESETS]
    over_ros = [start_evaluate(processes, *PRINTED_MODEL, '--preset', preset, '--backend', 'ros',
                               env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
                for preset, domain in zip(PRESETS, spare_domains(len(PRESETS)))]
    default_model = start_evaluate(processes, '--scenario', '1khz_quick',
                                   '--preset', 'conventional_smc')
    for twin_process, ros_process in zip(twins, over_ros):
        ros = report_of(ros_process)
        twin = report_of(twin_process)
        for report in (twin, ros):
            assert report['model'] == 'paper' and report['fitness'] == 1e6, report
            assert report['diverged'] is True and report['reason'] == 'singular_inertia'
            assert 0.0 < report['diverged_at'] < 2.0
        assert {k: ros[k] for k in DIVERGENCE_KEYS} == {k: twin[k] for k in DIVERGENCE_KEYS}
    # the same presets on the default model run the whole episode, timed per step too
    report = report_of(default_model)
    assert report['diverged'] is False and report['steps'] == 250
    assert report['step_us'] == report['wall_time_s'] / 250 * 1e6 > 0


def optimizer(output_dir, namespace, *parameters):
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args', '-p',
               f'output_dir:={output_dir}']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    for parameter in parameters:
        command += ['-p', parameter]
    return subprocess.run(command, capture_output=True, text=True, timeout=RUN_TIMEOUT,
                          stdin=subprocess.DEVNULL)


def test_singular_episodes_over_ros_cost_the_penalty_and_the_ga_goes_on(tmp_path):
    """A small GA over ROS on the printed model: every individual's episode meets the singular
    M, each gets fitness 1e6 and a row of diverged.csv naming singular_inertia and its time,
    no worker is replaced, the GA runs all its generations, and the result is the twin run's."""
    settings = ('scenario:=1khz_quick', 'model:=paper', 'population_size:=4',
                'max_generations:=2', 'seed:=3', 'record:=none')
    twin = optimizer(tmp_path / 'twin', None, *settings, 'verify:=none')
    assert twin.returncode == 0, twin.stderr
    namespace = '/singular_plant'
    over_ros = optimizer(tmp_path / 'ros', namespace, *settings, 'evaluation:=ros',
                         'workers:=2', 'verify:=final')
    assert over_ros.returncode == 0, over_ros.stdout + over_ros.stderr
    result = json.loads((tmp_path / 'ros' / 'result.json').read_text())
    expected = json.loads((tmp_path / 'twin' / 'result.json').read_text())
    for key in ('best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason'):
        assert result[key] == expected[key], key
    assert result['model'] == 'paper' and result['best_fitness'] == 1e6
    assert result['generations'] == 2 and result['worker_replacements'] == 0
    history = (tmp_path / 'ros' / 'history.csv').read_text().splitlines()
    assert len(history) == 4  # header, generations 0, 1 and 2: the GA went on
    diverged = diverged_rows(tmp_path / 'ros')
    assert len(diverged) == result['evaluations']  # every episode met the singularity
    assert all(re.fullmatch(rf'{namespace}/w[12]', row['where']) for row in diverged)
    on_twin = diverged_rows(tmp_path / 'twin')
    assert [row['where'] for row in on_twin] == ['twin'] * len(diverged)
    assert all(row['reason'] == 'singular_inertia' and 0.0 <= float(row['diverged_at']) < 0.25
               and float(row['fitness']) == 1e6 for row in diverged)
    # the optimizer's table counts them in the generation's row, not one line each
    assert 'singular M' in over_ros.stdout and 'episode diverged' not in over_ros.stderr
    # the final check re-ran the best over ROS: same reason and time as on the twin
    assert result['verification'][-1]['ros_fitness'] == 1e6
