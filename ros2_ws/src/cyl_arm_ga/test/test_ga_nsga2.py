"""NSGA-II (cyl_arm_ga.ga.nsga2, ranking): sorting and crowding identities, constrained
domination, known fronts of analytic problems, determinism and checkpoints."""

import json

import numpy as np
import pytest

from cyl_arm_ga.ga import minimize_pareto
from cyl_arm_ga.ga import NSGA2
from cyl_arm_ga.ga import NSGA2Options
from cyl_arm_ga.ga.ranking import crowding_distance
from cyl_arm_ga.ga.ranking import dominance_matrix
from cyl_arm_ga.ga.ranking import hypervolume_2d
from cyl_arm_ga.ga.ranking import non_dominated_fronts
from cyl_arm_ga.ga.ranking import ranks


def zdt1(X):
    """ZDT1 on [0, 1]^n: front f2 = 1 - sqrt(f1) where x_2..x_n = 0."""
    f1 = X[:, 0]
    g = 1.0 + 9.0 * np.mean(X[:, 1:], axis=1)
    return np.column_stack([f1, g * (1.0 - np.sqrt(f1 / g))]), None


def log_convex(X):
    """Two objectives of z = log10 x: (z0 - 1)^2 + rest, (z0 + 1)^2 + rest, rest = sum of
    (z_i)^2 for i >= 1. Front: z_i = 0 for i >= 1, z0 in [-1, 1], i.e. f2 = (sqrt(f1) - 2)^2.
    Infeasible (violation = z0 - 1.5) where z0 > 1.5."""
    z = np.log10(X)
    rest = np.sum(z[:, 1:] ** 2, axis=1)
    F = np.column_stack([(z[:, 0] - 1.0) ** 2 + rest, (z[:, 0] + 1.0) ** 2 + rest])
    return F, np.maximum(z[:, 0] - 1.5, 0.0)


def brute_force_ranks(F, cv):
    """Front numbers by the definition: peel off the non-dominated, one pair at a time."""
    n = len(F)

    def dominates(i, j):
        fi, fj = cv[i] <= 0, cv[j] <= 0
        if fi and not fj:
            return True
        if not fi and not fj:
            return cv[i] < cv[j]
        if not fi:
            return False
        return all(F[i] <= F[j]) and any(F[i] < F[j])

    rank, left, k = [None] * n, set(range(n)), 0
    while left:
        front = {i for i in left if not any(dominates(j, i) for j in left if j != i)}
        for i in front:
            rank[i] = k
        left -= front
        k += 1
    return np.array(rank)


def test_fast_sort_agrees_with_the_definition_on_random_sets():
    rng = np.random.default_rng(3)
    for _ in range(20):
        F = rng.integers(0, 5, size=(30, 2)).astype(float)   # many ties and duplicates
        cv = np.where(rng.random(30) < 0.3, rng.integers(1, 3, size=30), 0.0)
        assert np.array_equal(ranks(F, cv), brute_force_ranks(F, cv))
        fronts = non_dominated_fronts(F, cv)
        assert sorted(np.concatenate(fronts).tolist()) == list(range(30))


def test_no_member_of_a_front_dominates_another_and_each_is_dominated_by_the_previous():
    F = np.random.default_rng(4).random((50, 3))
    D = dominance_matrix(F)
    fronts = non_dominated_fronts(F)
    for k, front in enumerate(fronts):
        assert not D[np.ix_(front, front)].any()
        if k:
            assert D[np.ix_(fronts[k - 1], front)].any(axis=0).all()


def test_a_diverged_individual_is_dominated_by_every_feasible_one_whatever_its_objectives():
    F = np.array([[0.0, 0.0], [100.0, 0.5], [5.0, 1.0]])
    cv = np.array([1.0, 0.0, 0.0])          # the first has the best objectives, but diverged
    D = dominance_matrix(F, cv)
    assert D[1, 0] and D[2, 0] and not D[0, 1] and not D[0, 2]
    assert ranks(F, cv).tolist() == [1, 0, 0]
    # Among infeasible ones, less violation dominates (diverged on fewer plants).
    assert ranks(F, np.array([2.0, 1.0, 3.0])).tolist() == [1, 0, 2]


def test_crowding_distance_identities():
    # Extremes are infinite; an interior point gets the sum of its normalised gaps.
    F = np.array([[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0]])
    d = crowding_distance(F)
    assert np.isinf(d[0]) and np.isinf(d[3])
    assert d[1] == pytest.approx((3.0 - 0.0) / 4 + (4.0 - 1.0) / 4)
    assert d[2] == pytest.approx((4.0 - 1.0) / 4 + (2.0 - 0.0) / 4)
    # Evenly spaced points on a line: all interior distances equal.
    line = np.column_stack([np.arange(6.0), 5.0 - np.arange(6.0)])
    assert np.allclose(crowding_distance(line)[1:-1], 0.8)
    # Invariant under scaling an objective; one or two points are all boundary.
    assert np.allclose(crowding_distance(F * [10.0, 0.1])[1:-1], d[1:-1])
    assert np.isinf(crowding_distance(F[:2])).all()


