"""The twin: episodes computed in process, a whole population at once.

It runs the compiled model (cyl_arm_sim.integrator.advance) and controller
(cyl_arm_smc.laws.control) that the `sim` and `smc` nodes run, in one loop with no transport,
so its metrics equal those of the same episode over ROS (SPEC 6.4). The scenario's actuation
delay and actuator saturation (SPEC 4.1) are applied here exactly as the `sim` node applies them
in lockstep. Each individual (or each (individual, plant) pair of a plant set) is an independent
episode; they are spread over up to numba.get_num_threads() threads (`_spread`).
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import functools
import itertools
import threading

import numba
from numba.np.unsafe.ndarray import to_fixed_tuple
import numpy as np

from cyl_arm_ga.episodes.episode import analysed
from cyl_arm_ga.episodes.episode import Episode  # noqa: F401  (the result type, also known from here)
from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_model.dynamics import inertia_det_sign
from cyl_arm_model.dynamics import jit
from cyl_arm_model.dynamics import N_PARAMS
from cyl_arm_sim.actuator import actuated
from cyl_arm_sim.integrator import advance_state
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.integrator import step_time
from cyl_arm_smc.laws import control_law
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import gain_ratios
from cyl_arm_smc.laws import N_GENES
from cyl_arm_smc.laws import N_SETTINGS
from cyl_arm_smc.laws import tabulate_reference


@jit
def _episode(genes, settings, desired, nominal, plant, disturbances, x0, period_ns,
             substeps, steps, delay, limit, traces):
    """One episode; returns (ISE, chattering, status, last step). τ below is the applied τ
    (delayed, saturated), as SPEC 4.1's metrics use it. `desired` is the reference tabulated
    at the sample times (laws.tabulate_reference). Fills traces (K, 5, 3) if it has rows:
    per step [τ, s, e, q_d, q]."""
    # The state, the controller's memory and the actuator's pending command are tuples, and
    # control_law / actuated / advance_state are inlined: the loop allocates nothing and
    # keeps them in registers (the nodes call the same functions through array wrappers).
    # The gains and parameters too: a store into `traces` could alias their arrays, which
    # would then be loaded again after it, at every stage of every step.
    x = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5])
    det_sign = inertia_det_sign(x0, plant)
    ratios = to_fixed_tuple(gain_ratios(genes), 6)
    genes = to_fixed_tuple(genes, N_GENES)
    settings = to_fixed_tuple(settings, N_SETTINGS)
    nominal = to_fixed_tuple(nominal, N_PARAMS)
    plant = to_fixed_tuple(plant, N_PARAMS)
    limit = to_fixed_tuple(limit, 3)
    surface = (0.0, 0.0, 0.0)
    pending = (0.0, 0.0, 0.0)
    previous = (0.0, 0.0, 0.0)
    t_previous = 0.0
    dt = period_ns / 1e9
    squared_error = 0.0
    variation = 0.0
    record = traces.shape[0] > 0
    for k in range(steps):
        t = (k * period_ns) / 1e9
        command, surface, error, _ = control_law(t, x, genes, ratios, settings, desired, k,
                                                 nominal, surface, t_previous, k > 0)
        t_previous = t
        applied, pending = actuated(command, pending, delay, limit)
        for i in range(3):
            squared_error += error[i] * error[i]
        if k > 0:
            for i in range(3):
                variation += abs(applied[i] - previous[i])
        previous = applied
        if record:
            for i in range(3):
                traces[k, 0, i], traces[k, 1, i], traces[k, 2, i] = applied[i], surface[i], \
                    error[i]
                traces[k, 3, i], traces[k, 4, i] = desired[k, i, 0], x[i]
        status, after = advance_state(x, applied, t, dt, substeps, plant, disturbances,
                                      det_sign)
        if status != RUNNING:
            return dt * squared_error, variation / (steps * dt), status, k
        x = after
    return dt * squared_error, variation / (steps * dt), RUNNING, steps


@jit
def _population(first, last, genes, settings, desired, nominal, plant, disturbances, x0,
                period_ns, substeps, steps, delay, limit, ise, status, last_step):
    """Episodes first..last-1 of the population, each gain set on the spec's plant."""
    no_traces = np.zeros((0, 5, 3))
    for n in range(first, last):
        ise[n], _, status[n], last_step[n] = _episode(
            genes[n], settings, desired, nominal, plant, disturbances, x0, period_ns,
            substeps, steps, delay, limit, no_traces)


