"""The sampled-data integrator of SPEC 1.3: RK4 under a held command, f_ext at the stage times,
energy conservation, convergence order, Ṁ − 2C skew along its trajectories (Ṁ by central
differences), disturbances, divergence and the singular guard."""

import math

import numpy as np
import pytest

from cyl_arm_model.dynamics import C
from cyl_arm_model.dynamics import forward_dynamics
from cyl_arm_model.dynamics import G
from cyl_arm_model.dynamics import kinetic_energy
from cyl_arm_model.dynamics import M
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import check_bounds
from cyl_arm_sim.integrator import disturbance_row
from cyl_arm_sim.integrator import external_force
from cyl_arm_sim.integrator import NO_DISTURBANCE
from cyl_arm_sim.integrator import POSITION_BOUND
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import SINGULAR_INERTIA
from cyl_arm_sim.integrator import STATE_BOUND
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.integrator import step_time
from cyl_arm_sim.integrator import VELOCITY_BOUND


PAPER = PlantParams().as_array()
NO_GRAVITY = PlantParams(g=0.0).as_array()
X0 = np.array([0.3, 0.1, 0.5, 1.5, 0.4, -0.3])


def rk4_reference(x, tau, t0, dt, substeps, p, rows):
    """Textbook RK4 over one held-command period, written independently of `advance`:
    f(t, x) = [q̇, forward_dynamics(q, q̇, τ, f_ext(t))]."""
    def f(t, state):
        qdd, ok = forward_dynamics(state[:3], state[3:], tau,
                                   np.array(external_force(t, rows)), p)
        assert ok
        return np.concatenate([state[3:], qdd])

    x = np.array(x, dtype=float)
    h = dt / substeps
    for j in range(substeps):
        t = t0 + j * h
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def run(x, tau, dt, periods, substeps, p, rows=NO_DISTURBANCE, t0=0.0):
    """`periods` control periods from t0, asserting nothing diverges; returns the states."""
    x = np.array(x, dtype=float)
    states = [x.copy()]
    for k in range(periods):
        assert advance(x, tau, t0 + k * dt, dt, substeps, p, rows, 1.0) == RUNNING
        states.append(x.copy())
    return np.array(states)


@pytest.mark.parametrize('substeps', [1, 4])
def test_advance_is_rk4_with_held_command_and_stage_time_forces(substeps):
    rows = np.array([disturbance_row(3, 'pulse', 300.0, 0.01025, 0.002),
                     disturbance_row(1, 'sine', 5.0, 0.0, 0.0, 7.0),
                     disturbance_row(2, 'step', -40.0, 0.0105)])
    p = PlantParams(friction=(0.5, 2.0, 1.0)).as_array()
    tau = np.array([3.0, 400.0, -10.0])
    dt = 1e-3
    x = X0.copy()
    for k in range(8, 16):  # periods that contain the pulse's edges and the step's onset
        expected = rk4_reference(x, tau, k * dt, dt, substeps, p, rows)
        assert advance(x, tau, k * dt, dt, substeps, p, rows, 1.0) == RUNNING
        np.testing.assert_allclose(x, expected, rtol=1e-13, atol=1e-15)


# -- energy: τ = 0, g = 0, F = 0, f_ext = 0 conserves ½ q̇ᵀ M q̇ ---------------------------------

def free_motion_drift(dt, substeps, duration=2.0):
    """Largest relative drift of kinetic energy and of θ1's momentum (I1 + m3 q3²)·θ̇1 over a
    free motion in which the radial link is flung outwards (q3: 0.5 m → 1.5 m)."""
    p = NO_GRAVITY
    states = run(X0, np.zeros(3), dt, int(round(duration / dt)), substeps, p)
    energy = np.array([kinetic_energy(x[:3], x[3:], p) for x in states])
    momentum = (p[3] + p[2] * states[:, 2] ** 2) * states[:, 3]
    assert states[-1, 2] > 1.4  # the motion is not a trivial one
    np.testing.assert_array_equal(states[:, 4], X0[4])  # q̈2 = 0 exactly without gravity
    return (np.abs(energy / energy[0] - 1.0).max(), np.abs(momentum / momentum[0] - 1.0).max())


