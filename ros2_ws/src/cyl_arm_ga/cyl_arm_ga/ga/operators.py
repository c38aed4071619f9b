"""Genetic operators: pure functions of arrays, every child clamped to the box bounds.

All operators work on *encoded* genes Z, shape (n, n_genes), inside the box [lower, upper]
of the encoding (`LogEncoding`: z = log10 x). The caller passes the run's one
`numpy.random.Generator`; nothing here keeps state, and inputs are never modified.

Encoding
    `LogEncoding` maps a gene x in [lo, hi] (lo > 0) to z = log10(x). The controller gains
    span orders of magnitude (SPEC 5: c2 = 0.0008 in a 0-100 range): equal steps in z are
    equal *relative* steps in x, and a uniform initial population in z samples every decade
    alike. A ratio of two genes x_a/x_b is the difference z_a - z_b, so blending and Gaussian
    steps in z move the ratios the sliding-mode objective depends on smoothly.

Selection (indices into the population; fitness is minimised)
    `tournament_selection`: the best of `size` individuals drawn with replacement. It uses
    ranks only, so a penalty of 1e6 or an infinite fitness is just "worst".

Crossover (two parent arrays -> one child per row)
    `blend_crossover` (BLX-alpha): each gene uniform in the parents' interval widened by alpha
    times its length on both sides. Steps scale with the parents' distance: it explores
    while the population is spread and refines as it converges.
    `heuristic_crossover` (MATLAB's crossoverheuristic): a point on the line from the worse
    parent through the better one, up to past it. It follows valleys that are not aligned
    with the axes (ridges of constant ratio in log space).
    `scattered_crossover` (MATLAB's crossoverscattered, by groups): each group of linked genes
    is taken whole from one parent. For an objective that sums one term per joint, it
    combines the parents' best joints without disturbing a joint's own ratios.

Mutation
    `gaussian_mutation`: z + sigma N(0, 1) gene by gene (sigma adapted by the algorithm).
    `uniform_reset`: redraws a gene uniformly in its range with a small probability (MATLAB's
    mutationuniform): the long jumps that let a run leave a basin a small step cannot.
    `ratio_move`: moves several genes of one group by a common factor, keeping their ratios.
    The SMC objective has ridges of constant a_i/b_i, lambda_i/b_i or lambda_i/a_i per joint
    (local optima lie in bands along them); this slides along a ridge in one step where
    independent Gaussian steps would have to fall off it.

Children
    `children`: one generation's crossover children (each pair by one of the run's
    crossovers, drawn at random) and mutation children, in the order the GA and NSGA-II
    draw them.
"""

import numpy as np


class LogEncoding:
    """Genes x in [lower, upper] (all > 0) searched as z = log10(x)."""

    def __init__(self, lower, upper):
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if lower.shape != upper.shape or lower.ndim != 1:
            raise ValueError('lower and upper must be 1-D arrays of the same length')
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError('bounds must be finite')
        if np.any(lower <= 0.0):
            raise ValueError('log encoding needs lower bounds > 0')
        if np.any(upper < lower):
            raise ValueError('every upper bound must be >= its lower bound')
        self.lower, self.upper = lower, upper
        self.z_lower, self.z_upper = np.log10(lower), np.log10(upper)

    def encode(self, x):
        return clamp(np.log10(np.asarray(x, dtype=float)), self.z_lower, self.z_upper)

    def decode(self, z):
        # A gene clamped onto a bound decodes to that bound exactly (10**log10(30) != 30).
        z = np.asarray(z, dtype=float)
        x = np.clip(10.0 ** z, self.lower, self.upper)
        x = np.where(z <= self.z_lower, self.lower, x)
        return np.where(z >= self.z_upper, self.upper, x)


class LinearEncoding:
    """Genes searched as they are (z = x) within finite bounds."""

    def __init__(self, lower, upper):
        self.lower = self.z_lower = np.asarray(lower, dtype=float)
        self.upper = self.z_upper = np.asarray(upper, dtype=float)

    def encode(self, x):
        return clamp(np.asarray(x, dtype=float), self.z_lower, self.z_upper)

    def decode(self, z):
        return np.array(z, dtype=float)


def clamp(z, lower, upper):
    """Project every row of `z` onto the box [lower, upper]."""
    return np.minimum(np.maximum(z, lower), upper)


def uniform_population(n, lower, upper, rng):
    """`n` individuals uniform in the box (log-uniform in x under `LogEncoding`)."""
    return lower + rng.random((n, lower.size)) * (upper - lower)


