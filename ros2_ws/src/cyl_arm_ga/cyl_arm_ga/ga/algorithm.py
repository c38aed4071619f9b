"""A real-coded genetic algorithm with MATLAB `ga` semantics and an ask()/tell() interface.

    ga = GA(seed=1)                  # the paper's settings (SPEC 5) are the defaults
    while not ga.done:
        X = ga.ask()                 # (n, n_genes) individuals, in gene units
        ga.tell(problem(X))          # (n,) fitness values, lower is better
    ga.best_x, ga.best_f, ga.stop_reason

Generation scheme (MATLAB `ga`): the `elite_count` best individuals pass to the next
generation unchanged and are not evaluated again (the objective is deterministic). Of the
other population_size - elite_count children, round(crossover_fraction * that) are made by
crossover of two selected parents and the rest by mutation of one selected parent. The
initial population is generation 0; `Termination` says when to stop. With an evaluation cap
the last batch is cut to what the cap allows and filled up with the best old individuals.

Fitness values that are NaN or infinite count as the worst possible (+inf); a penalty such as
the 1e6 of a diverged episode is just a bad value. Selection uses ranks only, so neither can
distort it.

Search space and operators (functions in `operators`, choices and parameters in `GAOptions`):
- Genes are searched in log10 space within their bounds (`encoding='log'`, the default;
  'linear' searches x itself). The gains span orders of magnitude and the objective depends
  on their ratios, which are differences in log space.
- Parents: binary tournaments (`tournament_size`), rank-based and so unmoved by penalties.
- Crossover: each crossover child is made by one operator of `crossover`, drawn uniformly;
  by default a third each of BLX-0.5 blending (explores the parents' box, steps shrink as
  the population converges), MATLAB's heuristic crossover (extrapolates along the line
  through the parents: follows valleys that cut across the axes), and scattered crossover of
  whole gene groups (combines the good joints of two parents: the ISE is a sum over joints).
- Mutation: Gaussian noise of step sigma on every gene, sigma starting at `mutation_scale` of
  each gene's encoded range and adapted by Rechenberg's 1/5 success rule: it grows when more
  than a fifth of the mutants beat their parent and shrinks otherwise. Near the stability
  cliff (one step too far diverges, costing 1e6) failures shrink the step by themselves,
  steady progress keeps it large. Then each gene is redrawn uniformly with probability
  `reset_rate` (rare long jumps, e.g. for a joint left at low gains), and with `ratio_moves`
  two or three genes of one group are moved by one common factor, which keeps their ratios:
  the local optima of the SMC objective lie in bands of constant a_i/b_i, lambda_i/b_i or
  lambda_i/a_i, and this slides along a band where independent steps fall off it.
- Gene groups (`gene_groups`, default the joints' (a_i, b_i, lambda_i) when there are 9
  genes, SPEC 5) are what scattered crossover keeps whole and ratio moves act on; with no
  groups both reduce to their plain forms (gene-by-gene scattered crossover, no ratio moves).

How well these choices search the real objective, against SciPy's differential evolution
and CMA-ES at the paper's budget, is measured in bench/ (bench/README.md, figure 4).

Randomness: one `numpy.random.Generator` (`numpy.random.default_rng(seed)`) drives the whole
run. The same seed gives a bit-identical run. `state_dict()` / `GA.from_state_dict()` capture
everything, the generator's state included, so a run restored from a checkpoint continues
exactly as the uninterrupted one would have.
"""

from dataclasses import asdict
import math

import numpy as np

from cyl_arm_ga.ga import operators as op
from cyl_arm_ga.ga.ask_tell import AskTell
from cyl_arm_ga.ga.options import GAOptions
from cyl_arm_ga.ga.result import Result
from cyl_arm_ga.strict_json import array_of_json
from cyl_arm_ga.strict_json import json_array
from cyl_arm_ga.strict_json import json_safe
from cyl_arm_ga.strict_json import number