# Bound on the relative energy drift over 2 s: RK4's truncation drift measured at larger steps
# scales as h⁴ (≈ 1.6e-13 at h = 1 ms, see the order test below), i.e. ≈ 2e-17 at the paper's
# h = 0.1 ms and ≈ 6e-16 at the 1khz scenario's h = 0.25 ms, so what is left is rounding:
# at most ~1 ulp per step, K·ε ≈ 20000 × 2.2e-16 ≈ 4.4e-12 in the worst case (a random walk
# gives ~1e-14, which is what is measured). The bound is that worst case.
ENERGY_DRIFT_BOUND = 5e-12


@pytest.mark.parametrize('dt, substeps', [(1e-4, 1), (1e-3, 4)], ids=['paper', '1khz'])
def test_energy_conserved_under_advance(dt, substeps):
    energy_drift, momentum_drift = free_motion_drift(dt, substeps)
    assert energy_drift < ENERGY_DRIFT_BOUND
    assert momentum_drift < ENERGY_DRIFT_BOUND


def test_energy_drift_shrinks_as_h_to_the_fourth():
    coarse, _ = free_motion_drift(4e-3, 1)
    fine, _ = free_motion_drift(2e-3, 1)
    assert 1e-12 < fine < coarse  # above rounding, so the ratio measures truncation
    assert 3.6 <= math.log2(coarse / fine) <= 4.4


def test_rk4_convergence_order_is_four():
    """Error at T = 1 s against a fine solution (h = 1/4096 s) for h, h/2, h/4, with gravity,
    friction, a held torque and smooth time-varying forces on two joints (which only stay
    fourth order if f_ext is evaluated at the stage times)."""
    p = PlantParams(friction=(0.5, 2.0, 1.0)).as_array()
    rows = np.array([disturbance_row(3, 'sine', 40.0, -0.3, 0.0, 2.0),
                     disturbance_row(1, 'sine', 3.0, -1.0, 0.0, 1.5)])
    tau = np.array([2.0, 350.0, -5.0])

    def solve(substeps):
        x = X0.copy()
        assert advance(x, tau, 0.0, 1.0, substeps, p, rows, 1.0) == RUNNING
        return x

    reference = solve(4096)
    errors = [np.abs(solve(n) - reference).max() for n in (32, 64, 128)]
    orders = [math.log2(errors[0] / errors[1]), math.log2(errors[1] / errors[2])]
    assert all(3.6 <= order <= 4.4 for order in orders), (errors, orders)


# -- the model along the integrator's trajectories: Ṁ − 2C is skew-symmetric ----------------

# for every valid parameter set, not only the default
PARAMS = {
    'paper_table1': PlantParams(),
    'heavy_radial': PlantParams(m2=3.0, m3=80.0, I1=0.2),
    'friction': PlantParams(friction=(1.5, 20.0, 4.0)),
    'light': PlantParams(m1=1.0, m2=0.5, m3=0.25, I1=0.05, g=1.62),
}


@pytest.fixture(params=sorted(PARAMS))
def params(request):
    return PARAMS[request.param]


def dM_dq(q, p, eps=1e-6):
    """∂M/∂q_k by central differences: (3, 3, 3), index [k] for q_k."""
    out = np.empty((3, 3, 3))
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        out[k] = (M(q + step, p) - M(q - step, p)) / (2.0 * eps)
    return out