def tournament_selection(f, n, rng, size=2):
    """Indices of the winners of `n` tournaments of `size` (lowest f wins; ties: lower index)."""
    rank = np.empty(f.size, dtype=np.int64)
    rank[np.argsort(f, kind='stable')] = np.arange(f.size)
    contenders = rng.integers(0, f.size, size=(n, size))
    return contenders[np.arange(n), np.argmin(rank[contenders], axis=1)]


def blend_crossover(z1, z2, lower, upper, rng, alpha=0.5):
    """BLX-alpha: each gene uniform in [min - alpha d, max + alpha d], d = |z1 - z2|."""
    lo = np.minimum(z1, z2)
    d = np.abs(z1 - z2)
    u = rng.random(z1.shape)
    return clamp(lo - alpha * d + u * (1.0 + 2.0 * alpha) * d, lower, upper)


def heuristic_crossover(better, worse, lower, upper, rng, ratio=1.2):
    """worse + r (better - worse), r uniform in [0, 2 ratio] per child: mean `ratio`.

    (MATLAB uses r = ratio for every child; drawing r keeps repeated pairs from making clones.)
    """
    r = 2.0 * ratio * rng.random((better.shape[0], 1))
    return clamp(worse + r * (better - worse), lower, upper)


def scattered_crossover(z1, z2, groups, rng):
    """Each gene group (a tuple of indices) whole from z1 or z2, with equal chance; genes in
    no group are picked one by one. With groups=() this is MATLAB's crossoverscattered."""
    take = rng.random(z1.shape) < 0.5
    for group in groups:
        take[:, list(group)] = take[:, [group[0]]]
    return np.where(take, z1, z2)


def gaussian_mutation(z, sigma, lower, upper, rng):
    """z + sigma N(0, 1), gene by gene; sigma a scalar or one value per gene."""
    return clamp(z + sigma * rng.standard_normal(z.shape), lower, upper)


def uniform_reset(z, rate, lower, upper, rng):
    """Each gene redrawn uniformly in [lower, upper] with probability `rate`."""
    reset = rng.random(z.shape) < rate
    return np.where(reset, uniform_population(z.shape[0], lower, upper, rng), z)


def ratio_move(z, groups, lower, upper, rng, smallest=0.01, largest=1.0):
    """Per child, shift two or more genes of one random group by one common step.

    Under `LogEncoding` a common shift multiplies those genes by one factor and keeps their
    ratios. For a joint's (a, b, lambda): moving (a, lambda) keeps lambda/a, (b, lambda) keeps
    lambda/b, (a, b) keeps a/b, all three keeps the control law. The step is Gaussian with a
    scale log-uniform in [smallest, largest] (encoded units): mostly fine, sometimes long.
    """
    z = z.copy()
    for row in range(z.shape[0]):
        group = np.asarray(groups[rng.integers(len(groups))])
        if group.size < 2:
            continue
        genes = rng.choice(group, size=rng.integers(2, group.size + 1), replace=False)
        scale = 10.0 ** rng.uniform(np.log10(smallest), np.log10(largest))
        z[row, genes] += scale * rng.standard_normal()
    return clamp(z, lower, upper)


def children(better, worse, mutated, sigma, lower, upper, rng, options):
    """The crossover children of the pairs (better, worse), each made by one of
    options.crossover drawn at random, then the mutation children of `mutated`: Gaussian
    steps of sigma·(upper − lower), uniform resets at options.reset_rate and, with
    options.ratio_moves, ratio moves within options.groups."""
    o = options
    kind = rng.integers(0, len(o.crossover), size=(better.shape[0], 1))
    kids_x = np.empty_like(better)
    for k, name in enumerate(o.crossover):
        if name == 'blend':
            kids = blend_crossover(better, worse, lower, upper, rng, o.blend_alpha)
        elif name == 'heuristic':
            kids = heuristic_crossover(better, worse, lower, upper, rng, o.heuristic_ratio)
        else:
            kids = scattered_crossover(better, worse, o.groups, rng)
        kids_x = np.where(kind == k, kids, kids_x)
    kids_m = gaussian_mutation(mutated, sigma * (upper - lower), lower, upper, rng)
    if o.reset_rate > 0.0:
        kids_m = uniform_reset(kids_m, o.reset_rate, lower, upper, rng)
    if o.ratio_moves and o.groups:
        kids_m = ratio_move(kids_m, o.groups, lower, upper, rng, *o.ratio_step)
    return np.concatenate([kids_x, kids_m])
