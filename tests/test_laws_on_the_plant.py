"""The control laws of SPEC 2 closed around the plant's integrator: episodes on the nominal
`lagrange` plant from the paper's initial state, as the sim and smc nodes run them in
lockstep (torque limits, the scaling invariance to the last bit, the reaching phase, the
chattering of each switching term, the fuzzy law's tracking). The laws' one-step formulas are
in ros2_ws/src/cyl_arm_smc/test/test_laws.py."""

import functools

import numpy as np
import pytest

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import NO_DISTURBANCE
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import step_time
from cyl_arm_sim.scenarios import INITIAL_STATE
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.reference import paper_reference


pytestmark = pytest.mark.ros_free  # the compiled law and plant, in this process


TABLE2 = (2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532)
CONVENTIONAL = (20.0, 1.0) * 3 + (50.0,) * 3
PRESETS = {
    'table2': ControllerConfig(TABLE2),
    'conventional_smc': ControllerConfig(CONVENTIONAL),
    'fuzzy_smc': ControllerConfig(CONVENTIONAL, law='fuzzy_smc', phi_s=0.05, phi_r=500.0),
}
NOMINAL = PlantParams().as_array()
REFERENCE = paper_reference()


@functools.lru_cache(maxsize=None)
def closed_loop(config, period_ns, steps, substeps=1):
    """An episode on the nominal plant from the paper's initial state (what the sim and smc
    nodes do in lockstep): returns t (K,) and the control outputs (K, 5, 3) [τ, s, e, q_d, v]."""
    dt = period_ns / 1e9
    genes, settings = config.gene_array(), config.settings_array()
    x = np.array(INITIAL_STATE)
    state, out = new_state(), np.zeros((5, 3))
    t = np.array([step_time(k, period_ns) for k in range(steps)])
    record = np.zeros((steps, 5, 3))
    for k in range(steps):
        control(t[k], x, genes, settings, REFERENCE, NOMINAL, state, out)
        record[k] = out
        assert advance(x, out[0], t[k], dt, substeps, NOMINAL, NO_DISTURBANCE,
                       1.0) == RUNNING
    return t, record


def chattering(tau, duration):
    """SPEC 3: (1/T)·Σ_{k≥1} Σ_i |τ_i(t_k) − τ_i(t_{k−1})|."""
    return np.abs(np.diff(tau, axis=0)).sum() / duration


def test_a_torque_limited_episode_stays_within_the_limits():
    limit = (5.0, 400.0, 20.0)
    limited = ControllerConfig(CONVENTIONAL, torque_limit=limit)
    _, record = closed_loop(limited, 1_000_000, 500)
    assert np.all(np.abs(record[:, 0]) <= limit)


# -- scaling invariance of the sign law (SPEC 5) --------------------------------------------

def scaled(genes, joint, k):
    genes = list(genes)
    for index in (2 * joint, 2 * joint + 1, 6 + joint):
        genes[index] *= k
    return tuple(genes)


@pytest.mark.parametrize('k', [0.125, 4.0, 1024.0])
def test_scaled_gains_by_a_power_of_two_give_the_same_episode_to_the_last_bit(k):
    genes = CONVENTIONAL
    for joint in range(3):
        genes = scaled(genes, joint, k)
    _, base = closed_loop(ControllerConfig(CONVENTIONAL), 1_000_000, 2000, 4)
    _, other = closed_loop(ControllerConfig(genes), 1_000_000, 2000, 4)
    np.testing.assert_array_equal(other[:, 0], base[:, 0])
    np.testing.assert_array_equal(other[:, 2], base[:, 2])


# -- closed loop on the nominal plant -----------------------------------------------------------

def reaching(config, dt):
    """The sign law's episode at a small Δ, long enough to reach the surface."""
    genes = np.array(config.genes)
    s0 = genes[0:6:2] * 0.99  # s(0) = a·e(0) + b·ė(0), e(0) = 1 − 0.01, ė(0) = 0
    duration = 1.15 * np.max(s0 / genes[6:])
    period_ns = int(round(dt * 1e9))
    t, record = closed_loop(config, period_ns, int(duration / dt))
    return t, record[:, 1], genes


