"""Plant sets of SPEC 4.1: plant j of seed S from default_rng([S, j]), m2, m3, I1 scaled by
U(0.8, 1.2) then Fv ~ U(0, [2, 20, 20]); plant 0 nominal."""

from dataclasses import replace

import numpy as np
import pytest

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.plant_sets import set_plant


def test_plant_zero_of_every_set_is_nominal():
    for seed in (0, 1, 2, 12345):
        assert plant_set(seed, 3)[0] == PlantParams()


@pytest.mark.parametrize('seed', [1, 2])
def test_each_plant_follows_the_rule(seed):
    nominal = PlantParams()
    for j, plant in enumerate(plant_set(seed, 30)[1:], start=1):
        rng = np.random.default_rng([seed, j])
        m2, m3, i1 = rng.uniform(0.8, 1.2, 3)
        friction = rng.uniform(0.0, [2.0, 20.0, 20.0])
        assert plant.m2 == nominal.m2 * m2
        assert plant.m3 == nominal.m3 * m3
        assert plant.I1 == nominal.I1 * i1
        assert (plant.m1, plant.g, plant.model) == (nominal.m1, nominal.g, nominal.model)
        assert plant.friction == tuple(friction)


def test_factors_and_friction_stay_in_their_ranges():
    nominal = PlantParams()
    plants = plant_set(2, 30)[1:]
    for name in ('m2', 'm3', 'I1'):
        factors = np.array([getattr(p, name) / getattr(nominal, name) for p in plants])
        assert np.all((0.8 <= factors) & (factors <= 1.2))
        assert factors.std() > 0.05  # they differ from plant to plant
    friction = np.array([p.friction for p in plants])
    assert np.all((friction >= 0.0) & (friction <= [2.0, 20.0, 20.0]))


def test_a_plant_does_not_depend_on_the_set_size_and_seeds_differ():
    assert plant_set(1, 8) == plant_set(1, 30)[:8]
    assert set_plant(1, 5) == plant_set(1, 8)[5]
    assert set_plant(1, 5) != set_plant(2, 5)


def test_a_base_plant_is_scaled_not_replaced():
    base = replace(PlantParams().scaled(m3=1.5), friction=(1.0, 1.0, 1.0))
    plant = set_plant(2, 3, base)
    factor = set_plant(2, 3).m3 / PlantParams().m3
    assert plant.m3 == pytest.approx(base.m3 * factor, rel=1e-15)
    assert plant.friction == set_plant(2, 3).friction
    assert set_plant(2, 0, base) == base


@pytest.mark.parametrize('call, message', [
    (lambda: plant_set(1, 0), 'a plant set needs count >= 1, got 0'),
    (lambda: plant_set(-1, 3), 'plant_seed must be an integer >= 0'),
    (lambda: set_plant(1, -2), 'plant_index must be an integer >= 0'),
    (lambda: plant_set(1, 2.5), 'a plant set needs count >= 1'),
])
def test_bad_plant_set_arguments_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()
