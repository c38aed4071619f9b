"""Figure 4: GA quality at the paper's budget, against SciPy's differential evolution (and
CMA-ES when the `cma` package can be installed for the benchmark) and the paper's Table 2.

Every optimiser gets the same problem: the twin's ISE in `paper` for the nine genes, each in
[1e-4, 100] and searched as log10 (as the GA's default encoding), at most `budget`
evaluations, the same seeds. The GA is the project's, with its shipped defaults
(`minimize(problem, seed=..., max_evaluations=...)`).
"""

import importlib
import math
import os
import subprocess
import sys

import numpy as np
from scipy.optimize import differential_evolution
import stats

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.ga import minimize
from cyl_arm_sim.scenarios import get_scenario


HERE = os.path.dirname(os.path.abspath(__file__))
# Bench-only packages (pip --target), outside the repository and the project's venv.
DEPS = os.path.join(os.environ.get('XDG_CACHE_HOME', os.path.expanduser('~/.cache')),
                    'cyl_arm_bench', f'py{sys.version_info[0]}{sys.version_info[1]}')
TABLE2 = (2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532)
LOWER, UPPER = 1e-4, 100.0
N_GENES = 9


class CountedProblem:
    """The twin's fitness of a batch (n, 9) in gene units, counting evaluations."""

    def __init__(self, twin):
        self.twin = twin
        self.evaluations = 0
        self.best = math.inf

    def __call__(self, population):
        population = np.atleast_2d(population)
        fitness = self.twin.fitness(population)
        self.evaluations += len(population)
        self.best = min(self.best, float(np.min(fitness)))
        return fitness


def run_ga(twin, seed, budget):
    problem = CountedProblem(twin)
    result = minimize(problem, seed=seed, max_evaluations=budget)
    return result.f, problem.evaluations


def de_settings(budget, popsize=10):
    """(popsize, maxiter) with (maxiter + 1)·popsize·9 <= budget (SciPy evaluates an initial
    population and then popsize·9 per generation)."""
    per_generation = popsize * N_GENES
    return popsize, budget // per_generation - 1


def run_de(twin, seed, budget):
    problem = CountedProblem(twin)
    popsize, maxiter = de_settings(budget)

    def objective(z):  # vectorized: z is (9, S) in log10 units
        return problem(10.0 ** np.asarray(z).T)

    bounds = [(math.log10(LOWER), math.log10(UPPER))] * N_GENES
    differential_evolution(objective, bounds, maxiter=maxiter, popsize=popsize, tol=0.0,
                           polish=False, rng=seed, vectorized=True, updating='deferred')
    return problem.best, problem.evaluations


def cma_module():
    """The `cma` package for the benchmark only: installed with pip --target into DEPS (not
    the project's venv, not a project dependency); None when that is not possible."""
    if DEPS not in sys.path:
        sys.path.insert(0, DEPS)
    try:
        import cma
        return cma
    except ImportError:
        pass
    try:
        subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet', '--target', DEPS,
                        '--no-deps', 'cma'], check=True, timeout=300,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        importlib.invalidate_caches()  # DEPS did not exist when it was put on sys.path
        import cma
        return cma
    except (subprocess.SubprocessError, OSError, ImportError):
        return None


def run_cma(cma, twin, seed, budget):
    problem = CountedProblem(twin)
    low, high = math.log10(LOWER), math.log10(UPPER)
    options = {'bounds': [low, high], 'seed': seed + 1, 'verbose': -9,
               'maxfevals': budget, 'tolfun': 0.0, 'tolx': 0.0}
    es = cma.CMAEvolutionStrategy([0.5 * (low + high)] * N_GENES, 0.25 * (high - low),
                                  options)
    while not es.stop() and problem.evaluations < budget:
        z = es.ask()
        left = budget - problem.evaluations
        if len(z) > left:  # the budget ends inside this generation
            problem(10.0 ** np.array(z[:left]))
            break
        es.tell(z, problem(10.0 ** np.array(z)).tolist())
    return problem.best, problem.evaluations


def measure(seeds, budget=2680, with_cma=True):
    """The figure 4 rows (best ISE, lower is better)."""
    twin = Twin(get_scenario('paper'))
    table2 = float(twin.fitness(np.array(TABLE2)[None])[0])
    runs = {'GA (cyl_arm_ga, defaults)': run_ga,
            'SciPy differential_evolution': run_de}
    cma = cma_module() if with_cma else None
    if cma is not None:
        runs['CMA-ES (cma %s)' % cma.__version__] = lambda t, s, b: run_cma(cma, t, s, b)
    best = {name: [] for name in runs}
    evaluations = {name: [] for name in runs}
    for seed in seeds:
        for name, run in runs.items():
            f, n = run(twin, seed, budget)
            best[name].append(f)
            evaluations[name].append(n)
    ga_name = 'GA (cyl_arm_ga, defaults)'
    popsize, maxiter = de_settings(budget)
    rows = [stats.figure(
        f'GA best ISE, paper, {budget} evaluations', 'ISE', best[ga_name],
        "Table 2's ISE", [table2] * len(seeds), target=0.1, seeds=list(seeds),
        evaluations=evaluations[ga_name], table2_ise=table2)]
    for name in runs:
        if name == ga_name:
            continue
        extra = {'popsize': popsize, 'maxiter': maxiter} if 'differential' in name else {}
        of_medians = stats.summary(best[ga_name])['median'] / stats.summary(best[name])['median']
        row = stats.figure(
            f'GA best ISE vs {name}', 'ISE', best[ga_name], f'{name} best ISE', best[name],
            target=1.0, seeds=list(seeds), evaluations=evaluations[name],
            ratio_of_medians=of_medians, **extra)
        row['meets_target'] = of_medians <= 1.0  # the target compares the medians
        rows.append(row)
    if cma is None and with_cma:
        rows.append({'name': 'CMA-ES', 'skipped': 'the cma package could not be installed'})
    return rows
