"""Parameter files of the smc (presets, a run's best_gains.yaml): what is written loads back."""

import math

import pytest

from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.presets import parameters_from_file
from cyl_arm_smc.presets import write_parameter_file


def test_a_torque_limit_travels_with_the_gains_through_a_parameter_file(tmp_path):
    tuned = ControllerConfig(load_preset('conventional_smc').genes, boundary_layer=0.02,
                             torque_limit=(math.inf, 500.0, 600.0))
    write_parameter_file(tmp_path / 'best_gains.yaml', tuned, comment='tuned under a limit')
    values = parameters_from_file(tmp_path / 'best_gains.yaml')
    assert values['torque_limit'] == [0.0, 500.0, 600.0]  # as the smc node takes it (0: none)
    assert config_from_parameters(values) == tuned


def test_gains_without_a_torque_limit_write_none(tmp_path):
    preset = load_preset('table2')
    write_parameter_file(tmp_path / 'gains.yaml', preset)
    values = parameters_from_file(tmp_path / 'gains.yaml')
    assert 'torque_limit' not in values
    assert config_from_parameters(values) == preset


@pytest.mark.parametrize('limit', [[100.0, -1.0, 0.0], [100.0, 200.0], [math.inf, 1.0, 1.0],
                                   'none'])
def test_a_bad_torque_limit_in_a_file_names_the_file_and_the_problem(tmp_path, limit):
    write_parameter_file(tmp_path / 'gains.yaml', load_preset('table2'))
    values = {**parameters_from_file(tmp_path / 'gains.yaml'), 'torque_limit': limit}
    with pytest.raises(ValueError, match=r'^gains.yaml: torque_limit needs 3 finite values'):
        config_from_parameters(values, source='gains.yaml')
