"""NSGA-II with an ask()/tell() interface: the project's GA made multi-objective.

    moga = NSGA2(n_objectives=2, seed=1)
    while not moga.done:
        X = moga.ask()                      # (n, n_genes) individuals, in gene units
        F, violation = problem(X)           # (n, m) objectives (minimised), (n,) >= 0
        moga.tell(F, violation)
    moga.front()                            # X, F, violation of the non-dominated set

Generation scheme (Deb et al. 2002, as pymoo's NSGA2 and MATLAB's `gamultiobj`): the
initial population is generation 0. Each generation makes `population_size` children from
parents chosen by binary crowded tournaments (lower front wins, then the larger crowding
distance), evaluates them, and keeps the best `population_size` of parents and children by
front and crowding distance (`ranking.survivors`). Domination is constrained
(`ranking.dominance_matrix`): an individual with violation > 0 is dominated by every
feasible one. The parents are never evaluated again (the objectives are deterministic).

Operators are the single-objective GA's (`operators`), chosen by the same argument: the
genes are searched in log10 space, crossover_fraction of the children are made by one of
BLX-alpha blending, heuristic crossover (from the tournament's loser through its winner) or
scattered crossover of whole joints, the rest by Gaussian mutation, rare uniform resets and
ratio-keeping moves of a joint's genes. The mutation step is fixed (`mutation_scale` of the
encoded range): the 1/5 success rule needs a single fitness to call a mutant better.

`crowding` 'log' measures crowding distances on log10 of the objectives (which must then be
> 0): for objectives that span decades (ISE 1e-1..1e1, chattering 1e4..1e12) it spreads the
front evenly per decade instead of crowding the points where the values are small.

Randomness: one `numpy.random.Generator` drives the run; the same seed gives a bit-identical
run, and `state_dict()` / `NSGA2.from_state_dict()` resume a run exactly.
"""

from dataclasses import asdict
from dataclasses import dataclass
import math

import numpy as np

from cyl_arm_ga.ga import operators as op
from cyl_arm_ga.ga.ask_tell import AskTell
from cyl_arm_ga.ga.options import check
from cyl_arm_ga.ga.options import CROSSOVERS
from cyl_arm_ga.ga.options import is_int
from cyl_arm_ga.ga.options import JOINT_GROUPS
from cyl_arm_ga.ga.options import normalise
from cyl_arm_ga.ga.ranking import crowded_tournament
from cyl_arm_ga.ga.ranking import survivors
from cyl_arm_ga.ga.result import Result
from cyl_arm_ga.ga.termination import BudgetTermination
from cyl_arm_ga.strict_json import array_of_json
from cyl_arm_ga.strict_json import json_array


STATE_VERSION = 1


