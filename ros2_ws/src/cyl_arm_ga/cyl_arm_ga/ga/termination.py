"""When a GA run stops: MATLAB `ga`'s stopping tests, as one validated object.

`Termination.reason(...)` is asked after every generation (the initial population is
generation 0) and returns None or the reason, checked in this order:

- 'fitness_limit': the best fitness is < `fitness_limit` (SPEC 5: "stop when the best
  fitness < 0.001").
- 'max_evaluations': `max_evaluations` > 0 and that many individuals have been evaluated.
  The GA never asks for more: the last generation is cut short instead.
- 'max_generations': `max_generations` generations after the initial population.
- 'stall': MATLAB's default stall test ('averageChange'), relative as SPEC 5 states it. With
  W = `stall_generations` and best[g] the best fitness after generation g, at a generation
  g >= W the run has stalled when

      (best[g - W] - best[g]) / W <= function_tolerance * |best[g]|,

  i.e. over the last W generations the best improved on average by at most
  `function_tolerance` of its value per generation. A best that has not changed at all for W
  generations always stalls. (MATLAB's code divides by max(1, |best|) instead, which makes
  the test absolute for fitness values below 1: with an ISE of 4e-3 it would stop runs that
  still gain 1 % every 50 generations.)
"""

from dataclasses import dataclass
import math

import numpy as np


MESSAGES = {
    'fitness_limit': 'the best fitness is below fitness_limit',
    'max_evaluations': 'the evaluation budget max_evaluations is exhausted',
    'max_generations': 'the run reached max_generations',
    'stall': ('the average relative change in the best fitness over stall_generations '
              'generations is less than function_tolerance'),
}


@dataclass(frozen=True)
class Termination:
    max_generations: int = 1000
    fitness_limit: float = 1e-3
    stall_generations: int = 50
    function_tolerance: float = 1e-6
    max_evaluations: int = 0  # 0: no cap

    def __post_init__(self):
        def count(name, low):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= low):
                raise ValueError(f'{name} must be an integer >= {low}, got {v!r}')

        count('max_generations', 0)
        count('stall_generations', 1)
        count('max_evaluations', 0)
        # +inf would stop before any search, and a checkpoint writes -inf and +inf alike as null
        if math.isnan(self.fitness_limit) or self.fitness_limit == math.inf:
            raise ValueError(f'fitness_limit must be a number or -inf (no limit), '
                             f'got {self.fitness_limit}')
        if not self.function_tolerance >= 0.0:
            raise ValueError(f'function_tolerance must be >= 0, got {self.function_tolerance}')

    def remaining(self, evaluations):
        """How many more evaluations the cap allows (None: no cap)."""
        if self.max_evaluations == 0:
            return None
        return max(0, self.max_evaluations - evaluations)

    def stalled(self, best):
        """The stall test above on the per-generation best values `best`."""
        w = self.stall_generations
        g = len(best) - 1
        if g < w or not math.isfinite(best[g]):
            return False  # window not full, or nothing finite found yet: keep searching
        change = best[g - w] - best[g]   # inf if generation g - w had nothing finite
        return change / w <= self.function_tolerance * abs(best[g])

    def reason(self, generation, evaluations, best):
        """None, or why the run stops after `generation` (`best`: bests of generations 0..)."""
        if best and best[-1] < self.fitness_limit:
            return 'fitness_limit'
        if self.max_evaluations and evaluations >= self.max_evaluations:
            return 'max_evaluations'
        if generation >= self.max_generations:
            return 'max_generations'
        if self.stalled(best):
            return 'stall'
        return None


@dataclass(frozen=True)
class BudgetTermination:
    """When a multi-objective run stops: on its budget only.

    A front has no single best value to stall on or to compare with a fitness limit, so of
    the tests above only 'max_evaluations' (checked first) and 'max_generations' apply.
    """

    max_generations: int = 100
    max_evaluations: int = 0  # 0: no cap

    def __post_init__(self):
        for name in ('max_generations', 'max_evaluations'):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 0):
                raise ValueError(f'{name} must be an integer >= 0, got {v!r}')

    def remaining(self, evaluations):
        """How many more evaluations the cap allows (None: no cap)."""
        if self.max_evaluations == 0:
            return None
        return max(0, self.max_evaluations - evaluations)

    def reason(self, generation, evaluations):
        if self.max_evaluations and evaluations >= self.max_evaluations:
            return 'max_evaluations'
        if generation >= self.max_generations:
            return 'max_generations'
        return None
