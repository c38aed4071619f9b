"""Tuning for deployment (cyl_arm_ga.tuning.deployment): settings refused by name, the
choice of the point, determinism, and what must be shown (SPEC 5.1): the default tuning's
chosen point dominates both presets on the 30 acceptance plants it never saw."""

import math
import subprocess
import sys

import numpy as np
import pytest

from cyl_arm_ga.tuning.deployment import choose
from cyl_arm_ga.tuning.deployment import config_of
from cyl_arm_ga.tuning.deployment import ParetoSettings
from cyl_arm_ga.tuning.deployment import ParetoTuning
from cyl_arm_ga.tuning.deployment import plant_set_metrics
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset


@pytest.mark.parametrize('settings, message', [
    ({'plants': 0}, 'parameter plants: an integer >= 1'),
    ({'plant_seed': -1}, 'parameter plant_seed: an integer >= 0'),
    ({'chattering_limit': -1.0}, 'parameter chattering_limit: a number >= 0'),
    ({'chattering_limit': math.nan}, 'parameter chattering_limit: a number >= 0'),
    ({'population_size': 2}, 'population_size'),
])
def test_bad_settings_are_refused_naming_the_parameter(settings, message):
    with pytest.raises(ValueError, match=message):
        ParetoSettings(**settings)


def test_the_chosen_point_is_the_lowest_ise_within_the_chattering_limit():
    F = np.array([[0.1, 9e5], [0.2, 5e4], [0.3, 1e4], [0.05, 2e6]])
    feasible = np.zeros(4)
    assert choose(F, feasible, 1e6) == (0, True)
    assert choose(F, feasible, 6e4) == (1, True)
    assert choose(F, feasible, math.inf) == (3, True)
    # A diverging point is never chosen, however good its objectives.
    assert choose(F, np.array([1.0, 0.0, 0.0, 0.0]), 1e6) == (1, True)
    # None within the limit: the least chattering, flagged; none feasible: no choice.
    assert choose(F, feasible, 1e3) == (2, False)
    assert choose(F, np.ones(4), 1e6) == (None, False)


def run_to_end(settings):
    """NSGA-II on the plant set, generation by generation to its end, writing nothing."""
    tuning = ParetoTuning(settings)
    while not tuning.done:
        tuning.step()
    return tuning.result()


def test_same_seed_same_front_and_the_choice_is_on_it():
    settings = ParetoSettings(plants=2, population_size=8, max_generations=3, seed=4)
    a, b = run_to_end(settings), run_to_end(settings)
    assert np.array_equal(a.front_x, b.front_x) and np.array_equal(a.front_f, b.front_f)
    assert a.evaluations == 32 and a.front_diverged.shape == (a.front_x.shape[0], 2)
    if a.chosen is not None:
        assert not a.front_diverged[a.chosen].any()
        assert a.chosen_config.boundary_layer == a.front_x[a.chosen, 9]
    other = run_to_end(ParetoSettings(plants=2, population_size=8, max_generations=3, seed=5))
    assert not np.array_equal(other.front_x, a.front_x)


def test_the_default_limit_is_the_fuzzy_presets_mean_chattering_on_the_tuning_plants():
    tuning = ParetoTuning(ParetoSettings(plants=3, population_size=4, max_generations=0))
    fuzzy = plant_set_metrics(load_preset('fuzzy_smc'), '1khz_deploy', seed=1, count=3)
    assert tuning.chattering_limit == pytest.approx(fuzzy['mean_chattering'], rel=1e-12)
    assert tuning.presets['conventional_smc']['diverged_plants'] == 0


@pytest.fixture(scope='module')
def default_tuning():
    """The default deployment tuning (SPEC 5.1 defaults, as `make run` runs it)."""
    return run_to_end(ParetoSettings())


@pytest.mark.slow  # the default tuning: a search of about a minute
def test_the_default_tuning_dominates_both_presets_on_the_acceptance_plants(default_tuning):
    assert default_tuning.success, default_tuning.message
    chosen = default_tuning.chosen_config
    for scenario in ('1khz_deploy', '1khz_deploy_disturbed'):
        mine = plant_set_metrics(chosen, scenario)
        assert mine['diverged'] == 0, scenario
        for preset in ('conventional_smc', 'fuzzy_smc'):
            theirs = plant_set_metrics(load_preset(preset), scenario)
            assert theirs['diverged'] == 0
            for metric in ('mean_ise', 'mean_chattering', 'mean_e_max'):
                assert mine[metric] < theirs[metric], (scenario, preset, metric, mine, theirs)
    # Near the independent search's point: ISE ~0.11 at chattering ~5e4, e_max ~0.03.
    nominal = plant_set_metrics(chosen, '1khz_deploy')
    disturbed = plant_set_metrics(chosen, '1khz_deploy_disturbed')
    assert nominal['mean_ise'] < 0.15 and nominal['mean_chattering'] < 1e5
    assert disturbed['mean_e_max'] < 0.05


def test_the_chosen_config_carries_its_boundary_layer_and_the_scenarios_limits():
    genes = [20.0, 1.0, 20.0, 1.0, 20.0, 1.0, 50.0, 50.0, 50.0, 0.3]
    config = config_of(genes, get_scenario('1khz_deploy'))
    assert config.law == 'smc' and config.boundary_layer == 0.3
    assert config.genes == tuple(genes[:9])


def test_the_tuning_core_is_ros_free():
    """The deployment tuning imports without ROS: no rclpy, messages or plotting."""
    program = ('import sys, cyl_arm_ga.tuning.deployment; print(sorted({m.split(".")[0] for m in '
               'sys.modules} & {"rclpy", "std_msgs", "sensor_msgs", "matplotlib"}))')
    out = subprocess.run([sys.executable, '-c', program], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '[]'
