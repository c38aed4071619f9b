"""The simulator as an object: state, sample counter and status over the compiled integrator.

`Simulator.step(command)` advances exactly one control period with the applied τ held (what
one lockstep command does); the sim node is a thin ROS shell around it. The applied τ is the
command through the actuator (cyl_arm_sim.actuator: an optional one-period delay, clipping to
the actuator limits). After a divergence the simulator stops advancing until `reset()`.
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from cyl_arm_model.dynamics import inertia_det_sign
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.actuator import actuate
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import NO_DISTURBANCE
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.scenarios import INITIAL_STATE


READY, DONE, DIVERGED = 'running', 'done', 'diverged'


@dataclass(frozen=True)
class SimConfig:
    """Everything that defines an episode of the plant; validated on construction."""

    plant: PlantParams = field(default_factory=PlantParams)
    period_ns: int = 100_000
    substeps: int = 1
    steps: int = 0  # episode length K in control periods; 0 = unlimited
    initial_state: tuple = INITIAL_STATE
    disturbances: np.ndarray = field(default_factory=NO_DISTURBANCE.copy)
    actuation_delay: int = 0  # control periods (0 or 1)
    actuator_limit: tuple = (math.inf, math.inf, math.inf)

    def __post_init__(self):
        if not (isinstance(self.period_ns, int) and self.period_ns >= 1):
            raise ValueError(f'control period must be >= 1 ns, got {self.period_ns!r}')
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f'substeps must be an integer >= 1, got {self.substeps!r}')
        if not (isinstance(self.steps, int) and self.steps >= 0):
            raise ValueError(f'steps must be an integer >= 0, got {self.steps!r}')
        x0 = tuple(float(v) for v in self.initial_state)
        if len(x0) != 6 or not all(math.isfinite(v) for v in x0):
            raise ValueError(f'initial_state needs 6 finite values [q, q̇], got {x0}')
        object.__setattr__(self, 'initial_state', x0)
        if self.actuation_delay not in (0, 1):
            raise ValueError(f'actuation_delay must be 0 or 1 periods, got '
                             f'{self.actuation_delay!r}')
        limit = tuple(float(v) for v in self.actuator_limit)
        if len(limit) != 3 or not all(v > 0.0 for v in limit):
            raise ValueError(f'actuator_limit needs 3 values > 0 (inf: none), got {limit}')
        object.__setattr__(self, 'actuator_limit', limit)

    @property
    def dt(self):
        return self.period_ns / 1e9


class Simulator:
    def __init__(self, config):
        self.config = config
        self._p = config.plant.as_array()
        self._limit = np.array(config.actuator_limit)
        self.episode = 0
        self.reset()

    def configure(self, config):
        """Swap in a new configuration; the state carries over (takes effect at next step)."""
        self.config = config
        self._p = config.plant.as_array()
        self._limit = np.array(config.actuator_limit)
        self._det_sign = inertia_det_sign(self.x, self._p)  # the new plant's path starts here

    def reset(self):
        self.x = np.array(self.config.initial_state)
        self._det_sign = inertia_det_sign(self.x, self._p)
        self.k = 0
        self.tau = np.zeros(3)  # the τ applied over the last period
        self._pending = np.zeros(3)  # the command the delayed actuator applies next
        self.status = READY
        self.reason = ''
        self.episode += 1

    @property
    def stamp_ns(self):
        return self.k * self.config.period_ns

    @property
    def t(self):
        return self.stamp_ns / 1e9

    @property
    def advancing(self):
        return self.status == READY

    def step(self, command):
        """Advance one control period with the applied τ of `command` held; returns the
        status afterwards."""
        if not self.advancing:
            return self.status
        command = np.array(command, dtype=float)
        tau = np.zeros(3)
        pending = self._pending.copy()  # kept if the period fails
        actuate(command, pending, self.config.actuation_delay, self._limit, tau)
        code = advance(self.x, tau, self.t, self.config.dt, self.config.substeps, self._p,
                       self.config.disturbances, self._det_sign)
        if code != RUNNING:
            self.status, self.reason = DIVERGED, STATUS_REASONS[code]
            return self.status
        self.k += 1
        self.tau = tau
        self._pending = pending
        if self.config.steps and self.k >= self.config.steps:
            self.status = DONE
        return self.status
