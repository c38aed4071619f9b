"""The tuning's problems as objects, in the manner of pymoo's Problem: each takes a
population X (n, n_genes) and returns an Evaluation, the objectives (n, n_obj) to minimise,
the constraint violation (n,) and the episodes it ran.

Objective ise (nine gains, one objective, no constraint):
- TwinProblem: every individual an episode of one EpisodeSpec on the twin (the population
  kernel, in parallel; its episodes carry the ISE, the fitness of SPEC 5, of those that
  did not diverge).
- RosProblem: the same episodes over ROS, on a pool of sim + smc workers
  (workers.pool.WorkerPool), each individual's spec sent whole to a worker.
- ChatteringWeightedProblem: F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i over the whole
  episodes of another problem (the trade-off study of SPEC 5).

Objective pareto (ten genes: the gains and φ; SPEC 5.1):
- PlantSetProblem: mean ISE and mean chattering over a plant set, the violation the number
  of plants diverged on, on the twin (in parallel over individuals and plants).
- RosPlantSetProblem: the same over ROS, every (individual, plant) pair one episode on a
  worker, its sim given the plant by parameters.

ROS-free: a ROS problem is given its pool, built by the optimizer node's run.
"""

from dataclasses import dataclass

import numpy as np

from cyl_arm_ga.episodes.episode import Episode
from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.twin import PlantSetResult
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.integrator import step_time
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import load_preset


STATUS_CODES = {reason: code for code, reason in STATUS_REASONS.items()}
PARETO_GENE_NAMES = (*GENE_NAMES, 'boundary_layer')   # objective pareto's ten genes


def genes_dict(genes):
    """Genes by name: nine gains (objective ise) or the nine and φ (objective pareto)."""
    return {name: float(value) for name, value in zip(PARETO_GENE_NAMES, genes)}


@dataclass
class Evaluation:
    """What a problem gives for a population of n: `objectives` (n, n_obj), minimised;
    `violation` (n,), 0 where an individual is feasible; `episodes`, one Episode per
    individual (objective ise) or per (individual, plant) pair in that order (over ROS);
    `plant_set`, the per-plant arrays (n, P) of a plant-set problem."""

    objectives: np.ndarray
    violation: np.ndarray
    episodes: list
    plant_set: PlantSetResult | None = None

    @classmethod
    def of_fitness(cls, fitness, episodes):
        """The Evaluation of a one-objective problem, fitness (n,), with no constraint."""
        fitness = np.asarray(fitness, dtype=float)
        return cls(fitness.reshape(-1, 1), np.zeros(fitness.shape[0]), episodes)

    @property
    def fitness(self):
        """The first objective (n,): objective ise's fitness."""
        return self.objectives[:, 0]

    @property
    def diverged(self):
        """(n,) bool: whether an individual diverged (on a plant set: on any plant)."""
        if self.plant_set is not None:
            return self.plant_set.diverged.any(axis=1)
        return np.array([e.diverged for e in self.episodes], dtype=bool)


def _genes(population):
    return np.ascontiguousarray(population, dtype=float).reshape(-1, 9)


class TwinProblem:
    """Episodes of `spec` with each gain set of the population, on the twin. With
    `whole=False` (the GA's) the population kernel runs them, and each Episode carries the
    ISE only (metrics {'ise'}, none when it diverged; no traces); `whole=True` runs
    Twin.episode for each, with every metric of SPEC 3 and the traces."""

    n_obj = 1

    def __init__(self, spec, whole=False, twin=None):
        self.spec = spec
        self.twin = Twin.of(spec) if twin is None else twin
        self.whole = whole

    def __call__(self, population):
        genes = _genes(population)
        if self.whole:
            episodes = [self.twin.episode(x) for x in genes]
            return Evaluation.of_fitness([e.fitness for e in episodes], episodes)
        ise, status, last = self.twin.population(genes)
        period_ns = self.spec.scenario.period_ns
        # the kernel's ISE of a diverged episode includes its failing step: not reported
        episodes = [Episode(metrics={} if code != RUNNING else {'ise': float(value)},
                            diverged=bool(code != RUNNING),
                            reason=STATUS_REASONS[int(code)],
                            diverged_at=step_time(int(k), period_ns) if code != RUNNING
                            else None, steps=int(k))
                    for value, code, k in zip(ise, status, last)]
        return Evaluation.of_fitness(np.where(status == RUNNING, ise, DIVERGED_FITNESS),
                                     episodes)


