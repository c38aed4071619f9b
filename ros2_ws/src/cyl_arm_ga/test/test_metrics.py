"""Episode metrics equal the formulas of SPEC 3, on arrays small enough to do by hand."""

import numpy as np
import pytest

from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.metrics import episode_metrics
from cyl_arm_ga.episodes.metrics import fitness_of
from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.metrics import relative_difference


# Four samples at Δ = 0.5 s (T = 2 s); every value is exact in binary, so the expected figures
# below (worked out by hand) are met exactly.
T_K = np.array([0.0, 0.5, 1.0, 1.5])
E = np.array([[1.0, -2.0, 0.0],
              [0.5, 0.0, -1.0],
              [-1.0, 1.0, 2.0],
              [0.0, 0.0, -0.5]])
TAU = np.array([[0.0, 10.0, -5.0],
                [2.0, 10.0, -5.0],
                [-1.0, 12.0, 0.0],
                [-1.0, 9.0, 3.0]])
BY_HAND = {
    # Δ·Σ_k e_i²:   0.5·(1 + 0.25 + 1 + 0), 0.5·(4 + 0 + 1 + 0), 0.5·(0 + 1 + 4 + 0.25)
    'ise': [1.125, 2.5, 2.625],
    # Δ·Σ_k |e_i|:  0.5·2.5, 0.5·3, 0.5·3.5
    'iae': [1.25, 1.5, 1.75],
    # Δ·Σ_k t_k·|e_i|: 0.5·(0.25 + 1), 0.5·1, 0.5·(0.5 + 2 + 0.75)
    'itae': [0.625, 0.5, 1.625],
    # max over t_k >= 0.5 s of |e_i|
    'e_max': [1.0, 1.0, 2.0],
    # (1/T)·Σ_{k>=1} |τ_i(t_k) − τ_i(t_{k−1})|: (2 + 3 + 0)/2, (0 + 2 + 3)/2, (0 + 5 + 3)/2
    'chattering': [2.5, 2.5, 4.0],
    # max_k |τ_i|
    'tau_peak': [2.0, 12.0, 5.0],
}


def test_metrics_of_a_hand_made_episode():
    metrics = episode_metrics(T_K, E, TAU, dt=0.5, duration=2.0, t_from=0.5)
    for name, per_joint in BY_HAND.items():
        assert metrics[name + '_per_joint'] == per_joint, name
    assert metrics['ise'] == 6.25
    assert metrics['iae'] == 4.5
    assert metrics['itae'] == 2.75
    assert metrics['e_max'] == 2.0  # the largest joint's
    assert metrics['chattering'] == 9.0
    assert metrics['tau_peak'] == 12.0
    assert metrics['normalized_ise'] == 6.25 / 2.0
    assert set(METRICS) <= set(metrics)
    assert all(isinstance(v, float) for k, v in metrics.items() if not k.endswith('joint'))


@pytest.mark.parametrize('t_from, per_joint', [
    (0.0, [1.0, 2.0, 2.0]),    # includes the first sample
    (0.5, [1.0, 1.0, 2.0]),    # t_k >= t_from: the sample at 0.5 s counts
    (0.75, [1.0, 1.0, 2.0]),
    (1.25, [0.0, 0.0, 0.5]),
    (1.5, [0.0, 0.0, 0.5]),
    (3.0, [0.0, 0.0, 0.0]),    # nothing after t_from
])
def test_e_max_window(t_from, per_joint):
    metrics = episode_metrics(T_K, E, TAU, dt=0.5, duration=2.0, t_from=t_from)
    assert metrics['e_max_per_joint'] == per_joint
    assert metrics['e_max'] == max(per_joint)


def test_metrics_equal_the_spec_sums_on_random_episodes():
    rng = np.random.default_rng(5)
    dt, steps = 1e-3, 2000
    t = np.arange(steps) * dt
    e = rng.normal(0.0, 0.1, (steps, 3))
    tau = rng.normal(0.0, 50.0, (steps, 3))
    duration = steps * dt
    metrics = episode_metrics(t, e, tau, dt, duration, 0.5)
    ise = iae = itae = chatter = 0.0
    for k in range(steps):
        for i in range(3):
            ise += dt * e[k, i] ** 2
            iae += dt * abs(e[k, i])
            itae += dt * t[k] * abs(e[k, i])
            if k >= 1:
                chatter += abs(tau[k, i] - tau[k - 1, i]) / duration
    e_max = max(abs(e[k, i]) for k in range(steps) for i in range(3) if t[k] >= 0.5)
    assert metrics['ise'] == pytest.approx(ise, rel=1e-12)
    assert metrics['iae'] == pytest.approx(iae, rel=1e-12)
    assert metrics['itae'] == pytest.approx(itae, rel=1e-12)
    assert metrics['chattering'] == pytest.approx(chatter, rel=1e-12)
    assert metrics['e_max'] == e_max
    assert metrics['tau_peak_per_joint'] == list(np.abs(tau).max(axis=0))


def test_fitness_and_relative_difference():
    metrics = {'ise': 0.25}
    assert fitness_of(metrics, diverged=False) == 0.25
    assert fitness_of(metrics, diverged=True) == DIVERGED_FITNESS == 1e6
    assert relative_difference(1.0, 1.0 + 1e-10) == pytest.approx(1e-10, rel=1e-5)
    assert relative_difference(-2.0, 2.0) == 2.0
    assert relative_difference(0.0, 0.0) == 0.0
