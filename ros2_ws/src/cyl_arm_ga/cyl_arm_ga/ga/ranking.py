"""Pareto ranking for NSGA-II: constrained domination, fronts, crowding, hypervolume.

Objectives F, shape (n, m), are minimised; `violation` (n,) >= 0 is how far an individual
is from feasible (0: feasible). Constrained domination (Deb 2000, as pymoo and MATLAB's
`gamultiobj` use it): i dominates j when

- i is feasible and j is not, or
- both are infeasible and i violates less (objectives are not compared), or
- both are feasible and F_i <= F_j in every objective and < in at least one.

So every feasible individual dominates every infeasible one, whatever their objectives.
NaN objectives count as +inf. Everything here is a pure function of its arrays.
"""

import numpy as np


def _clean(F):
    F = np.asarray(F, dtype=float)
    return np.where(np.isnan(F), np.inf, F)


def dominance_matrix(F, violation=None):
    """D (n, n) bool: D[i, j] is True when individual i dominates individual j."""
    F = _clean(F)
    n = F.shape[0]
    cv = np.zeros(n) if violation is None else np.asarray(violation, dtype=float)
    feasible = cv <= 0.0
    le = np.all(F[:, None, :] <= F[None, :, :], axis=2)
    lt = np.any(F[:, None, :] < F[None, :, :], axis=2)
    pareto = le & lt & feasible[:, None] & feasible[None, :]
    feasibility = feasible[:, None] & ~feasible[None, :]
    both_infeasible = ~feasible[:, None] & ~feasible[None, :]
    less_violation = both_infeasible & (cv[:, None] < cv[None, :])
    return pareto | feasibility | less_violation


def non_dominated_fronts(F, violation=None):
    """Fast non-dominated sort: a list of index arrays, front 0 (non-dominated) first.

    Indices within a front are in increasing order; every index is in exactly one front.
    """
    dominates = dominance_matrix(F, violation)
    dominated_by = dominates.sum(axis=0)          # how many dominate each individual
    fronts = []
    current = np.flatnonzero(dominated_by == 0)
    while current.size:
        fronts.append(current)
        dominated_by = dominated_by - dominates[current].sum(axis=0)
        dominated_by[current] = -1                # placed: never again
        current = np.flatnonzero(dominated_by == 0)
    return fronts


def ranks(F, violation=None):
    """Front number of every individual (0: non-dominated)."""
    rank = np.empty(np.asarray(F).shape[0], dtype=np.int64)
    for k, front in enumerate(non_dominated_fronts(F, violation)):
        rank[front] = k
    return rank


def crowding_distance(F):
    """NSGA-II crowding distance of the points F (k, m) of one front.

    Per objective the points are sorted; the two extremes get +inf, each other point the
    gap between its neighbours divided by the objective's range. Objectives whose values are
    all equal (or not all finite) add nothing. Fronts of one or two points: all +inf.
    """
    F = _clean(F)
    k, m = F.shape
    distance = np.zeros(k)
    if k <= 2:
        return np.full(k, np.inf)
    for j in range(m):
        order = np.argsort(F[:, j], kind='stable')
        values = F[order, j]
        span = values[-1] - values[0]
        distance[order[[0, -1]]] = np.inf
        if not np.isfinite(span) or span <= 0.0:
            continue
        distance[order[1:-1]] += (values[2:] - values[:-2]) / span
    return distance


def rank_and_crowding(F, violation=None, crowding_space=None):
    """(rank, crowding) of every individual. Crowding is computed within each feasible front,
    on `crowding_space` (an array like F, e.g. log10 F) if given; infeasible fronts get 0
    (they are ordered by violation only)."""
    F = _clean(F)
    space = F if crowding_space is None else _clean(crowding_space)
    n = F.shape[0]
    cv = np.zeros(n) if violation is None else np.asarray(violation, dtype=float)
    rank = np.empty(n, dtype=np.int64)
    crowding = np.zeros(n)
    for k, front in enumerate(non_dominated_fronts(F, cv)):
        rank[front] = k
        if np.all(cv[front] <= 0.0):
            crowding[front] = crowding_distance(space[front])
    return rank, crowding


def survivors(F, violation, size, crowding_space=None):
    """NSGA-II environmental selection: indices of the `size` individuals kept, best first
    (by rank, then by crowding distance descending; ties by index)."""
    rank, crowding = rank_and_crowding(F, violation, crowding_space)
    order = np.lexsort((np.arange(rank.size), -crowding, rank))
    return order[:size], rank, crowding


def crowded_tournament(rank, crowding, n, rng, size=2):
    """Indices of the winners of `n` tournaments: lower rank wins, then larger crowding,
    then the lower index."""
    key = np.lexsort((np.arange(rank.size), -crowding, rank))
    position = np.empty(rank.size, dtype=np.int64)
    position[key] = np.arange(rank.size)
    contenders = rng.integers(0, rank.size, size=(n, size))
    return contenders[np.arange(n), np.argmin(position[contenders], axis=1)]


def hypervolume_2d(F, reference):
    """Area dominated by the points F (k, 2) and bounded by `reference` (both minimised).
    Points that do not strictly dominate the reference add nothing."""
    F = _clean(np.atleast_2d(F))
    reference = np.asarray(reference, dtype=float)
    inside = np.all(F < reference, axis=1)
    points = F[inside]
    if points.size == 0:
        return 0.0
    points = points[np.lexsort((points[:, 1], points[:, 0]))]
    area, ceiling = 0.0, reference[1]
    for f1, f2 in points:
        if f2 < ceiling:
            area += (reference[0] - f1) * (ceiling - f2)
            ceiling = f2
    return float(area)
