"""The benchmark scenarios shipped in config/scenarios.yaml are those of SPEC 4."""

import math

import numpy as np
import pytest

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.integrator import disturbance_row
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.scenarios import INITIAL_STATE
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_sim.scenarios import Scenario


SPEC_4 = {  # name: (Δ, period in ns, substeps, T, K, disturbed)
    'paper': (1e-4, 100_000, 1, 2.0, 20_000, False),
    'paper_disturbed': (1e-4, 100_000, 1, 2.0, 20_000, True),
    '1khz': (1e-3, 1_000_000, 4, 2.0, 2000, False),
    '1khz_disturbed': (1e-3, 1_000_000, 4, 2.0, 2000, True),
}


@pytest.mark.parametrize('name', sorted(SPEC_4))
def test_shipped_scenarios_are_spec_4(name):
    dt, period_ns, substeps, duration, steps, disturbed = SPEC_4[name]
    scenario = get_scenario(name)
    assert (scenario.control_period, scenario.period_ns, scenario.dt) == (dt, period_ns, dt)
    assert (scenario.substeps, scenario.duration, scenario.steps) == (substeps, duration, steps)
    assert scenario.initial_state == INITIAL_STATE == (0.01, 0.01, 0.01, 0.0, 0.0, 0.0)
    assert scenario.plant_params() == scenario.nominal_params() == PlantParams()
    assert scenario.torque_limit == (math.inf,) * 3
    if disturbed:
        np.testing.assert_array_equal(scenario.disturbance_array(),
                                      [disturbance_row(3, 'pulse', 4500.0, 0.5, 0.1)])
        assert scenario.error_window_start == 0.5  # the disturbance onset
    else:
        assert scenario.disturbance_array().shape == (0, 6)
        assert scenario.error_window_start == 0.5  # after the transient


@pytest.mark.parametrize('name, disturbed', [('1khz_deploy', False),
                                             ('1khz_deploy_disturbed', True)])
def test_deployment_scenarios_are_spec_4_1(name, disturbed):
    scenario = get_scenario(name)
    assert (scenario.dt, scenario.substeps, scenario.duration) == (1e-3, 4, 2.0)
    assert scenario.actuation_delay == 1
    assert scenario.actuator_limit == (3000.0, 6000.0, 6000.0)
    assert scenario.torque_limit == (math.inf,) * 3  # the actuator limits, not the controller
    assert scenario.plant_params() == PlantParams()
    assert scenario.initial_state == INITIAL_STATE
    expected = get_scenario('paper_disturbed' if disturbed else 'paper').disturbance_array()
    np.testing.assert_array_equal(scenario.disturbance_array(), expected)


def test_other_scenarios_have_no_delay_and_no_actuator_limit():
    for name in SPEC_4:
        scenario = get_scenario(name)
        assert scenario.actuation_delay == 0
        assert scenario.actuator_limit == (math.inf,) * 3


def test_load_scenarios_has_the_four_of_spec_4():
    assert set(SPEC_4) <= set(load_scenarios())


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown scenario 'fast'; known: 1khz, "):
        get_scenario('fast')


def test_uncertain_plant_against_the_nominal_model():
    scenario = Scenario(name='heavy', control_period=1e-3, substeps=1, duration=1.0,
                        plant_scale={'m3': 1.2}, friction=(0.0, 5.0, 0.0))
    assert scenario.nominal_params() == PlantParams()
    assert scenario.plant_params() == PlantParams(m3=1.2 * PlantParams().m3,
                                                  friction=(0.0, 5.0, 0.0))


@pytest.mark.parametrize('kwargs, message', [
    (dict(control_period=0.0), 'x: control_period must be > 0'),
    (dict(control_period=1e-12), 'x: control_period must be at least 1 ns'),
    (dict(substeps=0), 'x: substeps must be an integer >= 1'),
    (dict(substeps=2.0), 'x: substeps must be an integer >= 1'),
    (dict(duration=math.inf), 'x: duration must be > 0'),
    (dict(initial_state=(0.0,) * 3), 'x: initial_state needs 6 values'),
    (dict(plant_scale={'m4': 2.0}), 'x: plant_scale keys are m1, m2, m3, I1'),
    (dict(plant_scale={'m2': -1.0}), 'm2 must be finite and > 0'),
    (dict(friction=(-1.0, 0.0, 0.0)), 'friction must be 3 finite values >= 0'),
    (dict(actuation_delay=2), 'x: actuation_delay must be 0 or 1'),
    (dict(actuator_limit=(1.0, math.nan, 1.0)), 'x: actuator_limit needs 3 values > 0'),
    (dict(actuator_limit=(1.0, 1.0)), 'x: actuator_limit needs 3 values > 0'),
    (dict(disturbances=({'joint': 5, 'shape': 'step', 'magnitude': 1.0, 'start': 0.0},)),
     'disturbance joint must be 1, 2 or 3'),
])
def test_invalid_scenarios_are_refused(kwargs, message):
    args = dict(name='x', control_period=1e-3, substeps=1, duration=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError) as raised:
        Scenario(**args)
    assert message in str(raised.value)
