"""The optimizer's settings without a node: a study that runs the GA (studies/comparison.py)
builds TuningSettings directly, and must get exactly what the optimizer node's parameters
give; the reference a run tunes for (reference.*)."""

import json
import math

import pytest
from rclpy.parameter import Parameter

from cyl_arm_ga.commands.optimizer_node import OptimizerNode
from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_ga.tuning.ise_search import run_on_twin
from cyl_arm_ga.tuning.ise_start import run_spec
from cyl_arm_ga.tuning.settings import SettingsError
from cyl_arm_ga.tuning.settings import TuningSettings
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import parameters_from_file
from cyl_arm_smc.reference import Sine
from cyl_arm_smc.reference import sines_of_parameters


def load_gains(path):
    return config_from_parameters(parameters_from_file(path), source=str(path))


def node_settings(context, values):
    node = OptimizerNode(context=context,
                         parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    try:
        return node.settings()
    finally:
        node.destroy_node()


def test_default_settings_validate_to_the_nodes_settings(ros_context, tmp_path):
    for values in ({'output_dir': str(tmp_path / 'a')},
                   {'output_dir': str(tmp_path / 'b'), 'scenario': '1khz_quick', 'seed': 3,
                    'evaluation': 'twin', 'verify': 'none', 'record': 'none',
                    'population_size': 10, 'max_generations': 15},
                   {'output_dir': str(tmp_path / 'c'), 'objective': 'pareto'}):
        assert TuningSettings(**values) == node_settings(ros_context, values), values


def twin_settings(output_dir, **values):
    values = {'scenario': '1khz_quick', 'evaluation': 'twin', 'verify': 'none',
              'record': 'none', 'population_size': 6, 'max_generations': 2, 'seed': 5, **values}
    return TuningSettings(output_dir=str(output_dir)).with_values(values)


def test_the_reference_parameters_reach_the_node_as_plain_lists(ros_context, tmp_path):
    amplitude = [0.5, 0.25, 0.125]
    settings = node_settings(ros_context, {'output_dir': str(tmp_path),
                                           'reference.amplitude': amplitude})
    assert settings.reference['reference.amplitude'] == amplitude
    assert settings.reference['reference.frequency'] == [1.0, 1.0, 1.0]
    assert run_spec(get_scenario('paper'), settings).reference == (
        Sine(amplitude=0.5), Sine(amplitude=0.25), Sine(amplitude=0.125))


@pytest.mark.parametrize('values, message', [
    ({'reference.amplitude': [1.0, 1.0]}, 'parameter reference.amplitude: needs 3 finite'),
    ({'reference.phase': [0.0, math.nan, 0.0]}, 'parameter reference.phase: needs 3 finite'),
    ({'reference.offset': 0.5}, 'parameter reference.offset: needs 3 finite'),
    ({'reference.frequency': [1.0, -1.0, 1.0]}, 'parameter reference.frequency: needs values'),
    ({'objective': 'pareto', 'reference.offset': [0.1, 0.0, 0.0]},
     'parameter reference.offset: unset for objective pareto'),
])
def test_a_bad_reference_is_refused_naming_the_parameter(tmp_path, values, message):
    with pytest.raises(SettingsError) as refused:
        TuningSettings(output_dir=str(tmp_path)).with_values(values)
    assert str(refused.value).startswith(message), str(refused.value)


def test_a_run_tunes_for_its_reference_and_a_resumed_run_keeps_it(tmp_path):
    reference = {'reference.amplitude': [0.5, 0.5, 0.5], 'reference.offset': [0.2, 0.0, 0.1]}
    run = run_on_twin(twin_settings(tmp_path / 'run', **reference), out=str)
    run.open()
    result = run.run()
    run.close()
    directory = tmp_path / 'run'
    written = json.loads((directory / 'result.json').read_text())
    assert written['reference']['reference.amplitude'] == [0.5, 0.5, 0.5]
    assert written['reference']['reference.offset'] == [0.2, 0.0, 0.1]
    # The GA's fitness is the ISE along this reference, not along SPEC 2's.
    sines = tuple(Sine(amplitude=0.5, offset=offset) for offset in (0.2, 0.0, 0.1))
    best = load_gains(directory / 'best_gains.yaml')
    along = twin_episode(EpisodeSpec(get_scenario('1khz_quick'), best, reference=sines))
    assert along.metrics['ise'] == result['best_fitness']
    assert twin_episode(EpisodeSpec(get_scenario('1khz_quick'), best)).metrics['ise'] != \
        result['best_fitness']
    # The smc that best_gains.yaml drives follows the same reference.
    parameters = parameters_from_file(directory / 'best_gains.yaml')
    assert sines_of_parameters(parameters) == sines
    # A resumed run keeps the reference of its checkpoint, whatever it is given.
    settings = twin_settings(directory, max_generations=3, resume=True)
    resumed = run_on_twin(settings, out=str)
    assert resumed.search.spec.reference == sines


def test_a_run_without_a_reference_writes_no_reference_into_best_gains(tmp_path):
    run = run_on_twin(twin_settings(tmp_path / 'run'), out=str)
    run.open()
    run.run()
    run.close()
    assert not any(name.startswith('reference.') for name in
                   parameters_from_file(tmp_path / 'run' / 'best_gains.yaml'))
