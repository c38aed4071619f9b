"""The GA's problems as objects, in the manner of pymoo's Problem: each takes a population X
(n, 9) of gain sets and returns an Evaluation, the fitness (n,) plus the episodes it ran.

- TwinProblem: every individual an episode of one EpisodeSpec on the twin (the population
  kernel, in parallel; its episodes carry the ISE, the fitness of SPEC 5, of those that
  did not diverge).
- RosProblem: the same episodes over ROS, on a pool of sim + smc workers
  (ros_evaluation.WorkerPool), each individual's spec sent whole to a worker.
- ChatteringWeightedProblem: F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i over the whole
  episodes of another problem (the trade-off study of SPEC 5).

ROS-free: a RosProblem is given its pool, built by the optimizer node's run.
"""

from dataclasses import dataclass

import numpy as np

from cyl_arm_ga.episode import Episode
from cyl_arm_ga.metrics import DIVERGED_FITNESS
from cyl_arm_ga.twin import Twin
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.integrator import step_time


@dataclass
class Evaluation:
    """What a problem gives for a population: fitness (n,) and one Episode per individual."""

    fitness: np.ndarray
    episodes: list

    @property
    def diverged(self):
        return np.array([e.diverged for e in self.episodes], dtype=bool)


def _genes(population):
    return np.ascontiguousarray(population, dtype=float).reshape(-1, 9)


class TwinProblem:
    """Episodes of `spec` with each gain set of the population, on the twin. With
    `whole=False` (the GA's) the population kernel runs them, and each Episode carries the
    ISE only (metrics {'ise'}, none when it diverged; no traces); `whole=True` runs
    Twin.episode for each, with every metric of SPEC 3 and the traces."""

    def __init__(self, spec, whole=False, twin=None):
        self.spec = spec
        self.twin = Twin.of(spec) if twin is None else twin
        self.whole = whole

    def __call__(self, population):
        genes = _genes(population)
        if self.whole:
            episodes = [self.twin.episode(x) for x in genes]
            return Evaluation(np.array([e.fitness for e in episodes]), episodes)
        ise, status, last = self.twin.population(genes)
        period_ns = self.spec.scenario.period_ns
        # the kernel's ISE of a diverged episode includes its failing step: not reported
        episodes = [Episode(metrics={} if code != RUNNING else {'ise': float(value)},
                            diverged=bool(code != RUNNING),
                            reason=STATUS_REASONS[int(code)],
                            diverged_at=step_time(int(k), period_ns) if code != RUNNING
                            else None, steps=int(k))
                    for value, code, k in zip(ise, status, last)]
        return Evaluation(np.where(status == RUNNING, ise, DIVERGED_FITNESS), episodes)


class RosProblem:
    """Episodes of `spec` with each gain set of the population over ROS, on `pool`.
    on_episode(index, spec, episode, namespace) as each finishes, on_spin() every executor
    round; `publish_diagnostics` turns on the smc's diagnostics (for a recording)."""

    def __init__(self, spec, pool):
        self.spec = spec
        self.pool = pool

    def __call__(self, population, publish_diagnostics=False, on_episode=None, on_spin=None):
        specs = [self.spec.with_genes(x) for x in _genes(population)]
        episodes = self.pool.evaluate(specs, publish_diagnostics=publish_diagnostics,
                                      on_episode=on_episode, on_spin=on_spin)
        return Evaluation(np.array([e.fitness for e in episodes]), episodes)


class ChatteringWeightedProblem:
    """F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i of each gain set, from the whole
    episodes of `problem` (a TwinProblem with whole=True, or a RosProblem);
    DIVERGED_FITNESS where an episode diverged."""

    def __init__(self, problem, chattering_weight, torque_weight=0.0):
        if chattering_weight < 0.0 or torque_weight < 0.0:
            raise ValueError('fitness weights must be >= 0')
        self.problem = problem
        self.spec = problem.spec
        self.chattering_weight = chattering_weight
        self.torque_weight = torque_weight

    def weighted(self, episode):
        """The weighted fitness of one Episode."""
        if episode.diverged:
            return DIVERGED_FITNESS
        m = episode.metrics
        return (m['ise'] + self.chattering_weight * m['chattering']
                + self.torque_weight * sum(m['tau_peak_per_joint']))

    def __call__(self, population):
        episodes = self.problem(population).episodes
        return Evaluation(np.array([self.weighted(e) for e in episodes], dtype=float),
                          episodes)