def test_hypervolume_of_known_sets():
    assert hypervolume_2d([[0.0, 0.0]], [1.0, 1.0]) == 1.0
    assert hypervolume_2d([[0.0, 0.5], [0.5, 0.0]], [1.0, 1.0]) == 0.75
    # Dominated and outside points add nothing; order does not matter.
    assert hypervolume_2d([[0.5, 0.0], [0.6, 0.6], [2.0, 0.0], [0.0, 0.5]], [1, 1]) == 0.75


def test_zdt1_front_is_found():
    result = minimize_pareto(zdt1, n_genes=10, lower=0.0, upper=1.0, encoding='linear',
                             population_size=40, max_generations=150, seed=0)
    f1, f2 = result.f.T
    assert result.success and result.f.shape[0] == 40
    assert np.max(f2 - (1.0 - np.sqrt(f1))) < 0.05            # on the true front
    assert f1.min() < 0.02 and f1.max() > 0.95                # and spread along all of it
    # Hypervolume against (1, 1); the true front's is 2/3.
    assert hypervolume_2d(result.f, [1.0, 1.0]) > 0.6


def test_log_space_convex_front_with_a_constraint():
    result = minimize_pareto(log_convex, n_genes=4, lower=1e-4, upper=1e4,
                             population_size=40, max_generations=80, seed=1, crowding='log')
    z = np.log10(result.x)
    assert np.all(result.violation == 0.0)
    assert np.all(np.abs(z[:, 1:]) < 0.1)
    assert z[:, 0].min() < -0.9 and z[:, 0].max() > 0.9 and z[:, 0].max() <= 1.0 + 1e-9
    f1, f2 = result.f.T
    assert np.max(np.abs(f2 - (np.sqrt(f1) - 2.0) ** 2)) < 0.05


def run(moga, problem, stop_after=None):
    batches = []
    while not moga.done and (stop_after is None or moga.generation < stop_after):
        X = moga.ask()
        batches.append(X)
        moga.tell(*problem(X))
    return batches


def test_same_seed_same_run_and_different_seeds_differ():
    a, b, c = (NSGA2(n_genes=4, max_generations=10, seed=s) for s in (5, 5, 6))
    runs = [run(m, log_convex) for m in (a, b, c)]
    assert all(np.array_equal(x, y) for x, y in zip(runs[0], runs[1]))
    assert not np.array_equal(runs[0][1], runs[2][1])
    assert np.array_equal(a.front()[1], b.front()[1])


@pytest.mark.parametrize('stop_after', [0, 3])
def test_checkpoint_through_json_resumes_bit_identically(stop_after):
    settings = dict(n_genes=4, max_generations=8, max_evaluations=300, seed=2)
    whole = NSGA2(**settings)
    whole_batches = run(whole, log_convex)
    first = NSGA2(**settings)
    batches = run(first, log_convex, stop_after=stop_after)
    resumed = NSGA2.from_state_dict(json.loads(json.dumps(first.state_dict())))
    batches += run(resumed, log_convex)
    assert len(batches) == len(whole_batches)
    assert all(np.array_equal(x, y) for x, y in zip(batches, whole_batches))
    assert resumed.history == whole.history and resumed.stop_reason == whole.stop_reason
    for mine, theirs in zip(resumed.front(), whole.front()):
        assert np.array_equal(mine, theirs)


def test_checkpoint_between_ask_and_tell_returns_the_same_batch():
    moga = NSGA2(n_genes=4, seed=3)
    run(moga, log_convex, stop_after=1)
    asked = moga.ask()
    restored = NSGA2.from_state_dict(json.loads(json.dumps(moga.state_dict())))
    assert np.array_equal(restored.ask(), asked)


def test_budget_and_bounds():
    moga = NSGA2(n_genes=3, population_size=10, max_evaluations=45, seed=0)
    batches = run(moga, log_convex)
    assert [len(b) for b in batches] == [10, 10, 10, 10, 5]
    assert moga.evaluations == 45 and moga.stop_reason == 'max_evaluations'
    assert all(np.all((b >= 1e-4) & (b <= 100.0)) for b in batches)


def test_tell_checks_shapes_and_nan_counts_as_worst():
    moga = NSGA2(n_genes=3, population_size=4, seed=0)
    X = moga.ask()
    with pytest.raises(ValueError, match='shape'):
        moga.tell(np.zeros(4))
    F = np.array([[np.nan, 2.0], [1.0, 1.0], [2.0, 2.0], [3.0, 0.5]])
    moga.tell(F, np.array([0.0, 0.0, np.nan, 0.0]))
    assert X.shape == (4, 3)
    _, front_f, front_cv = moga.front()
    assert front_f.tolist() == [[1.0, 1.0], [3.0, 0.5]] and np.all(front_cv == 0)


@pytest.mark.parametrize('settings, match', [
    ({'population_size': 2}, 'population_size'),
    ({'crowding': 'cubic'}, 'crowding'),
    ({'max_generations': -1}, 'max_generations'),
    ({'lower': 0.0}, 'lower bounds > 0'),
])
def test_invalid_settings_are_refused_with_the_setting_named(settings, match):
    with pytest.raises(ValueError, match=match):
        NSGA2Options(**settings)
