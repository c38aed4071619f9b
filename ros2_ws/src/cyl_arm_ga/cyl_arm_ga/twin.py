"""The twin: episodes computed in process, a whole population at once.

It runs the compiled model (cyl_arm_sim.integrator.advance) and controller
(cyl_arm_smc.laws.control) that the `sim` and `smc` nodes run, in one loop with no transport,
so its metrics equal those of the same episode over ROS (SPEC 6.4). Each individual is an
independent episode; the population is spread over the cores with numba's prange.
"""

from dataclasses import dataclass

import numba
import numpy as np

from cyl_arm_ga.metrics import DIVERGED_FITNESS
from cyl_arm_ga.metrics import episode_metrics
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.integrator import step_time
from cyl_arm_sim.model import inertia_det_sign
from cyl_arm_sim.model import jit
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import N_STATE
from cyl_arm_smc.reference import paper_reference


@jit
def _episode(genes, settings, reference, nominal, plant, disturbances, x0, period_ns,
             substeps, steps, traces):
    """One episode; returns (ISE, status, last step). Fills traces (K, 5, 3) if it has rows:
    per step [τ, s, e, q_d, q]."""
    x = x0.copy()
    state = np.zeros(N_STATE)
    out = np.zeros((5, 3))
    work = np.zeros((6, 6))
    det_sign = inertia_det_sign(x, plant)
    dt = period_ns / 1e9
    squared_error = 0.0
    record = traces.shape[0] > 0
    for k in range(steps):
        t = (k * period_ns) / 1e9
        control(t, x, genes, settings, reference, nominal, state, out)
        for i in range(3):
            squared_error += out[2, i] * out[2, i]
        if record:
            traces[k, 0:4] = out[0:4]
            traces[k, 4] = x[0:3]
        status = advance(x, out[0], t, dt, substeps, plant, disturbances, work, det_sign)
        if status != RUNNING:
            return dt * squared_error, status, k
    return dt * squared_error, RUNNING, steps


@numba.njit(cache=True, nogil=True, error_model='numpy', parallel=True)
def _population(genes, settings, reference, nominal, plant, disturbances, x0, period_ns,
                substeps, steps, ise, status, last_step):
    no_traces = np.zeros((0, 5, 3))
    for n in numba.prange(genes.shape[0]):
        ise[n], status[n], last_step[n] = _episode(
            genes[n], settings, reference, nominal, plant, disturbances, x0, period_ns,
            substeps, steps, no_traces)


@dataclass
class Episode:
    """One twin episode with its traces and metrics."""

    metrics: dict
    diverged: bool
    reason: str
    diverged_at: float
    steps: int
    t: np.ndarray
    traces: np.ndarray  # (steps, 5, 3): τ, s, e, q_d, q

    @property
    def fitness(self):
        return DIVERGED_FITNESS if self.diverged else self.metrics['ise']


class Twin:
    """Episodes of one scenario and controller law, for any gain sets."""

    def __init__(self, scenario, law='smc', boundary_layer=0.0, phi_s=0.05, phi_r=500.0,
                 reference=None):
        self.scenario = scenario
        template = ControllerConfig(genes=(1.0,) * 9, law=law, boundary_layer=boundary_layer,
                                    phi_s=phi_s, phi_r=phi_r,
                                    torque_limit=scenario.torque_limit)
        self.settings = template.settings_array()
        self.reference = paper_reference() if reference is None else reference
        self.nominal = scenario.nominal_params().as_array()
        self.plant = scenario.plant_params().as_array()
        self.disturbances = scenario.disturbance_array()
        self.x0 = np.array(scenario.initial_state, dtype=float)

    def _args(self):
        return (self.settings, self.reference, self.nominal, self.plant, self.disturbances,
                self.x0, self.scenario.period_ns, self.scenario.substeps, self.scenario.steps)

    def fitness(self, population):
        """ISE of each gain set in `population` (n, 9); DIVERGED_FITNESS where it diverged.
        Gain sets must be valid (b > 0, λ >= 0, finite): the GA's bounds ensure it."""
        genes = np.ascontiguousarray(population, dtype=float).reshape(-1, 9)
        n = genes.shape[0]
        ise, status, last_step = np.zeros(n), np.zeros(n, np.int64), np.zeros(n, np.int64)
        _population(genes, *self._args(), ise, status, last_step)
        return np.where(status == RUNNING, ise, DIVERGED_FITNESS)

    def episode(self, genes):
        """One episode with traces and the full metrics of SPEC 3."""
        ControllerConfig(genes=tuple(genes))  # refuse invalid gains with the reason
        scenario = self.scenario
        traces = np.zeros((scenario.steps, 5, 3))
        _, status, last = _episode(np.asarray(genes, dtype=float), *self._args(), traces)
        diverged = status != RUNNING
        samples = last if diverged else scenario.steps
        t = np.arange(samples) * scenario.period_ns / 1e9
        traces = traces[:samples]
        metrics = episode_metrics(t, traces[:, 2], traces[:, 0], scenario.dt,
                                  scenario.duration, scenario.error_window_start)
        return Episode(metrics=metrics, diverged=diverged, reason=STATUS_REASONS[status],
                       diverged_at=step_time(last, scenario.period_ns) if diverged else None,
                       steps=int(last), t=t, traces=traces)
