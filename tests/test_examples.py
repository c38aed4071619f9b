"""The scripts in examples/ run as a user runs them, and print what their docstrings promise:
numbers checked against the library (and, for the bag, against the run that wrote it)."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_ga.tuning.deployment import plant_set_metrics
from cyl_arm_ga.tuning.deployment import PlantSetProblem
from cyl_arm_ga.workers.processes import executable
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.presets import parameters_from_file


EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        'examples')
TIMEOUT = 300.0  # s: seconds alone, minutes on a loaded machine
NUMBER = r'[-+0-9.e]+'


def run_example(name, *arguments):
    completed = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *arguments],
                               capture_output=True, text=True, timeout=TIMEOUT,
                               stdin=subprocess.DEVNULL)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return completed.stdout


def test_every_example_says_what_it_shows_and_is_short():
    names = sorted(n for n in os.listdir(EXAMPLES) if n.endswith('.py'))
    assert 3 <= len(names) <= 5, names
    for name in names:
        with open(os.path.join(EXAMPLES, name)) as stream:
            text = stream.read()
        assert text.startswith('"""'), name
        assert len(text.splitlines()) < 60, name


def test_no_example_imports_ros():
    """Each example's imports in a fresh interpreter load neither rclpy nor a message
    package (the examples use the ROS-free library under the nodes)."""
    for name in sorted(n for n in os.listdir(EXAMPLES) if n.endswith('.py')):
        path = os.path.join(EXAMPLES, name)
        probe = ('import importlib.util, sys\n'
                 f'spec = importlib.util.spec_from_file_location("example", {path!r})\n'
                 'spec.loader.exec_module(importlib.util.module_from_spec(spec))\n'
                 'print(sorted(m for m in sys.modules if m.split(".")[0] in '
                 '("rclpy", "std_msgs", "sensor_msgs")))')
        completed = subprocess.run([sys.executable, '-c', probe], capture_output=True,
                                   text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
        assert completed.returncode == 0, completed.stderr
        assert completed.stdout.strip() == '[]', (name, completed.stdout)


def test_simulate_episode_prints_the_twins_metrics():
    output = run_example('simulate_episode.py', 'conventional_smc', '1khz')
    episode = twin_episode(EpisodeSpec(get_scenario('1khz'), load_preset('conventional_smc')))
    for name in ('ise', 'iae', 'itae', 'e_max', 'chattering', 'tau_peak'):
        printed = float(re.search(rf'^  {name} +({NUMBER}) +per joint', output, re.M)[1])
        assert printed == pytest.approx(episode.metrics[name], rel=1e-5), name


def test_simulate_episode_says_where_an_episode_diverged():
    output = run_example('simulate_episode.py', 'table2', '1khz')
    assert 'diverged: state_bound at t = 0.002 s' in output


def test_perturbed_plants_prints_each_plant_and_the_mean_over_the_set():
    output = run_example('perturbed_plants.py', 'fuzzy_smc', '1khz_deploy', '6')
    rows = re.findall(rf'^ +(\d+) +({NUMBER}) +({NUMBER}) +({NUMBER}) +\((.*)\) +({NUMBER}) '
                      rf'+({NUMBER}) +({NUMBER})$', output, re.M)
    assert [int(r[0]) for r in rows] == list(range(6))
    assert rows[0][1:4] == ('12.63', '23.74', '1.000')   # plant 0: the nominal plant
    assert rows[0][4].replace(' ', '') == '0.00,0.00,0.00'
    assert len({r[1:4] for r in rows}) == 6             # the others perturbed, each its own
    expected = plant_set_metrics(load_preset('fuzzy_smc'), '1khz_deploy', seed=2, count=6)
    mean = re.search(rf'mean over the 6 bounded plants: ISE ({NUMBER}), chattering '
                     rf'({NUMBER}), e_max ({NUMBER}) \(0 diverged\)', output)
    assert mean, output
    assert float(mean[1]) == pytest.approx(expected['mean_ise'], rel=1e-3)
    assert float(mean[2]) == pytest.approx(expected['mean_chattering'], rel=1e-3)
    assert float(mean[3]) == pytest.approx(expected['mean_e_max'], rel=1e-2)


def test_tune_for_deployment_writes_gains_that_give_the_chosen_point(tmp_path):
    gains = tmp_path / 'gains.yaml'
    output = run_example('tune_for_deployment.py', str(gains))
    assert len(re.findall(r'^generation +\d+:', output, re.M)) == 7   # generations 0 … 6
    chosen = re.search(rf'^ +({NUMBER}) +({NUMBER}) +<- chosen$', output, re.M)
    fuzzy = re.search(rf'^  fuzzy_smc +mean ISE ({NUMBER}), mean chattering ({NUMBER})$',
                      output, re.M)
    assert chosen and fuzzy, output
    assert float(chosen[2]) <= float(fuzzy[2])   # within the chattering limit
    config = config_from_parameters(parameters_from_file(str(gains)), source=str(gains))
    # the gains file, evaluated again on the example's tuning plants, is the chosen point
    problem = PlantSetProblem('1khz_deploy', plants=3, plant_seed=1)
    objectives = problem(np.array([[*config.genes, config.boundary_layer]])).objectives[0]
    assert objectives[0] == pytest.approx(float(chosen[1]), rel=1e-3)
    assert objectives[1] == pytest.approx(float(chosen[2]), rel=1e-3)


def test_read_run_bag_recomputes_the_runs_fitness_from_its_bag(tmp_path):
    run = tmp_path / 'run'
    optimizer = subprocess.run(
        [executable('cyl_arm_ga', 'optimizer'), '--ros-args', '-p', 'scenario:=1khz_quick',
         '-p', 'population_size:=4', '-p', 'max_generations:=1', '-p', 'seed:=1',
         '-p', f'output_dir:={run}', '-r', '__ns:=/examples_bag'],
        capture_output=True, text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    assert optimizer.returncode == 0, optimizer.stdout + optimizer.stderr
    output = run_example('read_run_bag.py', str(run))
    assert re.search(r'^/examples_bag/w1/joint_states +sensor_msgs/msg/JointState +251 '
                     r'messages$', output, re.M), output
    numbers = re.search(rf'ISE from the bag ({NUMBER}), fitness in the marker ({NUMBER}), '
                        rf'best_fitness in result.json ({NUMBER})', output)
    assert numbers, output
    best = json.loads((run / 'result.json').read_text())['best_fitness']
    assert [float(v) for v in numbers.groups()] == pytest.approx([best] * 3, rel=1e-9)
