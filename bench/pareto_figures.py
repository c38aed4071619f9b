"""Figure 6: the deployment tuning's front against pymoo's NSGA2, same problem and budget.

Both search the same ten genes in the same log10 box (SPEC 5, 5.1), on the same objectives
(mean ISE, mean chattering over the 8 tuning plants of seed 1 in `1khz_deploy`) with the
same constraint (plants diverged on, <= 0), the same population and the same number of
evaluated gain sets. pymoo runs its NSGA2 defaults (SBX crossover, polynomial mutation,
binary tournaments). The figure is the hypervolume of each final front with the reference
point (mean ISE, mean chattering) of the conventional SMC preset on the same plants: the
area of objective space in which a front beats that preset. Higher is better.

pymoo is a benchmark-only dependency: installed with pip --target into ga_figures.DEPS at
the versions pinned in constraints.txt, never into the project's venv.
"""

import importlib
import math
import os
import subprocess
import sys

from ga_figures import DEPS
import numpy as np
import stats

from cyl_arm_ga.ga.ranking import hypervolume_2d
from cyl_arm_ga.tuning.deployment import ParetoSettings
from cyl_arm_ga.tuning.deployment import ParetoTuning


HERE = os.path.dirname(os.path.abspath(__file__))
# pymoo and what its NSGA2 imports (numpy, scipy, matplotlib come from the venv).
PYMOO_PACKAGES = ('pymoo', 'moocore', 'cffi', 'pycparser', 'platformdirs', 'alive-progress',
                  'about-time', 'grapheme')


def pymoo_module():
    """pymoo at its pinned version, None when it cannot be installed."""
    if DEPS not in sys.path:
        sys.path.insert(0, DEPS)
    try:
        import pymoo
        return pymoo
    except ImportError:
        pass
    constraints = os.path.join(os.path.dirname(HERE), 'constraints.txt')
    try:
        subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet', '--target', DEPS,
                        '--no-deps', '-c', constraints, *PYMOO_PACKAGES], check=True,
                       timeout=600, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        importlib.invalidate_caches()
        import pymoo
        return pymoo
    except (subprocess.SubprocessError, OSError, ImportError):
        return None


def run_ours(settings):
    tuning = ParetoTuning(settings)
    while not tuning.done:
        tuning.step()
    _, f, cv = tuning.moga.front()
    return tuning, f[cv <= 0.0], tuning.moga.evaluations


def run_pymoo(tuning, settings):
    """pymoo's NSGA2 on the same problem (genes as log10 in the same box)."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
    evaluate = tuning.problem
    lower, upper = (np.log10(b) for b in settings.options().bounds())
    counted = {'evaluations': 0}

    class PlantSet(Problem):
        def __init__(self):
            super().__init__(n_var=lower.size, n_obj=2, n_ieq_constr=1, xl=lower, xu=upper)

        def _evaluate(self, z, out, *args, **kwargs):
            evaluation = evaluate(10.0 ** np.asarray(z))
            counted['evaluations'] += len(z)
            out['F'] = evaluation.objectives
            out['G'] = evaluation.violation[:, None]

    budget = settings.population_size * (settings.max_generations + 1)
    result = minimize(PlantSet(), NSGA2(pop_size=settings.population_size),
                      ('n_eval', budget), seed=settings.seed + 1, verbose=False)
    front = np.empty((0, 2)) if result.F is None else np.atleast_2d(result.F)
    feasible = (np.empty(0, bool) if result.G is None
                else np.atleast_2d(result.G)[:, 0] <= 0.0)
    return front[feasible] if front.size else front, counted['evaluations']


def measure(seeds, generations):
    """The figure 6 row: hypervolume of our front over pymoo's (ratio; target >= 1)."""
    pymoo = pymoo_module()
    if pymoo is None:
        return [{'name': 'front hypervolume vs pymoo NSGA2',
                 'skipped': 'the pymoo package could not be installed'}]
    ours, theirs, evaluations, lowest_ise = [], [], [], []
    reference = None
    for seed in seeds:
        settings = ParetoSettings(max_generations=generations, seed=seed)
        tuning, front, n_ours = run_ours(settings)
        conventional = tuning.presets['conventional_smc']
        reference = (conventional['mean_ise'], conventional['mean_chattering'])
        pymoo_front, n_pymoo = run_pymoo(tuning, settings)
        ours.append(hypervolume_2d(front, reference))
        theirs.append(hypervolume_2d(pymoo_front, reference) if pymoo_front.size else 0.0)
        evaluations.append((n_ours, n_pymoo))
        lowest_ise.append([float(np.min(f[:, 0])) if f.size else None
                           for f in (front, pymoo_front)])
    ratios = [a / b if b > 0 else math.inf for a, b in zip(ours, theirs)]
    row = stats.figure(
        f'front hypervolume vs pymoo {pymoo.__version__} NSGA2, 1khz_deploy, 8 plants',
        'ISE·chattering', ours, f'pymoo {pymoo.__version__} NSGA2 hypervolume', theirs,
        ratios=ratios, target=1.0, better='higher', seeds=list(seeds),
        evaluations=evaluations, lowest_mean_ise_ours_pymoo=lowest_ise,
        population=ParetoSettings().population_size,
        generations=generations, reference_point=list(reference))
    row['better'] = 'higher'
    return [row]