STATE_VERSION = 1
class GA(AskTell):
    """The genetic algorithm of the module docstring.

    GA(options=None, *, initial_population=None, **settings): `options` a `GAOptions` (default
    the paper's), `settings` override its fields (`GA(seed=1, max_evaluations=2680)`).
    `initial_population` (k, n_genes), k <= population_size, seeds the first individuals of
    generation 0 (the rest are drawn uniformly in the encoded box).
    """

    def __init__(self, options=None, *, initial_population=None, **settings):
        super().__init__(options or GAOptions(), initial_population, settings)
        self._sigma = self.options.mutation_scale
        self._f = None             # fitness of the population
        self._n_crossover = 0      # the first children of _pending are crossover children
        self._parent_f = None      # fitness of the mutation children's parents
        self._last_improvement = 0

    # ---- state of the run ------------------------------------------------------------------
    @property
    def best_x(self):
        """Best individual so far (gene units), None before the first tell()."""
        return None if self._z is None else self._encoding.decode(self._z[0])

    @property
    def best_f(self):
        return math.inf if self._f is None else float(self._f[0])

    @property
    def population(self):
        """The current population (gene units, best first) and its fitness."""
        if self._z is None:
            return None, None
        return self._encoding.decode(self._z), self._f.copy()

    @property
    def sigma(self):
        """The current mutation step, as a fraction of the encoded range."""
        return self._sigma

    # ---- ask / tell ------------------------------------------------------------------------
    def _next_batch(self):
        if self._z is None:
            z, self._n_crossover, self._parent_f = self._initial_batch(), 0, np.empty(0)
        else:
            z, self._n_crossover, self._parent_f = self._offspring()
        return z

    def tell(self, fitness):
        """Fitness of the batch of the last ask(), shape (n,); NaN and ±inf count as +inf."""
        if self._pending is None:
            raise RuntimeError('tell() needs a batch from ask() first')
        f = np.asarray(fitness, dtype=float).reshape(-1)
        if f.shape != (self._pending.shape[0],):
            raise ValueError(f'expected {self._pending.shape[0]} fitness values, got '
                             f'{np.shape(fitness)}')
        f = np.where(np.isfinite(f), f, np.inf)
        children, self._pending = self._pending, None
        self.evaluations += f.size
        previous_best = self.best_f
        if self._z is None:
            z, fz = children, f
        else:
            self._adapt_sigma(f)
            keep = self._z.shape[0] - children.shape[0]   # elites (+ fillers if cut short)
            z = np.concatenate([self._z[:keep], children])
            fz = np.concatenate([self._f[:keep], f])
        order = np.argsort(fz, kind='stable')
        self._z, self._f = z[order], fz[order]
        self.generation += 1
        if self.best_f < previous_best:
            self._last_improvement = self.generation
        self._record()
        self.stop_reason = self._termination.reason(
            self.generation, self.evaluations, [h['best'] for h in self.history])

    # ---- one generation --------------------------------------------------------------------
    def _offspring(self):
        o, rng, z, f = self.options, self._rng, self._z, self._f
        lo, hi = self._encoding.z_lower, self._encoding.z_upper
        n_kids = z.shape[0] - o.elites
        n_x = min(o.crossover_children, n_kids)
        parents = op.tournament_selection(f, n_kids + n_x, rng, o.tournament_size)
        p1, p2, pm = parents[0:2 * n_x:2], parents[1:2 * n_x:2], parents[2 * n_x:]
        first = (f[p1] <= f[p2])[:, None]
        better, worse = np.where(first, z[p1], z[p2]), np.where(first, z[p2], z[p1])
        return op.children(better, worse, z[pm], self._sigma, lo, hi, rng, o), n_x, f[pm]

    def _adapt_sigma(self, f):
        """1/5 success rule on the mutation children that were evaluated."""
        f_m = f[self._n_crossover:]
        if self.options.mutation_adaptation == 'none' or f_m.size == 0:
            return
        success = float(np.mean(f_m < self._parent_f[:f_m.size]))
        step = math.exp(0.5 * (success - 0.2) / 0.8)
        self._sigma = min(1.0, max(self.options.sigma_min, self._sigma * step))

    def _record(self):
        finite = self._f[np.isfinite(self._f)]
        self.history.append({
            'generation': self.generation,
            'evaluations': self.evaluations,
            'best': self.best_f,
            'mean': float(np.mean(finite)) if finite.size else math.inf,
            'worst': float(self._f[-1]),
            'stall': self.generation - self._last_improvement,
            'sigma': self._sigma,
            'best_x': self.best_x.tolist(),
        })

    # ---- checkpoints -----------------------------------------------------------------------
    def state_dict(self):
        """The whole state as strict JSON types (non-finite numbers as None, as
        `cyl_arm_ga.strict_json` writes them); see from_state_dict."""
        return {
            'version': STATE_VERSION,
            'options': json_safe(asdict(self.options)),
            'rng': self._rng.bit_generator.state,
            'generation': self.generation,
            'evaluations': self.evaluations,
            'last_improvement': self._last_improvement,
            'sigma': self._sigma,
            'stop_reason': self.stop_reason,
            'initial': json_array(self._initial),
            'population': json_array(self._z),
            'fitness': json_array(self._f),
            'pending': json_array(self._pending),
            'n_crossover': self._n_crossover,
            'parent_fitness': json_array(self._parent_f),
            'history': [dict(h, **{k: json_array(h[k]) for k in ('best', 'mean', 'worst')})
                        for h in self.history],
        }

    @classmethod
    def from_state_dict(cls, state):
        """The GA that `state_dict()` described, continuing exactly where it was taken."""
        if state.get('version') != STATE_VERSION:
            raise ValueError(f"unsupported GA state version {state.get('version')!r}")
        # The only non-finite values these options admit: -inf (no fitness limit) and +inf.
        options = dict(state['options'],
                       fitness_limit=number(state['options']['fitness_limit'], -math.inf),
                       function_tolerance=number(state['options']['function_tolerance'],
                                                 math.inf))
        ga = cls(GAOptions(**options))
        ga._restore(state)
        ga._last_improvement = state['last_improvement']
        ga._sigma = state['sigma']
        ga._f = array_of_json(state['fitness'])
        ga._n_crossover = state['n_crossover']
        ga._parent_f = array_of_json(state['parent_fitness'])
        ga.history = [dict(h, **{k: number(h[k], math.inf)
                                 for k in ('best', 'mean', 'worst')}) for h in state['history']]
        return ga


def minimize(problem, options=None, *, callback=None, initial_population=None, **settings):
    """Run a GA on `problem` (X of shape (n, n_genes) -> F of shape (n,)) to its end.

    `callback(ga)`, if given, is called after every generation. Settings as in `GAOptions`.
    """
    ga = GA(options, initial_population=initial_population, **settings)
    while not ga.done:
        ga.tell(problem(ga.ask()))
        if callback is not None:
            callback(ga)
    return Result(
        success=ga.stop_reason in ('fitness_limit', 'stall') and math.isfinite(ga.best_f),
        message=f'ga stopped because {ga.message}.', stop_reason=ga.stop_reason,
        x=ga.best_x, f=ga.best_f, generations=ga.generation, evaluations=ga.evaluations,
        history=ga.history)
