"""Beyond the paper, on the twin: a Monte Carlo robustness study and a chattering trade-off.

Robustness: the plant's masses m2, m3 and inertia I1 each scaled by U(1 − r, 1 + r) against
the controller's nominal model (Scenario.plant_scale), viscous friction Fv ~ U(0, Fv_max) per
joint, from one seeded numpy Generator; every controller meets the same plants. (m1 does not
enter the model, SPEC 1.1; measurement noise is not implemented in the simulator.)

Trade-off: the paper claims its GA reduces chattering, but its fitness is the ISE alone. Here
the GA minimises F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i for a few weights w_c
(optionally under a torque limit), each individual a twin episode with traces; the best of each
weight gives one point of the ISE-against-chattering curve.

No rclpy and no matplotlib here: results are plain dicts (JSON-able) that figures.py draws.
"""

from dataclasses import replace

import numpy as np

from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.ga import GA
from cyl_arm_ga.ga import GAOptions
from cyl_arm_ga.tuning.problems import ChatteringWeightedProblem
from cyl_arm_ga.tuning.problems import TwinProblem
from cyl_arm_smc.laws import GENE_NAMES


ROBUSTNESS_METRICS = ('ise', 'e_max', 'chattering', 'tau_peak')
MASS_RANGE = 0.2
FRICTION_MAX = (2.0, 20.0, 20.0)   # N·m·s/rad, N·s/m, N·s/m
DEFAULT_WEIGHTS = (0.0, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5)  # at 1 kHz: ISE ~ 1e-2, chattering ~ 1e9


def _twin(scenario, config):
    return Twin(scenario, law=config.law, boundary_layer=config.boundary_layer,
                phi_s=config.phi_s, phi_r=config.phi_r)


def perturbed_plants(scenario, n, seed, mass_range=MASS_RANGE, friction_max=FRICTION_MAX):
    """n variants of `scenario` with scaled masses and friction (same seed, same plants)."""
    rng = np.random.default_rng(seed)
    variants = []
    for i in range(n):
        scale = {name: float(rng.uniform(1.0 - mass_range, 1.0 + mass_range))
                 for name in ('m2', 'm3', 'I1')}
        friction = tuple(float(v) for v in rng.uniform(0.0, friction_max))
        variants.append(replace(scenario, name=f'{scenario.name}_mc{i}', plant_scale=scale,
                                friction=friction))
    return variants


def robustness_study(scenarios, controllers, n, seed=0, mass_range=MASS_RANGE,
                     friction_max=FRICTION_MAX):
    """Every controller ((name, ControllerConfig) pairs) on the same n perturbed plants of
    each scenario. Returns {'scenarios': {name: {'plants': [...], 'controllers':
    {controller: {metric: [...], 'diverged': [...]}}}}, settings...}."""
    result = {'n': n, 'seed': seed, 'mass_range': mass_range,
              'friction_max': list(friction_max), 'metrics': list(ROBUSTNESS_METRICS),
              'scenarios': {}}
    for scenario in scenarios:
        plants = perturbed_plants(scenario, n, seed, mass_range, friction_max)
        entry = {'plants': [{'plant_scale': p.plant_scale, 'friction': list(p.friction)}
                            for p in plants], 'controllers': {}}
        for name, config in controllers:
            values = {m: [] for m in ROBUSTNESS_METRICS}
            diverged = []
            for plant in plants:
                episode = _twin(plant, config).episode(config.genes)
                diverged.append(bool(episode.diverged))
                for m in ROBUSTNESS_METRICS:
                    values[m].append(None if episode.diverged else episode.metrics[m])
            entry['controllers'][name] = {**values, 'diverged': diverged}
        result['scenarios'][scenario.name] = entry
    return result


class ChatteringFitness(ChatteringWeightedProblem):
    """F = ISE + w_c·chattering + w_τ·Σ_i tau_peak_i of each gain set in X (n, 9), from twin
    episodes (problems.ChatteringWeightedProblem over a whole-episode TwinProblem), as the
    GA takes it: the fitness array; DIVERGED_FITNESS where an episode diverged. Keeps every
    evaluated point."""

    def __init__(self, twin, chattering_weight, torque_weight=0.0):
        super().__init__(TwinProblem(twin.spec, whole=True, twin=twin), chattering_weight,
                         torque_weight)
        self.twin = twin
        self.points = []  # (ise, chattering) of every episode that did not diverge

    def terms(self, genes):
        """(fitness, ise, chattering, diverged) of one gain set."""
        episode = self.twin.episode(genes)
        if episode.diverged:
            return DIVERGED_FITNESS, None, None, True
        return self.weighted(episode), episode.metrics['ise'], episode.metrics['chattering'], \
            False

    def __call__(self, population):
        evaluation = super().__call__(population)
        self.points += [(e.metrics['ise'], e.metrics['chattering'])
                        for e in evaluation.episodes if not e.diverged]
        return evaluation.fitness


def tradeoff_study(scenario, weights=DEFAULT_WEIGHTS, torque_weight=0.0, population_size=20,
                   max_generations=60, seed=0, references=()):
    """One GA per chattering weight on `scenario` (law smc, sign); `references` are
    (name, ControllerConfig) pairs placed on the same axes."""
    result = {'scenario': scenario.name, 'torque_limit': list(scenario.torque_limit),
              'torque_weight': torque_weight, 'population_size': population_size,
              'max_generations': max_generations, 'seed': seed, 'runs': [],
              'references': []}
    twin = Twin(scenario)
    for weight in weights:
        problem = ChatteringFitness(twin, weight, torque_weight)
        ga = GA(GAOptions(population_size=population_size, max_generations=max_generations,
                          seed=seed, fitness_limit=0.0))
        while not ga.done:
            ga.tell(problem(ga.ask()))
        fitness, ise, chattering, diverged = problem.terms(ga.best_x)
        sample = problem.points[::max(1, len(problem.points) // 400)]
        result['runs'].append({
            'chattering_weight': weight, 'fitness': fitness, 'ise': ise,
            'chattering': chattering, 'diverged': diverged,
            'genes': dict(zip(GENE_NAMES, ga.best_x.tolist())),
            'generations': ga.generation, 'evaluations': ga.evaluations,
            'stop_reason': ga.stop_reason, 'evaluated': [list(p) for p in sample]})
    for name, config in references:
        episode = _twin(scenario, config).episode(config.genes)
        result['references'].append({
            'name': name, 'diverged': episode.diverged,
            'ise': None if episode.diverged else episode.metrics['ise'],
            'chattering': None if episode.diverged else episode.metrics['chattering']})
    return result