class RosProblem:
    """Episodes of `spec` with each gain set of the population over ROS, on `pool`.
    on_episode(index, spec, episode, namespace) as each finishes, on_spin() every executor
    round; `publish_diagnostics` turns on the smc's diagnostics (for a recording)."""

    n_obj = 1

    def __init__(self, spec, pool):
        self.spec = spec
        self.pool = pool

    def __call__(self, population, publish_diagnostics=False, on_episode=None, on_spin=None):
        specs = [self.spec.with_genes(x) for x in _genes(population)]
        episodes = self.pool.evaluate(specs, publish_diagnostics=publish_diagnostics,
                                      on_episode=on_episode, on_spin=on_spin)
        return Evaluation.of_fitness([e.fitness for e in episodes], episodes)


class ChatteringWeightedProblem:
    """F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i of each gain set, from the whole
    episodes of `problem` (a TwinProblem with whole=True, or a RosProblem);
    DIVERGED_FITNESS where an episode diverged."""

    n_obj = 1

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
        return Evaluation.of_fitness([self.weighted(e) for e in episodes], episodes)


def config_of(genes, scenario):
    """The smc ControllerConfig of ten genes (nine gains and φ) in `scenario`."""
    genes = [float(v) for v in genes]
    return ControllerConfig(genes=tuple(genes[:9]), law='smc', boundary_layer=genes[9],
                            torque_limit=scenario.torque_limit)


class PlantSetProblem:
    """The two objectives of SPEC 5.1 on a plant set, evaluated on the twin (in parallel
    over individuals and plants): mean ISE and mean chattering over the plants; the
    violation is the number of plants a gain set diverged on."""

    n_obj = 2

    def __init__(self, scenario, plants, plant_seed):
        self.scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
        self.plants = plant_set(plant_seed, plants, base=self.scenario.plant_params())
        # the spec of every episode; the boundary layer is each individual's tenth gene
        self.spec = EpisodeSpec(self.scenario, config_of([1.0] * 9 + [0.0], self.scenario))
        self.twin = Twin.of(self.spec, plants=self.plants)

    def __call__(self, X):
        return self.on_twin(X)

    def on_twin(self, X):
        """The Evaluation of X (n, 10) on the twin."""
        X = np.asarray(X, dtype=float)
        return self.evaluation(self.twin.plant_set_objectives(X[:, :9],
                                                              boundary_layers=X[:, 9]))

    @staticmethod
    def evaluation(result, episodes=()):
        """The Evaluation of a PlantSetResult."""
        objectives = np.column_stack([result.ise.mean(axis=1), result.chattering.mean(axis=1)])
        return Evaluation(objectives=objectives,
                          violation=result.diverged.sum(axis=1).astype(float),
                          episodes=list(episodes), plant_set=result)

    def preset(self, name):
        """A preset's mean ISE, mean chattering and plants diverged on, on this set (on the
        twin)."""
        twin = Twin.of(EpisodeSpec(self.scenario, load_preset(name)), plants=self.plants)
        result = twin.plant_set_objectives(np.asarray([twin.spec.controller.genes]))
        return {'mean_ise': float(result.ise.mean()),
                'mean_chattering': float(result.chattering.mean()),
                'diverged_plants': int(result.diverged.sum())}


class RosPlantSetProblem(PlantSetProblem):
    """PlantSetProblem over ROS on `pool`: every (individual, plant) pair one episode, the
    worker's sim given the plant by parameters. Its objectives are the twin's to 1e-9
    relative wherever a gain set stays bounded; a pair that diverges is analysed up to the
    state its failing period started from (the twin's kernel counts that period too), which
    steers nothing: infeasible individuals are ranked by their violation alone."""

    def __init__(self, scenario, plants, plant_seed, pool):
        super().__init__(scenario, plants, plant_seed)
        self.pool = pool

    def __call__(self, X, on_episode=None, on_spin=None):
        X = np.asarray(X, dtype=float)
        specs = [EpisodeSpec(self.scenario, config_of(x, self.scenario), plant=plant)
                 for x in X for plant in self.plants]
        episodes = self.pool.evaluate(specs, on_episode=on_episode, on_spin=on_spin)
        shape = (X.shape[0], len(self.plants))
        status = np.array([STATUS_CODES[e.reason] if e.diverged else RUNNING
                           for e in episodes], dtype=np.int64).reshape(shape)
        result = PlantSetResult(
            ise=np.array([e.metrics['ise'] for e in episodes]).reshape(shape),
            chattering=np.array([e.metrics['chattering'] for e in episodes]).reshape(shape),
            diverged=status != RUNNING, status=status)
        return self.evaluation(result, episodes)
