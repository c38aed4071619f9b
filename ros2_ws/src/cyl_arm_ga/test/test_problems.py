"""The GA's problems (cyl_arm_ga.tuning.problems) and the value they run (episode.EpisodeSpec): a
problem's fitness is the twin's, its episodes are each individual's, the chattering-weighted
fitness wraps another problem, and a spec refuses what no episode can run."""

import dataclasses
import math

import numpy as np
import pytest

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_ga.tuning.problems import ChatteringWeightedProblem
from cyl_arm_ga.tuning.problems import PlantSetProblem
from cyl_arm_ga.tuning.problems import TwinProblem
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import QuinticStep
from cyl_arm_smc.reference import Sine


CONVENTIONAL = load_preset('conventional_smc')
TABLE2 = load_preset('table2')   # diverges at 1 kHz (state_bound)


def population():
    rng = np.random.default_rng(4)
    random = np.column_stack([rng.uniform(5, 40, 3), rng.uniform(0.5, 2, 3),
                              rng.uniform(5, 40, 3), rng.uniform(0.5, 2, 3),
                              rng.uniform(5, 40, 3), rng.uniform(0.5, 2, 3),
                              rng.uniform(10, 100, (3, 3))])
    return np.vstack([CONVENTIONAL.genes, TABLE2.genes, random])


@pytest.fixture(scope='module')
def spec():
    return EpisodeSpec(dataclasses.replace(get_scenario('1khz'), duration=0.3), CONVENTIONAL)


def test_the_twin_problem_gives_the_twins_fitness_and_each_individuals_episode(spec):
    genes = population()
    problem = TwinProblem(spec)
    evaluation = problem(genes)
    np.testing.assert_array_equal(evaluation.fitness, Twin.of(spec).fitness(genes))
    assert evaluation.diverged.tolist() == [False, True, False, False, False]
    whole = TwinProblem(spec, whole=True)(genes)
    np.testing.assert_array_equal(whole.fitness, evaluation.fitness)
    for quick, full in zip(evaluation.episodes, whole.episodes):
        assert (quick.diverged, quick.reason, quick.diverged_at, quick.steps) == (
            full.diverged, full.reason, full.diverged_at, full.steps)
        if not full.diverged:
            assert quick.metrics['ise'] == pytest.approx(full.metrics['ise'], rel=1e-12)
    assert evaluation.fitness[1] == DIVERGED_FITNESS and whole.episodes[1].reason == 'state_bound'


def test_the_chattering_weighted_problem_wraps_the_whole_episodes_of_another(spec):
    genes = population()
    inner = TwinProblem(spec, whole=True)
    unweighted = ChatteringWeightedProblem(inner, 0.0)(genes)
    np.testing.assert_array_equal(unweighted.fitness, TwinProblem(spec)(genes).fitness)
    weighted = ChatteringWeightedProblem(inner, 1e-7, torque_weight=1e-5)(genes)
    for value, episode in zip(weighted.fitness, weighted.episodes):
        m = episode.metrics
        expected = (DIVERGED_FITNESS if episode.diverged else
                    m['ise'] + 1e-7 * m['chattering'] + 1e-5 * sum(m['tau_peak_per_joint']))
        assert value == expected
    assert weighted.fitness[0] > unweighted.fitness[0]
    with pytest.raises(ValueError, match='weights must be >= 0'):
        ChatteringWeightedProblem(inner, -1.0)


def test_a_plant_set_evaluation_holds_the_mean_objectives_and_the_plants_diverged_on():
    problem = PlantSetProblem('1khz_quick', plants=3, plant_seed=1)
    X = np.array([[*CONVENTIONAL.genes, 0.05], [*TABLE2.genes, 0.0]])
    evaluation = problem(X)
    per_plant = evaluation.plant_set
    assert per_plant.ise.shape == (2, 3)
    np.testing.assert_array_equal(evaluation.objectives, np.column_stack(
        [per_plant.ise.mean(axis=1), per_plant.chattering.mean(axis=1)]))
    assert evaluation.violation.tolist() == [0.0, 3.0]   # Table 2 diverges on every plant
    assert evaluation.diverged.tolist() == [False, True]
    np.testing.assert_array_equal(evaluation.fitness, evaluation.objectives[:, 0])


def test_a_spec_takes_the_tighter_torque_limit_and_the_scenarios_plant():
    scenario = dataclasses.replace(get_scenario('1khz'), torque_limit=(100.0, math.inf, 50.0))
    config = dataclasses.replace(CONVENTIONAL, torque_limit=(200.0, 300.0, math.inf))
    spec = EpisodeSpec(scenario, config)
    assert spec.controller.torque_limit == (100.0, 300.0, 50.0)
    assert spec.plant == scenario.plant_params() and spec.nominal == scenario.nominal_params()
    assert spec.reference == PAPER_REFERENCE
    other = spec.with_genes([1.0] * 9)
    assert other.controller.genes == (1.0,) * 9
    assert other.controller.torque_limit == spec.controller.torque_limit


def test_a_spec_refuses_what_no_episode_can_run():
    scenario = get_scenario('1khz')
    with pytest.raises(ValueError, match='one trajectory per joint'):
        EpisodeSpec(scenario, CONVENTIONAL, reference=(Sine(), Sine()))
    with pytest.raises(ValueError, match='sine reference'):
        EpisodeSpec(scenario, CONVENTIONAL, reference=(Sine(frequency=math.nan),) * 3)
    with pytest.raises(ValueError, match='controller must be a ControllerConfig'):
        EpisodeSpec(scenario, CONVENTIONAL.genes)
    with pytest.raises(ValueError, match='c2 .* must be > 0'):
        EpisodeSpec(scenario, CONVENTIONAL).with_genes([1.0, 0.0] * 3 + [1.0] * 3)


def test_the_twin_follows_the_specs_reference():
    """e_0 = q_d(0) − q_0 for a sine with an offset and a quintic step."""
    reference = (Sine(amplitude=0.5, frequency=0.5, phase=0.3, offset=0.2),
                 QuinticStep(start_position=0.0, end_position=0.4, start_time=0.1,
                             duration=0.15), Sine())
    scenario = dataclasses.replace(get_scenario('1khz'), duration=0.3)
    episode = twin_episode(EpisodeSpec(scenario, ControllerConfig(genes=CONVENTIONAL.genes),
                                       reference=reference))
    q0 = scenario.initial_state[:3]
    expected = [0.5 * math.sin(0.3) + 0.2 - q0[0], 0.0 - q0[1], 1.0 - q0[2]]
    assert episode.signals['error'][1][0].tolist() == pytest.approx(expected, rel=1e-12)
    assert episode.signals['reference'][1][-1, 1] == 0.4  # after the step (t = 0.299 s)