@pytest.mark.parametrize('name', ['conventional_smc', 'table2'])
def test_sign_law_reaches_the_surface_in_s0_over_lambda(name):
    """On the nominal plant the control realises ṡ = −λ·sign(s): off the surface s·ṡ < 0, s
    falls linearly and reaches 0 at t = |s(0)|/λ; then it stays within one step λΔ of it.

    ṡ is taken from the discrete sequence, (s_{k+1} − s_k)/Δ, at Δ = 1e-5 s. The held command
    adds ≈ ½(a/b)Δ·(λ + a|ė|) to it, so the slope is checked to (a/b)·Δ + 1e-3 relative;
    "off the surface" is |s| > 2λΔ, outside the band the discrete sign law chatters in; the
    reaching time to 0.1 %; the band after it to 1.1·λΔ."""
    dt = 1e-5
    t, s, genes = reaching(PRESETS[name], dt)
    s_dot = np.diff(s, axis=0) / dt
    for i in range(3):
        a, b, lam = genes[2 * i], genes[2 * i + 1], genes[6 + i]
        assert s[0, i] == pytest.approx(0.99 * a, rel=1e-12)
        off = np.abs(s[:-1, i]) > 2 * lam * dt
        assert off.sum() > 3000
        assert np.all(s[:-1, i][off] * s_dot[off, i] < 0.0)

        predicted = abs(s[0, i]) / lam
        k_reach = int(np.argmax(np.sign(s[:, i]) != np.sign(s[0, i])))
        assert k_reach > 0
        assert abs(t[k_reach] - predicted) <= 1e-3 * predicted, (t[k_reach], predicted)

        reaching_phase = t[:-1] < predicted - 2 * dt
        slope = s_dot[reaching_phase, i] / (-lam * np.sign(s[:-1, i][reaching_phase]))
        assert np.abs(slope - 1.0).max() <= (a / b) * dt + 1e-3
        assert np.abs(s[k_reach:, i]).max() <= 1.1 * lam * dt


@pytest.mark.parametrize('period_ns, substeps', [(100_000, 1), (1_000_000, 4)],
                         ids=['paper', '1khz'])
def test_boundary_layer_chatters_less_than_the_sign_law(period_ns, substeps):
    steps = int(2e9 // period_ns)
    _, sign = closed_loop(PRESETS['conventional_smc'], period_ns, steps, substeps)
    _, layer = closed_loop(ControllerConfig(CONVENTIONAL, boundary_layer=0.05), period_ns,
                           steps, substeps)
    assert chattering(layer[:, 0], 2.0) < 0.01 * chattering(sign[:, 0], 2.0)
    # ... at no cost in tracking: the ISE stays within 1 %
    ise_sign = np.sum(sign[:, 2] ** 2) * period_ns / 1e9
    ise_layer = np.sum(layer[:, 2] ** 2) * period_ns / 1e9
    assert ise_layer == pytest.approx(ise_sign, rel=1e-2)


def test_sign_law_chattering_grows_like_one_over_delta():
    _, fine = closed_loop(PRESETS['conventional_smc'], 100_000, 20_000, 1)
    _, coarse = closed_loop(PRESETS['conventional_smc'], 1_000_000, 2000, 4)
    ratio = chattering(fine[:, 0], 2.0) / chattering(coarse[:, 0], 2.0)
    assert 5.0 < ratio < 20.0  # Δ ratio 10


# e_max after the transient (t ≥ 0.5 s) of the fuzzy preset: measured 0.0314 at Δ = 0.1 ms and
# 0.0315 at 1 ms; the sign law's is 0.0156.
FUZZY_E_MAX_BOUND = 0.05


@pytest.mark.parametrize('period_ns, substeps', [(100_000, 1), (1_000_000, 4)],
                         ids=['paper', '1khz'])
def test_fuzzy_smc_tracks_the_reference(period_ns, substeps):
    steps = int(2e9 // period_ns)
    t, record = closed_loop(PRESETS['fuzzy_smc'], period_ns, steps, substeps)
    after = t >= 0.5
    assert np.abs(record[after, 2]).max() < FUZZY_E_MAX_BOUND
    assert np.abs(record[0, 2]).max() == pytest.approx(0.99)  # it started far away
    # and it does not chatter like the sign law
    _, sign = closed_loop(PRESETS['conventional_smc'], period_ns, steps, substeps)
    assert chattering(record[:, 0], 2.0) < 0.01 * chattering(sign[:, 0], 2.0)
