"""The settings of a GA run (`GAOptions`), validated when made; the defaults are the paper's
(SPEC 5) and MATLAB's `ga`. The operators they choose are described in `algorithm`."""

from dataclasses import dataclass
import math

import numpy as np

from cyl_arm_ga.ga.termination import Termination


GENE_NAMES = ('c1', 'c2', 'c3', 'c4', 'c5', 'c6', 'lambda1', 'lambda2', 'lambda3')
JOINT_GROUPS = ((0, 1, 6), (2, 3, 7), (4, 5, 8))   # (a_i, b_i, lambda_i) of each joint
CROSSOVERS = ('blend', 'heuristic', 'scattered')


def normalise(options):
    """Set a frozen options object's bounds to a float or a tuple of floats, and its groups,
    crossovers and ratio step to tuples (JSON-able, comparable)."""
    for name in ('lower', 'upper'):
        v = np.asarray(getattr(options, name), dtype=float)
        object.__setattr__(options, name, float(v) if v.ndim == 0 else tuple(v.tolist()))
    if options.gene_groups is not None:
        object.__setattr__(options, 'gene_groups',
                           tuple(tuple(int(i) for i in g) for g in options.gene_groups))
    crossover = options.crossover
    object.__setattr__(options, 'crossover',
                       (crossover,) if isinstance(crossover, str) else tuple(crossover))
    object.__setattr__(options, 'ratio_step', tuple(float(v) for v in options.ratio_step))


def check(ok, message):
    """ValueError(message) unless `ok`: an option's check."""
    if not ok:
        raise ValueError(message)


def is_int(v, low):
    """Whether `v` is an integer (not a bool) >= low."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low


@dataclass(frozen=True)
class GAOptions:
    """Settings of a run; defaults are the paper's (SPEC 5) and MATLAB's `ga`."""

    n_genes: int = 9
    lower: float | tuple = 1e-4           # one value for every gene, or one per gene
    upper: float | tuple = 100.0
    population_size: int = 20
    max_generations: int = 1000
    crossover_fraction: float = 0.8
    elite_count: int | None = None        # None: ceil(0.05 * population_size)
    fitness_limit: float = 1e-3
    stall_generations: int = 50
    function_tolerance: float = 1e-6
    max_evaluations: int = 0              # 0: no cap
    seed: int | None = None
    encoding: str = 'log'                 # 'log' (search log10 x) or 'linear'
    tournament_size: int = 2
    crossover: tuple = ('blend', 'heuristic', 'scattered')   # one name or several
    blend_alpha: float = 0.5
    heuristic_ratio: float = 1.2
    gene_groups: tuple | None = None      # None: JOINT_GROUPS if n_genes == 9, else ()
    mutation_scale: float = 0.1           # initial sigma, as a fraction of the encoded range
    mutation_adaptation: str = 'success'  # 'success' (1/5 rule) or 'none'
    sigma_min: float = 1e-6               # floor of the adapted sigma (same units)
    reset_rate: float = 0.02              # per-gene probability of a uniform redraw
    ratio_moves: bool = True              # a ratio-keeping move of one group per mutant
    ratio_step: tuple = (0.01, 1.0)       # its scale range (log-uniform, encoded units)

    def __post_init__(self):
        normalise(self)
        check(is_int(self.n_genes, 1), f'n_genes must be an integer >= 1, got {self.n_genes}')
        check(is_int(self.population_size, 2),
              f'population_size must be an integer >= 2, got {self.population_size}')
        check(0.0 <= self.crossover_fraction <= 1.0,
              f'crossover_fraction must be in [0, 1], got {self.crossover_fraction}')
        check(is_int(self.elites, 0) and self.elites < self.population_size,
              f'elite_count must be an integer in [0, population_size), got {self.elite_count}')
        check(self.seed is None or is_int(self.seed, 0),
              f'seed must be None or an integer >= 0, got {self.seed}')
        check(self.encoding in ('log', 'linear'),
              f"encoding must be 'log' or 'linear', got {self.encoding!r}")
        check(is_int(self.tournament_size, 1),
              f'tournament_size must be an integer >= 1, got {self.tournament_size}')
        check(len(self.crossover) > 0 and set(self.crossover) <= set(CROSSOVERS),
              f'crossover must be one or more of {CROSSOVERS}, got {self.crossover!r}')
        check(self.blend_alpha >= 0.0, f'blend_alpha must be >= 0, got {self.blend_alpha}')
        check(self.heuristic_ratio > 0.0,
              f'heuristic_ratio must be > 0, got {self.heuristic_ratio}')
        check(0.0 < self.mutation_scale <= 1.0,
              f'mutation_scale must be in (0, 1], got {self.mutation_scale}')
        check(self.mutation_adaptation in ('success', 'none'),
              f"mutation_adaptation must be 'success' or 'none', "
              f'got {self.mutation_adaptation!r}')
        check(0.0 < self.sigma_min <= self.mutation_scale,
              f'sigma_min must be in (0, mutation_scale], got {self.sigma_min}')
        check(all(len(g) > 0 and all(0 <= i < self.n_genes for i in g) for g in self.groups),
              f'gene_groups must be non-empty groups of gene indices in [0, {self.n_genes})')
        check(0.0 <= self.reset_rate <= 1.0,
              f'reset_rate must be in [0, 1], got {self.reset_rate}')
        check(len(self.ratio_step) == 2 and 0.0 < self.ratio_step[0] <= self.ratio_step[1],
              f'ratio_step must be (smallest, largest) with 0 < smallest <= largest, '
              f'got {self.ratio_step!r}')
        lower, upper = self.bounds()
        check(np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)),
              'lower and upper must be finite')
        check(np.all(lower <= upper), 'every lower bound must be <= its upper bound')
        check(self.encoding == 'linear' or np.all(lower > 0.0),
              "encoding 'log' needs lower bounds > 0")
        self.termination()  # validates the stopping settings

    @property
    def groups(self):
        """The gene groups in use: `gene_groups`, or for None the joints' when n_genes == 9."""
        if self.gene_groups is None:
            return JOINT_GROUPS if self.n_genes == len(GENE_NAMES) else ()
        return self.gene_groups

    @property
    def elites(self):
        if self.elite_count is None:
            return math.ceil(0.05 * self.population_size)
        return self.elite_count

    @property
    def crossover_children(self):
        """MATLAB: round(crossover_fraction * (population_size - elite_count))."""
        return math.floor(self.crossover_fraction * (self.population_size - self.elites) + 0.5)

    def bounds(self):
        """(lower, upper) as arrays of n_genes values."""
        def vector(v):
            return np.broadcast_to(np.asarray(v, dtype=float), (self.n_genes,)).copy()
        return vector(self.lower), vector(self.upper)

    def termination(self):
        return Termination(self.max_generations, self.fitness_limit, self.stall_generations,
                           self.function_tolerance, self.max_evaluations)
