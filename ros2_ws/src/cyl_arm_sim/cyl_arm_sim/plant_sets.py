"""Plant sets for robust tuning and for checking it (SPEC 4.1).

Plant j of the set with seed S scales m2, m3 and I1 of a base plant (the scenario's, not the
controller's nominal model) by factors drawn from U(0.8, 1.2) and sets the viscous friction
Fv ~ U(0, [2, 20, 20]), all drawn from `numpy.random.default_rng([S, j])` in the order m2, m3,
I1, Fv1, Fv2, Fv3. Plant 0 of every set is the base plant itself. Each plant has its own
generator, so plant j is the same whichever count is asked for.
"""

from dataclasses import replace

import numpy as np

from cyl_arm_model.dynamics import PlantParams


MASS_RANGE = 0.2                   # factors in U(1 − r, 1 + r)
FRICTION_MAX = (2.0, 20.0, 20.0)   # N·m·s/rad, N·s/m, N·s/m


def set_plant(seed, index, base=None):
    """Plant `index` of the set with `seed`, as PlantParams (index 0: `base` unchanged)."""
    base = PlantParams() if base is None else base
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ValueError(f'plant_seed must be an integer >= 0, got {seed!r}')
    if not (isinstance(index, (int, np.integer)) and index >= 0):
        raise ValueError(f'plant_index must be an integer >= 0, got {index!r}')
    if index == 0:
        return base
    rng = np.random.default_rng([int(seed), int(index)])
    m2, m3, i1 = (float(rng.uniform(1.0 - MASS_RANGE, 1.0 + MASS_RANGE)) for _ in range(3))
    friction = tuple(float(rng.uniform(0.0, high)) for high in FRICTION_MAX)
    return replace(base.scaled(m2=m2, m3=m3, I1=i1), friction=friction)


def plant_set(seed, count, base=None):
    """Plants 0 … count−1 of the set with `seed` (a list of PlantParams)."""
    if not (isinstance(count, (int, np.integer)) and count >= 1):
        raise ValueError(f'a plant set needs count >= 1, got {count!r}')
    return [set_plant(seed, j, base) for j in range(count)]