def trajectory(p, seed, steps=200, dt=2e-3):
    """States along a trajectory of the plant driven by random held torques (RK4)."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3)])
    states = []
    for k in range(steps):
        tau = rng.uniform(-50.0, 50.0, 3) + G(x[:3], p)
        assert advance(x, tau, k * dt, dt, 2, p, NO_DISTURBANCE, 1.0) == RUNNING
        states.append(x.copy())
    return np.array(states)


def test_mdot_minus_2c_skew_symmetric_along_trajectories(params):
    p = params.as_array()
    largest_mdot = 0.0
    for seed in range(3):
        for x in trajectory(p, seed):
            q, qd = x[:3], x[3:]
            mdot = np.einsum('kij,k->ij', dM_dq(q, p), qd)
            largest_mdot = max(largest_mdot, np.abs(mdot).max())
            n = mdot - 2.0 * C(q, qd, p)
            scale = np.abs(mdot).max() + 2.0 * np.abs(C(q, qd, p)).max()
            np.testing.assert_allclose(n + n.T, 0.0, atol=1e-8 * scale + 1e-12)
            # Equivalent statement: the quadratic form of N vanishes for any vector.
            w = np.sin(np.arange(3) + x.sum())
            assert abs(w @ n @ w) <= 1e-8 * scale + 1e-12
    assert largest_mdot > 1.0  # the property is not checked on a trivially constant M


# -- disturbances ---------------------------------------------------------------------------

def force(t, *rows):
    return external_force(t, np.array(rows) if rows else NO_DISTURBANCE)


def test_no_disturbance_is_zero():
    assert force(0.7) == (0.0, 0.0, 0.0)


def test_pulse_switches_on_at_start_and_off_at_start_plus_duration_exactly():
    start, duration = 0.5, 0.1
    row = disturbance_row(3, 'pulse', 4500.0, start, duration)
    off = start + duration
    assert force(np.nextafter(start, -np.inf), row) == (0.0, 0.0, 0.0)
    assert force(start, row) == (0.0, 0.0, 4500.0)
    assert force(np.nextafter(off, -np.inf), row) == (0.0, 0.0, 4500.0)
    assert force(off, row) == (0.0, 0.0, 0.0)
    assert force(10.0, row) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('joint', [2, 3])
def test_pulse_is_felt_at_the_rk4_stage_times(joint):
    """With binary-exact times (Δ = 2⁻¹⁰ s, pulse [0.5, 0.75) s) and the arm at rest without
    gravity, each period's velocity change is −(Δ/m)·f times the fraction of RK4 weights whose
    stage time is inside the pulse: 1/6 for the period ending at the onset (only its last
    stage), 1 inside, 5/6 for the period ending at the switch-off (all but the last stage),
    0 outside. The total impulse is exactly f·duration."""
    p = NO_GRAVITY
    mass = p[1] + p[2] if joint == 2 else p[2]
    dt, start, duration, magnitude = 2.0 ** -10, 0.5, 0.25, 300.0
    rows = np.array([disturbance_row(joint, 'pulse', magnitude, start, duration)])
    states = run(np.zeros(6), np.zeros(3), dt, 1024, 1, p, rows)
    velocity_change = np.diff(states[:, 2 + joint]) / (-dt * magnitude / mass)
    first, last = int(start / dt), int((start + duration) / dt)  # periods starting there
    expected = np.zeros(1024)
    expected[first - 1] = 1.0 / 6.0
    expected[first:last - 1] = 1.0
    expected[last - 1] = 5.0 / 6.0
    np.testing.assert_allclose(velocity_change, expected, rtol=1e-12, atol=1e-12)
    assert states[-1, 2 + joint] == pytest.approx(-magnitude * duration / mass, rel=1e-12)


def test_step_starts_at_start_and_holds():
    row = disturbance_row(2, 'step', -25.0, 0.3)
    assert force(np.nextafter(0.3, 0.0), row) == (0.0, 0.0, 0.0)
    for t in (0.3, 0.31, 2.0, 1e6):
        assert force(t, row) == (0.0, -25.0, 0.0)


def test_step_with_a_duration_ends_like_a_pulse():
    """duration > 0 bounds a step too (the sim node's `disturbance.duration`: 0 = to the end)."""
    row = disturbance_row(2, 'step', -25.0, 0.3, 0.2)
    assert force(0.4, row) == (0.0, -25.0, 0.0)
    assert force(0.3 + 0.2, row) == (0.0, 0.0, 0.0)


def test_sine_disturbance():
    magnitude, start, frequency = 12.0, 0.25, 3.0
    row = disturbance_row(1, 'sine', magnitude, start, 0.0, frequency)
    assert force(0.2, row) == (0.0, 0.0, 0.0)
    for t in np.linspace(start, 3.0, 37):
        expected = magnitude * math.sin(2.0 * math.pi * frequency * (t - start))
        assert force(t, row) == pytest.approx((expected, 0.0, 0.0), abs=1e-12)
    bounded = disturbance_row(1, 'sine', magnitude, start, 0.5, frequency)
    assert force(0.5, bounded)[0] == pytest.approx(magnitude * math.sin(1.5 * math.pi))
    assert force(start + 0.5, bounded) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('shape', ['pulse', 'step', 'sine'])
@pytest.mark.parametrize('joint', [1, 2, 3])
def test_disturbance_acts_on_its_joint_only(joint, shape):
    row = disturbance_row(joint, shape, 7.0, 0.0, 1.0, 0.25)
    f = force(0.5, row)
    assert f[joint - 1] == pytest.approx(7.0 if shape != 'sine' else 7.0 * math.sin(
        0.25 * math.pi))
    assert all(value == 0.0 for i, value in enumerate(f) if i != joint - 1)


def test_disturbances_add_up():
    rows = (disturbance_row(3, 'pulse', 100.0, 0.0, 1.0), disturbance_row(3, 'step', 5.0, 0.5),
            disturbance_row(1, 'step', -2.0, 0.0))
    assert force(0.25, *rows) == (-2.0, 0.0, 100.0)
    assert force(0.75, *rows) == (-2.0, 0.0, 105.0)
    assert force(1.5, *rows) == (-2.0, 0.0, 5.0)


def test_constant_force_is_a_torque_offset_in_advance():
    """A step f_ext on joint j gives the same trajectory as τ − f e_j, to the last bit."""
    for joint in (1, 2, 3):
        rows = np.array([disturbance_row(joint, 'step', 30.0, -1.0)])
        tau = np.array([1.0, 360.0, 2.0])
        shifted = tau.copy()
        shifted[joint - 1] -= 30.0
        np.testing.assert_array_equal(run(X0, tau, 1e-3, 50, 2, PAPER, rows),
                                      run(X0, shifted, 1e-3, 50, 2, PAPER))


@pytest.mark.parametrize('kwargs, message', [
    (dict(joint=0), 'disturbance joint must be 1, 2 or 3, got 0'),
    (dict(joint=4), 'disturbance joint must be 1, 2 or 3, got 4'),
    (dict(joint='q3'), "disturbance joint must be 1, 2 or 3, got 'q3'"),
    (dict(shape='ramp'), "disturbance shape must be one of ['pulse', 'sine', 'step'], "
                         "got 'ramp'"),
    (dict(magnitude=math.nan), 'disturbance magnitude, start, duration and frequency must be '
                               'finite'),
    (dict(start=math.inf), 'must be finite'),
    (dict(duration=-0.1), 'disturbance duration and frequency must be >= 0'),
    (dict(shape='sine', frequency=-1.0), 'disturbance duration and frequency must be >= 0'),
    (dict(duration=0.0), 'a pulse disturbance needs a duration > 0'),
])
def test_disturbance_validation(kwargs, message):
    args = dict(joint=3, shape='pulse', magnitude=4500.0, start=0.5, duration=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError) as raised:
        disturbance_row(**args)
    assert message in str(raised.value)


# -- divergence and the singular-inertia guard ------------------------------------------------

@pytest.mark.parametrize('x, status', [
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], RUNNING),
    ([99.999, -99.999, 0.0, 9999.0, -9999.0, 0.0], RUNNING),
    ([0.0, 0.0, POSITION_BOUND, 0.0, 0.0, 0.0], STATE_BOUND),
    ([-POSITION_BOUND, 0.0, 0.0, 0.0, 0.0, 0.0], STATE_BOUND),
    ([0.0, 0.0, 0.0, 0.0, VELOCITY_BOUND, 0.0], STATE_BOUND),
    ([0.0, 0.0, 0.0, 0.0, 0.0, -VELOCITY_BOUND], STATE_BOUND),
    ([0.0, math.nan, 0.0, 0.0, 0.0, 0.0], STATE_BOUND),
    ([0.0, 0.0, 0.0, math.inf, 0.0, 0.0], STATE_BOUND),
])
def test_check_bounds(x, status):
    assert (POSITION_BOUND, VELOCITY_BOUND) == (100.0, 1e4)
    assert check_bounds(np.array(x)) == status


