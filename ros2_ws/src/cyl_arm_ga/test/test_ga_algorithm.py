"""The GA's ask()/tell() loop (cyl_arm_ga.ga.algorithm): MATLAB's generation scheme, elitism,
determinism by seed, checkpoints that resume bit for bit, and penalty/NaN fitness."""

import json
import subprocess
import sys

import numpy as np
import pytest

from cyl_arm_ga.ga import GA
from cyl_arm_ga.ga import GAOptions
from cyl_arm_ga.ga import JOINT_GROUPS
from cyl_arm_ga.ga import minimize


def log_sphere(X):
    """Minimum 0 at x = 0.01 in every gene (log-spaced bounds [1e-4, 100])."""
    return np.sum((np.log10(X) + 2.0) ** 2, axis=1)


def run(ga, problem, stop_after=None):
    """Run `ga` to its end, or for `stop_after` generations; returns every batch asked."""
    batches = []
    while not ga.done and (stop_after is None or ga.generation < stop_after):
        X = ga.ask()
        batches.append(X)
        ga.tell(problem(X))
    return batches


def test_paper_defaults():
    o = GAOptions()
    assert (o.n_genes, o.population_size, o.max_generations) == (9, 20, 1000)
    assert (o.crossover_fraction, o.elites, o.fitness_limit) == (0.8, 1, 1e-3)
    assert (o.stall_generations, o.function_tolerance, o.max_evaluations) == (50, 1e-6, 0)
    lower, upper = o.bounds()
    assert np.all(lower == 1e-4) and np.all(upper == 100.0)
    # MATLAB: of the 19 non-elite children, round(0.8 * 19) = 15 by crossover, 4 by mutation.
    assert o.crossover_children == 15
    assert GAOptions(population_size=50).elites == 3   # ceil(0.05 * 50)
    # The genes of a joint, (a_i, b_i, lambda_i), are linked for the scattered crossover.
    assert o.groups == JOINT_GROUPS == ((0, 1, 6), (2, 3, 7), (4, 5, 8))
    assert GAOptions(n_genes=3).groups == ()
    assert GAOptions(crossover='blend').crossover == ('blend',)


@pytest.mark.parametrize('settings, match', [
    ({'population_size': 1}, 'population_size'),
    ({'elite_count': 20}, 'elite_count'),
    ({'crossover_fraction': 1.5}, 'crossover_fraction'),
    ({'lower': 0.0}, 'lower bounds > 0'),
    ({'lower': 10.0, 'upper': 1.0}, 'lower bound'),
    ({'max_evaluations': -1}, 'max_evaluations'),
    ({'stall_generations': 0}, 'stall_generations'),
    ({'fitness_limit': float('nan')}, 'fitness_limit'),
    ({'fitness_limit': float('inf')}, 'fitness_limit must be a number or -inf'),
    ({'crossover': 'uniform'}, 'crossover'),
    ({'crossover': ()}, 'crossover'),
    ({'reset_rate': 2.0}, 'reset_rate'),
    ({'ratio_step': (0.5, 0.1)}, 'ratio_step'),
    ({'gene_groups': ((0, 9),)}, 'gene_groups'),
    ({'seed': 1.5}, 'seed'),
])
def test_invalid_settings_are_refused_with_the_setting_named(settings, match):
    with pytest.raises(ValueError, match=match):
        GAOptions(**settings)


def test_generation_scheme_and_evaluation_count():
    ga = GA(seed=0, max_generations=5, fitness_limit=-np.inf)
    sizes = [len(X) for X in run(ga, log_sphere)]
    # 20 for generation 0, then 19 children per generation: the elite is not re-evaluated.
    assert sizes == [20] + [19] * 5
    assert ga.evaluations == 20 + 5 * 19 and ga.generation == 5
    assert ga.stop_reason == 'max_generations' and ga.done
    assert [h['generation'] for h in ga.history] == list(range(6))
    assert [h['evaluations'] for h in ga.history] == [20 + g * 19 for g in range(6)]
    with pytest.raises(RuntimeError, match='over'):
        ga.ask()


def test_batches_are_inside_the_bounds():
    lower = np.array([1e-4, 1e-2, 0.5])
    upper = np.array([100.0, 30.0, 2.0])
    ga = GA(seed=3, n_genes=3, lower=tuple(lower), upper=tuple(upper), max_generations=30,
            fitness_limit=-np.inf, mutation_scale=1.0)
    # An objective that pushes hard against the bounds.
    for X in run(ga, lambda X: -np.sum(np.abs(np.log10(X)), axis=1)):
        assert np.all(X >= lower) and np.all(X <= upper)


def test_elitism_never_loses_the_best():
    ga = GA(seed=1, max_generations=60, fitness_limit=-np.inf)
    rng = np.random.default_rng(5)
    # A rugged objective with penalties: the best must still never get worse.
    def rugged(X):
        f = log_sphere(X) + np.sin(40 * np.log10(X)).sum(axis=1)
        return np.where(rng.random(len(X)) < 0.2, 1e6, f)
    run(ga, rugged)
    best = [h['best'] for h in ga.history]
    assert np.all(np.diff(best) <= 0.0)
    assert best[-1] < best[0]
    x, f = ga.population
    assert f[0] == ga.best_f == best[-1]
    assert np.array_equal(x[0], ga.best_x)


def test_ask_is_idempotent_until_told_and_tell_checks_the_batch():
    ga = GA(seed=2)
    with pytest.raises(RuntimeError, match='ask'):
        ga.tell(np.zeros(20))
    X = ga.ask()
    assert np.array_equal(ga.ask(), X)
    with pytest.raises(ValueError, match='20'):
        ga.tell(np.zeros(19))
    ga.tell(log_sphere(X))
    assert not np.array_equal(ga.ask(), X[:19])