@dataclass(frozen=True)
class NSGA2Options:
    """Settings of a multi-objective run (SPEC 5.1: population 40)."""

    n_genes: int = 10
    n_objectives: int = 2
    lower: float | tuple = 1e-4           # one value for every gene, or one per gene
    upper: float | tuple = 100.0
    population_size: int = 40
    max_generations: int = 100
    max_evaluations: int = 0              # 0: no cap
    seed: int | None = None
    encoding: str = 'log'
    crossover_fraction: float = 0.8
    crossover: tuple = ('blend', 'heuristic', 'scattered')
    blend_alpha: float = 0.5
    heuristic_ratio: float = 1.2
    gene_groups: tuple | None = None      # None: the joints' when there are 9 or 10 genes
    mutation_scale: float = 0.05          # Gaussian step, as a fraction of the encoded range
    reset_rate: float = 0.02
    ratio_moves: bool = True
    ratio_step: tuple = (0.01, 1.0)
    crowding: str = 'linear'              # 'linear' or 'log' (crowding on log10 F)

    def __post_init__(self):
        normalise(self)
        check(is_int(self.n_genes, 1), f'n_genes must be an integer >= 1, got {self.n_genes}')
        check(is_int(self.n_objectives, 1),
              f'n_objectives must be an integer >= 1, got {self.n_objectives}')
        check(is_int(self.population_size, 4),
              f'population_size must be an integer >= 4, got {self.population_size}')
        check(self.seed is None or is_int(self.seed, 0),
              f'seed must be None or an integer >= 0, got {self.seed}')
        check(self.encoding in ('log', 'linear'),
              f"encoding must be 'log' or 'linear', got {self.encoding!r}")
        check(0.0 <= self.crossover_fraction <= 1.0,
              f'crossover_fraction must be in [0, 1], got {self.crossover_fraction}')
        check(len(self.crossover) > 0 and set(self.crossover) <= set(CROSSOVERS),
              f'crossover must be one or more of {CROSSOVERS}, got {self.crossover!r}')
        check(0.0 < self.mutation_scale <= 1.0,
              f'mutation_scale must be in (0, 1], got {self.mutation_scale}')
        check(0.0 <= self.reset_rate <= 1.0,
              f'reset_rate must be in [0, 1], got {self.reset_rate}')
        check(all(len(g) > 0 and all(0 <= i < self.n_genes for i in g) for g in self.groups),
              f'gene_groups must be non-empty groups of gene indices in [0, {self.n_genes})')
        check(self.crowding in ('linear', 'log'),
              f"crowding must be 'linear' or 'log', got {self.crowding!r}")
        lower, upper = self.bounds()
        check(np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and
              np.all(lower <= upper), 'lower and upper must be finite with lower <= upper')
        check(self.encoding == 'linear' or np.all(lower > 0.0),
              "encoding 'log' needs lower bounds > 0")
        self.termination()

    @property
    def groups(self):
        if self.gene_groups is None:
            return JOINT_GROUPS if self.n_genes in (9, 10) else ()
        return self.gene_groups

    @property
    def crossover_children(self):
        return math.floor(self.crossover_fraction * self.population_size + 0.5)

    def bounds(self):
        def vector(v):
            return np.broadcast_to(np.asarray(v, dtype=float), (self.n_genes,)).copy()
        return vector(self.lower), vector(self.upper)

    def termination(self):
        return BudgetTermination(self.max_generations, self.max_evaluations)