def test_runaway_velocity_ends_as_state_bound():
    x = np.array([0.01, 0.01, 0.01, 0.0, 0.0, 0.0])
    status = advance(x, np.array([0.0, 0.0, 1e9]), 0.0, 1e-3, 4, PAPER, NO_DISTURBANCE,
                     1.0)
    assert STATUS_REASONS[status] == 'state_bound'
    assert np.all(np.isfinite(x)) and abs(x[5]) >= VELOCITY_BOUND  # x is where it got to


def test_runaway_position_ends_as_state_bound():
    x = np.array([0.0, 0.0, 99.95, 0.0, 0.0, 100.0])
    tau = G(x[:3], PAPER)
    status = advance(x, tau, 0.0, 1e-3, 1, PAPER, NO_DISTURBANCE, 1.0)
    assert status == STATE_BOUND and x[2] >= POSITION_BOUND
    inside = np.array([0.0, 0.0, 99.85, 0.0, 0.0, 100.0])
    assert advance(inside, tau, 0.0, 1e-3, 1, PAPER, NO_DISTURBANCE,
                   1.0) == RUNNING


# rcond(M) = m3 / (I1 + m3·q3²) crosses 1e-9 at |q3| = 10 m for this valid parameter set.
SINGULAR_BEYOND_10M = PlantParams(m2=1e-4, m3=1e-4, I1=1e5 - 0.01).as_array()