def test_same_seed_same_run_bit_for_bit_and_different_seeds_differ():
    def path(seed):
        ga = GA(seed=seed, max_generations=40, fitness_limit=-np.inf)
        return np.concatenate(run(ga, log_sphere)), ga

    a, ga_a = path(7)
    b, ga_b = path(7)
    c, ga_c = path(8)
    assert np.array_equal(a, b)
    assert ga_a.best_f == ga_b.best_f and ga_a.history == ga_b.history
    assert not np.array_equal(a[:20], c[:20])
    assert ga_a.best_f != ga_c.best_f


@pytest.mark.parametrize('stop_after', [0, 1, 17, 38])
@pytest.mark.parametrize('settings', [
    {},
    {'crossover': 'heuristic', 'gene_groups': (), 'max_evaluations': 783},
])
def test_checkpoint_after_any_tell_resumes_bit_identically(stop_after, settings):
    """A run restored from state_dict() (through JSON) ends exactly as the uninterrupted one."""
    def problem(X):  # with penalties and NaN, so the checkpoint holds non-finite fitness
        f = log_sphere(X)
        f[::5] = 1e6
        f[1::7] = np.nan
        return f

    full = GA(seed=11, max_generations=40, fitness_limit=-np.inf, **settings)
    full_batches = run(full, problem)

    first = GA(seed=11, max_generations=40, fitness_limit=-np.inf, **settings)
    batches = run(first, problem, stop_after=stop_after)
    text = json.dumps(first.state_dict(), allow_nan=False)  # strict JSON
    resumed = GA.from_state_dict(json.loads(text))
    batches += run(resumed, problem)

    assert len(batches) == len(full_batches)
    assert all(np.array_equal(a, b) for a, b in zip(batches, full_batches))
    assert resumed.best_f == full.best_f and np.array_equal(resumed.best_x, full.best_x)
    assert resumed.history == full.history
    assert (resumed.stop_reason, resumed.generation, resumed.evaluations) == (
        full.stop_reason, full.generation, full.evaluations)


def test_non_finite_options_come_back_from_strict_json():
    options = GAOptions(seed=2, fitness_limit=-np.inf, function_tolerance=np.inf)
    text = json.dumps(GA(options).state_dict(), allow_nan=False)
    assert '"fitness_limit": null' in text
    assert GA.from_state_dict(json.loads(text)).options == options


def test_checkpoint_between_ask_and_tell_returns_the_same_batch():
    ga = GA(seed=4)
    run(ga, log_sphere, stop_after=3)
    X = ga.ask()
    restored = GA.from_state_dict(json.loads(json.dumps(ga.state_dict())))
    assert np.array_equal(restored.ask(), X)
    ga.tell(log_sphere(X))
    restored.tell(log_sphere(X))
    assert np.array_equal(ga.ask(), restored.ask())


def test_nan_inf_and_penalty_fitness_count_as_worst():
    ga = GA(seed=6, max_generations=30, fitness_limit=-np.inf)
    bad = {0: np.nan, 1: np.inf, 2: -np.inf, 3: 1e6}

    def problem(X):
        f = log_sphere(X)
        for i, v in bad.items():
            f[i] = v
        return f

    run(ga, problem)
    assert np.isfinite(ga.best_f) and ga.best_f < 1e6
    x, f = ga.population
    assert np.all(np.isnan(f) == False)  # noqa: E712 (stored as +inf)
    assert np.isinf(f[-1]) and f[-1] > 0
    for h in ga.history:
        assert np.isfinite(h['mean']) and h['worst'] == np.inf


def test_all_individuals_diverged_is_not_an_error():
    ga = GA(seed=0, max_generations=3, fitness_limit=-np.inf)
    run(ga, lambda X: np.full(len(X), np.nan))
    assert ga.best_f == np.inf and ga.stop_reason == 'max_generations'
    json.dumps(ga.state_dict(), allow_nan=False)


def test_initial_population_seeds_generation_zero():
    x0 = np.array([[2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532]])
    ga = GA(seed=0, initial_population=x0)
    X = ga.ask()
    assert np.allclose(X[0], x0[0], rtol=1e-14) and X.shape == (20, 9)
    with pytest.raises(ValueError, match='initial_population'):
        GA(initial_population=np.zeros((2, 3)))


def test_minimize_returns_a_result_object():
    r = minimize(log_sphere, seed=0, fitness_limit=1e-4)
    assert r.success and r.stop_reason == 'fitness_limit' and r.f < 1e-4
    assert 'fitness_limit' in r.message
    assert np.allclose(r.x, 0.01, rtol=0.05)
    assert r.generations == r.history[-1]['generation']
    assert r.evaluations == 20 + 19 * r.generations
    r = minimize(log_sphere, seed=0, max_generations=2, fitness_limit=-np.inf)
    assert not r.success and r.stop_reason == 'max_generations'
    calls = []
    minimize(log_sphere, seed=0, max_generations=3,
             callback=lambda ga: calls.append(ga.generation))
    assert calls == [0, 1, 2, 3]


def test_the_core_imports_numpy_only():
    """No rclpy, messages, scipy or plotting behind `import cyl_arm_ga.ga` (STYLE.md)."""
    program = ('import sys, cyl_arm_ga.ga; print(sorted({m.split(".")[0] for m in sys.modules} '
               '& {"rclpy", "std_msgs", "sensor_msgs", "matplotlib", "scipy", "numba"}))')
    out = subprocess.run([sys.executable, '-c', program], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '[]'
