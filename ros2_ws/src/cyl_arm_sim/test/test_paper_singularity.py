"""Model `paper` (SPEC 1.2) in the plant: the integrator's guard ends an episode at the
singularity of the printed M. It fires by each of its three rules: a reciprocal condition
number below 1e-9, a non-finite solve, and det M of the other sign than at the episode's
start where every solve passes. (The printed matrices themselves are
cyl_arm_model/test/test_paper_dynamics.py's.)
"""


import numpy as np
from scipy.optimize import brentq

from cyl_arm_model.dynamics import acceleration
from cyl_arm_model.dynamics import G
from cyl_arm_model.dynamics import inertia_det
from cyl_arm_model.dynamics import inertia_det_sign
from cyl_arm_model.dynamics import M
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_model.dynamics import RCOND_SINGULAR
from cyl_arm_model.dynamics import rigid_body_torque
from cyl_arm_model.dynamics import solve3
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import NO_DISTURBANCE
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import SINGULAR_INERTIA
from cyl_arm_sim.simulator import DIVERGED
from cyl_arm_sim.simulator import SimConfig
from cyl_arm_sim.simulator import Simulator


PAPER = PlantParams(model='paper')
P = PAPER.as_array()
ZERO = np.zeros(3)


def det_on_the_diagonal(r):
    """det M at θ1 = q3 = r (q2 does not enter)."""
    return inertia_det(np.array([r, 0.0, r]), P)


# -- the guard, rule by rule -----------------------------------------------------------------

def test_guard_fires_on_a_reciprocal_condition_number_below_1e_9():
    """θ1 = 0, q3 = 1/(4·m2)·(1 + 1e-12): M11 ≈ −1e-12, so M is near-singular while det M is
    not zero and has the sign the episode started with (the sign rule alone would pass)."""
    x = np.array([0.0, 0.0, (1.0 + 1e-12) / (4.0 * PAPER.m2), 0.0, 0.0, 0.0])
    _, rcond = solve3(M(x[:3], P), np.ones(3))
    assert 0.0 < rcond < RCOND_SINGULAR
    sign = inertia_det_sign(x, P)
    assert sign != 0.0
    *_, ok = acceleration(x, G(x[:3], P), ZERO, P)
    assert not ok
    before = x.copy()
    assert advance(x, G(x[:3], P), 0.0, 1e-3, 1, P, NO_DISTURBANCE,
                   sign) == SINGULAR_INERTIA
    np.testing.assert_array_equal(x, before)


def test_guard_fires_on_a_non_finite_solve_of_a_well_conditioned_m():
    """Finite but huge commands: M is fine (rcond ≈ 0.05), the solve overflows."""
    x = np.array([0.3, 0.1, 0.5, 0.2, 0.1, -0.3])
    tau = np.array([1.7e308, 0.0, -1.7e308])
    qdd, rcond = solve3(M(x[:3], P), tau)
    assert rcond > 1e-2 and not np.all(np.isfinite(qdd))
    before = x.copy()
    assert advance(x, tau, 0.0, 1e-3, 1, P, NO_DISTURBANCE,
                   inertia_det_sign(x, P)) == SINGULAR_INERTIA
    np.testing.assert_array_equal(x, before)


def rk4_stages(x, tau, h):
    """The four RK4 stage states of one step, as advance forms them, each with its solve's
    verdict and det M."""
    def slope(state):
        *qdd, ok = acceleration(state, tau, ZERO, P)
        return np.concatenate([state[3:], qdd]), ok
    stages, k = [x.copy()], None
    for factor in (0.5, 0.5, 1.0):
        k, _ = slope(stages[-1])
        stages.append(x + factor * h * k)
    return [(s, slope(s)[1], inertia_det(s, P)) for s in stages]


def test_guard_fires_on_a_sign_change_between_two_stages_that_every_solve_passes():
    """Just below the zero of det M at θ1 = q3 ≈ 0.021, moving across it at 1 m/s: every
    stage's solve is well conditioned and finite, but the last stage is past the zero."""
    root = brentq(det_on_the_diagonal, 0.0, 0.1, xtol=1e-14)
    h = 1e-3
    x = np.array([root - 0.4e-3, 0.0, root - 0.4e-3, 1.0, 0.0, 1.0])
    tau = np.array(rigid_body_torque(x, ZERO, P))  # computed torque for q̈ = 0
    stages = rk4_stages(x, tau, h)
    assert all(ok for _, ok, _ in stages)
    assert all(solve3(M(s[:3], P), np.ones(3))[1] >= RCOND_SINGULAR for s, _, _ in stages)
    assert stages[0][2] > 0.0 and stages[-1][2] < 0.0
    before = x.copy()
    assert advance(x, tau, 0.0, h, 1, P, NO_DISTURBANCE,
                   1.0) == SINGULAR_INERTIA
    np.testing.assert_array_equal(x, before)
    # The same step short of the zero runs.
    short = np.array([root - 2e-3, 0.0, root - 2e-3, 1.0, 0.0, 1.0])
    assert advance(short, np.array(rigid_body_torque(short, ZERO, P)), 0.0, h, 1, P,
                   NO_DISTURBANCE, 1.0) == RUNNING


def test_an_episode_ends_at_the_singularity_and_nothing_is_integrated_through_it():
    """The Simulator under a computed-torque command (q̈3 = 20 m/s² on the printed model)
    from the initial state: it stops at the period whose stages cross det M = 0, with the
    state of that period's start (finite, on the start's side), and advances no more."""
    config = SimConfig(plant=PAPER, period_ns=1_000_000, substeps=4, steps=2000)
    sim = Simulator(config)
    start_sign = inertia_det_sign(sim.x, P)
    assert start_sign == 1.0
    states = [sim.x.copy()]
    while sim.step(rigid_body_torque(sim.x, np.array([0.0, 0.0, 20.0]), P)) != DIVERGED:
        states.append(sim.x.copy())
        assert sim.k < 2000, 'the singularity was never met'
    assert sim.reason == 'singular_inertia'
    assert 0.0 < sim.t < 0.1 and sim.stamp_ns == sim.k * 1_000_000
    np.testing.assert_array_equal(sim.x, states[-1])
    assert np.all(np.isfinite(sim.x)) and inertia_det_sign(sim.x, P) == start_sign
    assert all(inertia_det_sign(s, P) == start_sign for s in states)
    assert sim.step([0.0, 0.0, 0.0]) == DIVERGED and sim.k == len(states) - 1
    sim.reset()
    assert sim.advancing and sim.t == 0.0
