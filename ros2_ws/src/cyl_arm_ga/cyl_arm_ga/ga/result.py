"""What an algorithm returns when it ends, for the GA and NSGA-II alike (pymoo's Result).

`x` and `f` are the GA's best gene vector (n_genes,) and fitness, or NSGA-II's final front
(k, n_genes) and objectives (k, m) with its `violation` (k,), best first by the first
objective. success says whether the run reached what it searched for (the GA: converged to
a finite fitness, by the fitness limit or a stall; NSGA-II: a feasible front), message says
why it stopped in words.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class Result:
    success: bool
    message: str
    stop_reason: str
    x: np.ndarray
    f: float | np.ndarray
    generations: int
    evaluations: int
    history: list
    violation: np.ndarray | None = None   # NSGA-II's: of each front point
