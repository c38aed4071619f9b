"""Tuning for deployment (SPEC 5.1), ROS-free: NSGA-II over a plant set (on the twin, or on
the workers of a run through problems.RosPlantSetProblem).

    from cyl_arm_ga import tune, TuningSettings
    result = tune(TuningSettings(objective='pareto'))   # the defaults of SPEC 5.1
    result.chosen_config                                # ControllerConfig to deploy

Ten genes, c1 … c6, λ1 … λ3 and the boundary layer φ of the `smc` law. Two objectives over
the tuning plant set (plants 0 … N−1 of seed `plant_seed`, SPEC 4.1): the mean ISE and the
mean chattering. The constraint violation of a gain set is the number of plants it diverged
on, so any gain set that diverges somewhere is dominated by every one that does not. The
chosen point is the lowest mean ISE among front points whose mean chattering is at most
`chattering_limit` (default: the fuzzy_smc preset's mean chattering over the same plants).

`ParetoTuning` runs it one generation at a time; a run.Run (what `tune()` and the optimizer
run) reports, publishes and checkpoints between generations.
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numpy as np

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.ga import NSGA2
from cyl_arm_ga.ga import NSGA2Options
from cyl_arm_ga.ga.options import is_int
from cyl_arm_ga.tuning.problems import config_of
from cyl_arm_ga.tuning.problems import PARETO_GENE_NAMES
from cyl_arm_ga.tuning.problems import PlantSetProblem
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig


OBJECTIVES = ('mean_ise', 'mean_chattering')
GAIN_BOUNDS = (1e-4, 100.0)          # SPEC 5
BOUNDARY_LAYER_BOUNDS = (1e-4, 10.0)  # SPEC 5.1
DEFAULT_SCENARIO = '1khz_deploy'
DEFAULT_POPULATION = 40
DEFAULT_GENERATIONS = 100
COMPARED_PRESETS = ('conventional_smc', 'fuzzy_smc', 'table2')  # on the tuning plants


def check_plant_set(plants, plant_seed, chattering_limit):
    """The tuning plant set and its chattering limit; ValueError names the parameter."""
    for name, value, ok, message in (
            ('plants', plants, is_int(plants, 1), 'an integer >= 1 (plants in the tuning set)'),
            ('plant_seed', plant_seed, is_int(plant_seed, 0), 'an integer >= 0'),
            ('chattering_limit', chattering_limit, chattering_limit is None or (
                isinstance(chattering_limit, (int, float, np.floating))
                and not isinstance(chattering_limit, bool) and not math.isnan(chattering_limit)
                and chattering_limit >= 0.0),
             "a number >= 0 (unset: the fuzzy_smc preset's mean chattering)")):
        if not ok:
            raise ValueError(f'parameter {name}: {message}, got {value!r}')


@dataclass(frozen=True)
class ParetoSettings:
    """What a deployment tuning depends on; ValueError names the parameter at fault."""

    scenario: str = DEFAULT_SCENARIO
    plants: int = 8
    plant_seed: int = 1
    chattering_limit: float | None = None   # None: the fuzzy_smc preset's, same plants
    population_size: int = DEFAULT_POPULATION
    max_generations: int = DEFAULT_GENERATIONS
    max_evaluations: int = 0
    seed: int = 0

    def __post_init__(self):
        check_plant_set(self.plants, self.plant_seed, self.chattering_limit)
        if not is_int(self.seed, 0):
            raise ValueError(f'parameter seed: an integer >= 0, got {self.seed!r}')
        self.options()  # population, generations, evaluations

    def options(self):
        try:
            return NSGA2Options(
                n_genes=len(PARETO_GENE_NAMES),
                lower=(GAIN_BOUNDS[0],) * 9 + (BOUNDARY_LAYER_BOUNDS[0],),
                upper=(GAIN_BOUNDS[1],) * 9 + (BOUNDARY_LAYER_BOUNDS[1],),
                population_size=self.population_size, max_generations=self.max_generations,
                max_evaluations=self.max_evaluations, seed=self.seed, crowding='log')
        except ValueError as error:
            raise ValueError(f'NSGA-II settings: {error}') from None


def choose(objectives, violation, limit):
    """Index of the chosen point of a front: the lowest mean ISE among feasible points with
    mean chattering <= limit; (index, True). If none meets the limit, the feasible point of
    lowest chattering, (index, False); (None, False) if no point is feasible."""
    objectives = np.asarray(objectives, dtype=float)
    feasible = np.asarray(violation) <= 0.0
    within = feasible & (objectives[:, 1] <= limit)
    if within.any():
        candidates = np.flatnonzero(within)
        return int(candidates[np.argmin(objectives[candidates, 0])]), True
    if feasible.any():
        candidates = np.flatnonzero(feasible)
        return int(candidates[np.argmin(objectives[candidates, 1])]), False
    return None, False


@dataclass
class FrontResult:
    """The outcome of NSGA-II on the plant set: the front and the chosen point (a run's
    whole result is cyl_arm_ga.tuning.tune.TuningResult)."""

    success: bool
    message: str
    stop_reason: str
    front_x: np.ndarray          # (k, 10) genes
    front_f: np.ndarray          # (k, 2) mean ISE, mean chattering
    front_diverged: np.ndarray   # (k, P) bool
    chosen: int | None           # index into the front
    limit_met: bool
    chattering_limit: float
    chosen_config: ControllerConfig | None
    presets: dict
    generations: int
    evaluations: int
    history: list = field(default_factory=list)


class ParetoTuning:
    """NSGA-II on a PlantSetProblem (or `problem`, e.g. a RosPlantSetProblem of the same
    plant set), one generation per `step()`; resumable via state_dict."""

    def __init__(self, settings, state=None, problem=None):
        self.settings = settings
        self.problem = problem if problem is not None else PlantSetProblem(
            settings.scenario, settings.plants, settings.plant_seed)
        self.presets = {name: self.problem.preset(name) for name in COMPARED_PRESETS}
        self.chattering_limit = (self.presets['fuzzy_smc']['mean_chattering']
                                 if settings.chattering_limit is None
                                 else float(settings.chattering_limit))
        self.moga = NSGA2(settings.options()) if state is None else NSGA2.from_state_dict(state)
        self.last = None   # (X, Evaluation) of the last generation evaluated

    @property
    def done(self):
        return self.moga.done

    def step(self):
        """Evaluate one generation and tell it; returns its history row."""
        X = self.moga.ask()
        self.tell(X, self.problem(X))
        return self.moga.history[-1]

    def tell(self, X, evaluation):
        """Tell NSGA-II the Evaluation of the batch X it asked for."""
        self.moga.tell(evaluation.objectives, evaluation.violation)
        self.last = (X, evaluation)

    def chosen(self):
        """(genes, objectives, limit_met) of the current front's chosen point, or Nones."""
        x, f, cv = self.moga.front()
        if x is None:
            return None, None, False
        index, met = choose(f, cv, self.chattering_limit)
        return (None, None, False) if index is None else (x[index], f[index], met)

    def state_dict(self):
        return self.moga.state_dict()

    def result(self):
        x, f, cv = self.moga.front()
        # per-plant divergence of the front points: the same episodes on the twin
        diverged = self.problem.on_twin(x).plant_set.diverged
        index, met = choose(f, cv, self.chattering_limit)
        config = None if index is None else config_of(x[index], self.problem.scenario)
        if index is None:
            message = 'no gain set stayed bounded on every tuning plant'
        elif met:
            message = (f'chosen: the lowest mean ISE with mean chattering <= '
                       f'{self.chattering_limit:.4g}')
        else:
            message = (f'no front point has mean chattering <= {self.chattering_limit:.4g}; '
                       f'chosen: the front point of lowest chattering')
        return FrontResult(
            success=index is not None and met,
            message=f'nsga-ii stopped because {self.moga.message}; {message}.',
            stop_reason=self.moga.stop_reason, front_x=x, front_f=f, front_diverged=diverged,
            chosen=index, limit_met=met, chattering_limit=self.chattering_limit,
            chosen_config=config, presets=self.presets, generations=self.moga.generation,
            evaluations=self.moga.evaluations, history=self.moga.history)


ACCEPTANCE_SEED = 2      # SPEC 4.1: acceptance plants, never seen in tuning
ACCEPTANCE_PLANTS = 30


def plant_set_metrics(config, scenario, seed=ACCEPTANCE_SEED, count=ACCEPTANCE_PLANTS):
    """Mean ISE, chattering and e_max of `config` over plants 0 … count−1 of `seed` in
    `scenario` (e_max from the scenario's error window: the onset when disturbed), and how
    many of them diverged."""
    scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
    plants = plant_set(seed, count, base=scenario.plant_params())
    twin = Twin.of(EpisodeSpec(scenario, config), plants=plants)
    episodes = [twin.episode(config.genes, plant=j) for j in range(count)]
    bounded = [e for e in episodes if not e.diverged]

    def mean(metric):
        return float(np.mean([e.metrics[metric] for e in bounded])) if bounded else math.inf
    return {'mean_ise': mean('ise'), 'mean_chattering': mean('chattering'),
            'mean_e_max': mean('e_max'), 'diverged': len(episodes) - len(bounded),
            'plants': count, 'plant_seed': seed, 'scenario': scenario.name}