@jit
def _plant_set(first, last, genes, settings, desired, nominal, plants, disturbances, x0,
               period_ns, substeps, steps, delay, limit, ise, chattering, status):
    """(individual, plant) pairs first..last-1 (pair = individual · P + plant), each an
    independent episode; settings has one row per individual (its own boundary layer)."""
    no_traces = np.zeros((0, 5, 3))
    n_plants = plants.shape[0]
    for pair in range(first, last):
        n, j = pair // n_plants, pair % n_plants
        ise[n, j], chattering[n, j], status[n, j], _ = _episode(
            genes[n], settings[n], desired, nominal, plants[j], disturbances, x0,
            period_ns, substeps, steps, delay, limit, no_traces)


@functools.cache
def _helper_pool():
    """The helper threads, started by the first population that needs them."""
    return ThreadPoolExecutor(max_workers=max(1, numba.config.NUMBA_NUM_THREADS - 1),
                              thread_name_prefix='twin')


def _spread(kernel, count, *args):
    """Run kernel(first, last, *args) over episodes 0..count-1 on up to numba.get_num_threads()
    threads, never more threads than episodes. The calling thread works from the start and
    the helper threads join it: each thread takes the next episode from a shared counter
    when it is done with one (the kernels release the GIL), so a thread the machine does not
    run for a while holds up one episode at most, and the caller returns when the episodes
    are done, not waiting for a helper that never got to start one. Each episode writes only
    its own entries of the result arrays."""
    threads = min(numba.get_num_threads(), count)
    if threads <= 1:
        kernel(0, count, *args)
        return
    # next() on an itertools.count is atomic: the GIL is held while it runs
    taken, finished, all_done, errors = itertools.count(), itertools.count(1), \
        threading.Event(), []

    def work():
        try:
            n = next(taken)
            while n < count:
                kernel(n, n + 1, *args)
                if next(finished) == count:
                    all_done.set()
                n = next(taken)
        except BaseException as error:  # for the caller to raise
            errors.append(error)
            all_done.set()

    for _ in range(threads - 1):
        _helper_pool().submit(work)
    work()
    all_done.wait()
    if errors:
        raise errors[0]


@dataclass
class PlantSetResult:
    """Per (individual, plant) results of Twin.plant_set_objectives, each (n, P); ise and
    chattering of a diverged pair are those up to its divergence (not a penalty)."""

    ise: np.ndarray
    chattering: np.ndarray
    diverged: np.ndarray  # bool
    status: np.ndarray    # integrator status codes (STATUS_REASONS)