def test_singular_inertia_inside_a_period_leaves_x_at_the_period_start():
    """q3 runs from 9 m at 1.5 km/s: the third of four substeps reaches 10.125 m, where M is
    near-singular. Nothing of the period is kept."""
    x = np.array([0.2, 0.3, 9.0, 0.0, 0.0, 1500.0])
    before = x.copy()
    status = advance(x, np.zeros(3), 0.0, 1e-3, 4, SINGULAR_BEYOND_10M, NO_DISTURBANCE, 1.0)
    assert STATUS_REASONS[status] == 'singular_inertia'
    np.testing.assert_array_equal(x, before)
    # The same period at a third of the speed stays below 10 m and runs.
    slow = np.array([0.2, 0.3, 9.0, 0.0, 0.0, 500.0])
    assert advance(slow, np.zeros(3), 0.0, 1e-3, 4, SINGULAR_BEYOND_10M, NO_DISTURBANCE,
                   1.0) == RUNNING
    assert slow[2] == pytest.approx(9.5)


def test_episode_stops_at_the_period_that_meets_the_singularity():
    x = np.array([0.0, 0.0, 9.0, 0.0, 0.0, 700.0])
    history = []
    for k in range(5):
        history.append(x.copy())
        status = advance(x, np.zeros(3), k * 1e-3, 1e-3, 1, SINGULAR_BEYOND_10M,
                         NO_DISTURBANCE, 1.0)
        if status != RUNNING:
            break
    assert status == SINGULAR_INERTIA and k == 1  # 9.0 → 9.7 runs, 9.7 → 10.4 does not
    np.testing.assert_array_equal(x, history[-1])


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_command_is_refused_without_moving_the_state(bad):
    x = X0.copy()
    status = advance(x, np.array([0.0, bad, 0.0]), 0.0, 1e-3, 4, PAPER, NO_DISTURBANCE,
                     1.0)
    assert status == SINGULAR_INERTIA  # SPEC 1.2: a non-finite solve ends the episode
    np.testing.assert_array_equal(x, X0)


def test_step_time_is_integer_nanoseconds():
    assert step_time(0, 100_000) == 0.0
    assert step_time(5000, 100_000) == 0.5
    assert step_time(20_000, 100_000) == 2.0
    assert step_time(1234, 1_000_000) == 1.234
    times = [step_time(k, 100_000) for k in range(20_000)]
    assert all(b > a for a, b in zip(times, times[1:]))
