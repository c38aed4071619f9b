"""Named benchmark scenarios (SPEC 4), loaded from `config/scenarios.yaml`.

A scenario fixes the sampling (control period Δ, RK4 substeps), the episode length T, the
disturbances, and optionally a plant that differs from the controller's nominal model (scaled
masses, friction), torque limits of the controller, and the deployment conditions of SPEC 4.1:
an actuation delay in control periods and the actuator's limits on the applied τ. The control
period is kept in integer nanoseconds: the sample times t_k = k·Δ are then exactly what a
JointState stamp carries.
"""

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
import math

import numpy as np
import yaml

from cyl_arm_interface.parameters import config_path
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.integrator import disturbance_row
from cyl_arm_sim.integrator import NO_DISTURBANCE


INITIAL_STATE = (0.01, 0.01, 0.01, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Scenario:
    name: str
    control_period: float
    substeps: int
    duration: float
    disturbances: tuple = ()
    plant_scale: dict = field(default_factory=dict)
    friction: tuple = (0.0, 0.0, 0.0)
    torque_limit: tuple = (math.inf, math.inf, math.inf)
    t_from: float = None
    initial_state: tuple = INITIAL_STATE
    actuation_delay: int = 0  # control periods between a state and its command's application
    actuator_limit: tuple = (math.inf, math.inf, math.inf)  # |applied τ_i| <= limit_i
    model: str = 'lagrange'  # of the plant and of the controller's nominal model (SPEC 1.2)

    def __post_init__(self):
        if not (math.isfinite(self.control_period) and self.control_period > 0.0):
            raise ValueError(f'{self.name}: control_period must be > 0')
        if round(self.control_period * 1e9) < 1:
            raise ValueError(f'{self.name}: control_period must be at least 1 ns')
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f'{self.name}: substeps must be an integer >= 1')
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ValueError(f'{self.name}: duration must be > 0')
        if len(self.initial_state) != 6:
            raise ValueError(f'{self.name}: initial_state needs 6 values [q, q̇]')
        if self.actuation_delay not in (0, 1):
            raise ValueError(f'{self.name}: actuation_delay must be 0 or 1 control periods')
        limit = tuple(self.actuator_limit)
        if len(limit) != 3 or not all(v > 0.0 for v in limit):  # also refuses NaN
            raise ValueError(f'{self.name}: actuator_limit needs 3 values > 0 (inf: none)')
        self.disturbance_array()  # validates the rows
        self.plant_params()

    @property
    def period_ns(self):
        return int(round(self.control_period * 1e9))

    @property
    def dt(self):
        return self.period_ns / 1e9

    @property
    def steps(self):
        """K, the number of control samples k = 0 … K−1."""
        return int(round(self.duration / self.dt))

    @property
    def error_window_start(self):
        """t_from of e_max: 0.5 s, or the first disturbance's onset."""
        if self.t_from is not None:
            return self.t_from
        if self.disturbances:
            return min(d['start'] for d in self.disturbances)
        return 0.5

    def disturbance_array(self):
        if not self.disturbances:
            return NO_DISTURBANCE.copy()
        return np.array([disturbance_row(**d) for d in self.disturbances])

    def with_model(self, model):
        """The same scenario on another model (None or '': unchanged)."""
        return replace(self, model=model) if model else self

    def nominal_params(self):
        return PlantParams(model=self.model)

    def plant_params(self):
        scale = dict(self.plant_scale)
        unknown = set(scale) - {'m1', 'm2', 'm3', 'I1'}
        if unknown:
            raise ValueError(f'{self.name}: plant_scale keys are m1, m2, m3, I1; got {unknown}')
        scaled = PlantParams().scaled(**scale)
        return PlantParams(scaled.m1, scaled.m2, scaled.m3, scaled.I1, scaled.g,
                           tuple(self.friction), self.model)


def load_scenarios(path=None):
    path = path or config_path('scenarios.yaml', package='cyl_arm_sim')
    with open(path) as stream:
        table = yaml.safe_load(stream)
    scenarios = {}
    for name, entry in table.items():
        entry = dict(entry)
        for key in ('friction', 'torque_limit', 'initial_state', 'actuator_limit'):
            if key in entry:
                entry[key] = tuple(float(v) for v in entry[key])
        entry['disturbances'] = tuple(entry.get('disturbances', ()))
        scenarios[name] = Scenario(name=name, **entry)
    return scenarios


def get_scenario(name):
    scenarios = load_scenarios()
    if name not in scenarios:
        raise ValueError(f'unknown scenario {name!r}; known: {", ".join(sorted(scenarios))}')
    return scenarios[name]