class Twin:
    """Episodes of one EpisodeSpec's conditions (everything but the gains: scenario,
    controller law and settings, torque limit, reference, nominal model), for any gain sets,
    on the spec's plant or on each plant of `plants` (a list of PlantParams, e.g.
    cyl_arm_sim.plant_sets). The scenario's actuation delay and actuator limits (SPEC 4.1)
    apply to every episode.

    `Twin.of(spec)` is the twin of a spec; `Twin(scenario, law=..., ...)` builds the spec of
    the scenario with the paper's reference (SPEC 2) and the scenario's torque limit."""

    def __init__(self, scenario, law='smc', boundary_layer=0.0, phi_s=0.05, phi_r=500.0,
                 reference=None, plants=None, spec=None):
        if spec is None:
            template = ControllerConfig(genes=(1.0,) * 9, law=law,
                                        boundary_layer=boundary_layer, phi_s=phi_s,
                                        phi_r=phi_r, torque_limit=scenario.torque_limit)
            spec = EpisodeSpec(scenario, template,
                               reference=PAPER_REFERENCE if reference is None else reference)
        self.spec = spec
        self.scenario = scenario = spec.scenario
        self.law = spec.controller.law
        self.settings = spec.controller.settings_array()
        self.reference = spec.reference_table()
        self.nominal = spec.nominal.as_array()
        self.plant = spec.plant.as_array()
        self.plants = [spec.plant] if plants is None else list(plants)
        if not self.plants:
            raise ValueError('plants: a plant set needs at least one plant')
        self.plant_arrays = np.array([p.as_array() for p in self.plants])
        self.disturbances = scenario.disturbance_array()
        self.x0 = np.array(scenario.initial_state, dtype=float)
        self.delay = int(scenario.actuation_delay)
        self.limit = np.array(scenario.actuator_limit, dtype=float)
        # The reference at every sample time, once: it is the same for every episode.
        self.desired = tabulate_reference(self.reference, scenario.period_ns, scenario.steps)

    @classmethod
    def of(cls, spec, plants=None):
        """The twin of `spec`'s conditions; `episode(genes)` then runs a gain set in them."""
        return cls(spec.scenario, plants=plants, spec=spec)

    def _args(self, plant=None):
        return (self.settings, self.desired, self.nominal,
                self.plant if plant is None else plant, self.disturbances, self.x0,
                self.scenario.period_ns, self.scenario.substeps, self.scenario.steps,
                self.delay, self.limit)

    def population(self, population):
        """(ISE (n,), integrator status (n,), last step (n,)) of each gain set of
        `population` (n, 9) on the spec's plant, from the population kernel."""
        genes = np.ascontiguousarray(population, dtype=float).reshape(-1, 9)
        n = genes.shape[0]
        ise, status, last_step = np.zeros(n), np.zeros(n, np.int64), np.zeros(n, np.int64)
        _spread(_population, n, genes, *self._args(), ise, status, last_step)
        return ise, status, last_step

    def fitness(self, population):
        """ISE of each gain set in `population` (n, 9) on the scenario's plant;
        DIVERGED_FITNESS where it diverged. Gain sets must be valid (b > 0, λ >= 0, finite):
        the GA's bounds ensure it."""
        ise, status, _ = self.population(population)
        return np.where(status == RUNNING, ise, DIVERGED_FITNESS)

    def plant_set_objectives(self, population, boundary_layers=None):
        """ISE, chattering and divergence of every gain set of `population` (n, 9) on every
        plant of the set, as a PlantSetResult of (n, P) arrays. `boundary_layers` (n,)
        gives each individual its own φ (law `smc`); None: the twin's boundary layer."""
        genes = np.ascontiguousarray(population, dtype=float).reshape(-1, 9)
        n = genes.shape[0]
        settings = np.repeat(self.settings[None, :], n, axis=0)
        if boundary_layers is not None:
            phi = np.asarray(boundary_layers, dtype=float).reshape(-1)
            if phi.shape != (n,) or not np.all(np.isfinite(phi) & (phi >= 0.0)):
                raise ValueError(f'boundary_layers needs {n} finite values >= 0, one per '
                                 f'individual, got shape {phi.shape}')
            if self.law != 'smc':
                raise ValueError(f'boundary_layers apply to the smc law, not {self.law!r}')
            settings[:, 1] = phi
        shape = (n, len(self.plants))
        ise, chattering = np.zeros(shape), np.zeros(shape)
        status = np.zeros(shape, np.int64)
        s = self.scenario
        _spread(_plant_set, n * len(self.plants), genes, settings, self.desired,
                self.nominal, self.plant_arrays, self.disturbances, self.x0, s.period_ns,
                s.substeps, s.steps, self.delay, self.limit, ise, chattering, status)
        return PlantSetResult(ise=ise, chattering=chattering, diverged=status != RUNNING,
                              status=status)

    def episode(self, genes, plant=None):
        """One Episode with its trajectory, its signals and the full metrics of SPEC 3, on the
        scenario's plant or on `plant` (PlantParams, or an index into the twin's plants)."""
        genes = ControllerConfig(genes=tuple(genes)).genes  # refuses invalid gains, saying why
        if isinstance(plant, (int, np.integer)):
            plant = self.plants[plant]
        scenario = self.scenario
        traces = np.zeros((scenario.steps, 5, 3))
        _, _, status, last = _episode(
            np.asarray(genes, dtype=float),
            *self._args(None if plant is None else plant.as_array()), traces)
        diverged = status != RUNNING
        samples = last if diverged else scenario.steps
        t = np.arange(samples) * scenario.period_ns / 1e9
        tau, surface, error, desired, q = (traces[:samples, row] for row in range(5))
        return analysed(scenario, t, error, tau, diverged, STATUS_REASONS[status],
                        step_time(last, scenario.period_ns), q=q, genes=genes,
                        signals={'reference': (t, desired), 'error': (t, error),
                                 'surface': (t, surface)})


def twin_episode(spec):
    """The episode of `spec` (gains, plant and all) on the twin."""
    return Twin.of(spec).episode(spec.controller.genes, plant=spec.plant)