class NSGA2(AskTell):
    """The NSGA-II of the module docstring. NSGA2(options=None, *, initial_population=None,
    **settings), as `GA`: `settings` override fields of `options`."""

    def __init__(self, options=None, *, initial_population=None, **settings):
        super().__init__(options or NSGA2Options(), initial_population, settings)
        self._f = self._cv = None    # objectives and violation of the population
        self._rank = self._crowding = None

    # ---- state of the run ------------------------------------------------------------------
    @property
    def population(self):
        """(X, F, violation) of the current population, best first; Nones before a tell."""
        if self._z is None:
            return None, None, None
        return self._encoding.decode(self._z), self._f.copy(), self._cv.copy()

    def front(self):
        """(X, F, violation) of the population's first front, sorted by the first objective.
        With no feasible individual it is the least-violating ones."""
        if self._z is None:
            return None, None, None
        index = np.flatnonzero(self._rank == 0)
        index = index[np.lexsort((index, *self._f[index].T[::-1]))]
        return self._encoding.decode(self._z[index]), self._f[index].copy(), \
            self._cv[index].copy()

    # ---- ask / tell ------------------------------------------------------------------------
    def _next_batch(self):
        return self._initial_batch() if self._z is None else self._offspring()

    def tell(self, objectives, violation=None):
        """Objectives (n, m) of the last ask()'s batch, and its violation (n,) (None: all
        feasible; NaN counts as infeasible). NaN objectives count as +inf."""
        if self._pending is None:
            raise RuntimeError('tell() needs a batch from ask() first')
        n, m = self._pending.shape[0], self.options.n_objectives
        f = np.asarray(objectives, dtype=float)
        if f.shape != (n, m):
            raise ValueError(f'expected objectives of shape ({n}, {m}), got {f.shape}')
        f = np.where(np.isnan(f), np.inf, f)
        cv = np.zeros(n) if violation is None else np.asarray(violation, dtype=float)
        if cv.shape != (n,):
            raise ValueError(f'expected {n} violation values, got {np.shape(violation)}')
        cv = np.where(np.isnan(cv), np.inf, np.maximum(cv, 0.0))
        children, self._pending = self._pending, None
        self.evaluations += n
        if self._z is None:
            z, fz, cz = children, f, cv
        else:
            z = np.concatenate([self._z, children])
            fz, cz = np.concatenate([self._f, f]), np.concatenate([self._cv, cv])
        size = min(self.options.population_size, z.shape[0])
        keep, rank, crowding = survivors(fz, cz, size, self._crowding_space(fz))
        self._z, self._f, self._cv = z[keep], fz[keep], cz[keep]
        self._rank, self._crowding = rank[keep], crowding[keep]
        self.generation += 1
        self._record()
        self.stop_reason = self._termination.reason(self.generation, self.evaluations)

    def _crowding_space(self, f):
        if self.options.crowding == 'linear':
            return None
        with np.errstate(divide='ignore', invalid='ignore'):
            return np.log10(np.where(f > 0.0, f, np.nan))

    # ---- one generation --------------------------------------------------------------------
    def _offspring(self):
        o, rng, z = self.options, self._rng, self._z
        lo, hi = self._encoding.z_lower, self._encoding.z_upper
        n_kids, n_x = o.population_size, o.crossover_children
        parents = crowded_tournament(self._rank, self._crowding, n_kids + n_x, rng)
        winners, losers, pm = parents[0:2 * n_x:2], parents[1:2 * n_x:2], parents[2 * n_x:]
        # Tournaments return positions in the population, which is sorted best first.
        first = (winners <= losers)[:, None]
        better = np.where(first, z[winners], z[losers])
        worse = np.where(first, z[losers], z[winners])
        return op.children(better, worse, z[pm], o.mutation_scale, lo, hi, rng, o)

    def _record(self):
        feasible = self._cv <= 0.0
        _, front_f, front_cv = self.front()
        self.history.append({
            'generation': self.generation,
            'evaluations': self.evaluations,
            'front_size': int(front_f.shape[0]),
            'feasible': int(np.count_nonzero(feasible)),
            'min': [float(v) for v in np.min(self._f[feasible], axis=0)]
            if feasible.any() else [math.inf] * self.options.n_objectives,
        })

    # ---- checkpoints -----------------------------------------------------------------------
    def state_dict(self):
        """The whole state as strict JSON types (+inf as None); see from_state_dict."""
        arrays = {'initial': self._initial, 'population': self._z, 'objectives': self._f,
                  'violation': self._cv, 'rank': self._rank, 'crowding': self._crowding,
                  'pending': self._pending}
        return {
            'version': STATE_VERSION,
            'options': asdict(self.options),
            'rng': self._rng.bit_generator.state,
            'generation': self.generation,
            'evaluations': self.evaluations,
            'stop_reason': self.stop_reason,
            **{name: json_array(a) for name, a in arrays.items()},
            'history': [dict(h, min=json_array(h['min'])) for h in self.history],
        }

    @classmethod
    def from_state_dict(cls, state):
        """The run that `state_dict()` described, continuing exactly where it was taken."""
        if state.get('version') != STATE_VERSION:
            raise ValueError(f"unsupported NSGA-II state version {state.get('version')!r}")
        moga = cls(NSGA2Options(**state['options']))
        moga._restore(state)
        moga._f = array_of_json(state['objectives'])
        moga._cv = array_of_json(state['violation'])
        moga._rank = None if state['rank'] is None else np.array(state['rank'], dtype=np.int64)
        moga._crowding = array_of_json(state['crowding'])
        moga.history = [dict(h, min=[float(v) for v in array_of_json(h['min'])])
                        for h in state['history']]
        return moga


def minimize_pareto(problem, options=None, *, callback=None, initial_population=None,
                    **settings):
    """Run NSGA-II on `problem` (X (n, n_genes) -> (F (n, m), violation (n,) or None))."""
    moga = NSGA2(options, initial_population=initial_population, **settings)
    while not moga.done:
        moga.tell(*problem(moga.ask()))
        if callback is not None:
            callback(moga)
    x, f, cv = moga.front()
    feasible = bool(np.all(cv <= 0.0))
    return Result(
        success=feasible, message=f'nsga-ii stopped because {moga.message}.'
        + ('' if feasible else ' No individual was feasible.'),
        stop_reason=moga.stop_reason, x=x, f=f, violation=cv, generations=moga.generation,
        evaluations=moga.evaluations, history=moga.history)
