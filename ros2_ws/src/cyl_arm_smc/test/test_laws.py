"""The control laws of SPEC 2: formulas of one step, the fuzzy switch, the scaling invariance
of the sign law and the gains object. Their closed loop on the plant is in
tests/test_laws_on_the_plant.py."""

import math

import numpy as np
import pytest

from cyl_arm_model.dynamics import coriolis_vector
from cyl_arm_model.dynamics import G
from cyl_arm_model.dynamics import M
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_smc.laws import _membership
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import fuzzy_switch
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import switching_term
from cyl_arm_smc.laws import validate_genes
from cyl_arm_smc.reference import joint_reference
from cyl_arm_smc.reference import paper_reference


TABLE2 = (2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532)
CONVENTIONAL = (20.0, 1.0) * 3 + (50.0,) * 3
PRESETS = {
    'table2': ControllerConfig(TABLE2),
    'conventional_smc': ControllerConfig(CONVENTIONAL),
    'fuzzy_smc': ControllerConfig(CONVENTIONAL, law='fuzzy_smc', phi_s=0.05, phi_r=500.0),
}
NOMINAL = PlantParams().as_array()
REFERENCE = paper_reference()


def random_states(seed, n=100):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.uniform(-1.5, 1.5, (n, 3)), rng.uniform(-5.0, 5.0, (n, 3))], axis=1)
    return x, rng.uniform(0.0, 2.0, n)


def step(config, t, x, nominal=NOMINAL, state=None):
    out = np.zeros((5, 3))
    state = new_state() if state is None else state
    control(t, x, config.gene_array(), config.settings_array(), REFERENCE, nominal, state, out)
    return out


# -- one control step -----------------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(PRESETS))
def test_control_step_is_the_spec_formula(name):
    """[τ, s, e, q_d, v] of one step against SPEC 2 written out with the model's M, C q̇, G,
    here with a nominal model that differs from the default (the controller uses its own)."""
    config = PRESETS[name]
    nominal = PlantParams(m2=10.0, m3=30.0, I1=2.0).as_array()
    genes = np.array(config.genes)
    a, b, lam = genes[0:6:2], genes[1:6:2], genes[6:]
    xs, ts = random_states(1)
    for x, t in zip(xs, ts):
        out = step(config, t, x, nominal)
        reference = np.array([joint_reference(t, row) for row in REFERENCE])
        e = reference[:, 0] - x[:3]
        e_dot = reference[:, 1] - x[3:]
        s = a * e + b * e_dot
        sw = np.array([switching_term(si, 0.0, config.settings_array()) for si in s])
        v = reference[:, 2] + (a / b) * e_dot + (lam / b) * sw
        tau = M(x[:3], nominal) @ v + coriolis_vector(x[:3], x[3:], nominal) + G(x[:3], nominal)
        np.testing.assert_allclose(out[1], s, rtol=1e-15, atol=1e-15)
        np.testing.assert_array_equal(out[2], e)
        np.testing.assert_array_equal(out[3], reference[:, 0])
        np.testing.assert_allclose(out[4], v, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(out[0], tau, rtol=1e-12, atol=1e-9)


def test_sign_law_on_the_surface_is_pure_computed_torque():
    """sign(0) = 0: with s = 0 (here e = ė = 0) v is the reference acceleration."""
    t = 0.3
    reference = np.array([joint_reference(t, row) for row in REFERENCE])
    x = np.concatenate([reference[:, 0], reference[:, 1]])
    out = step(PRESETS['conventional_smc'], t, x)
    np.testing.assert_array_equal(out[1], 0.0)
    np.testing.assert_array_equal(out[4], reference[:, 2])


def test_fuzzy_s_dot_is_a_backward_difference_reset_with_time():
    config = PRESETS['fuzzy_smc']
    settings = config.settings_array()
    genes = np.array(config.genes)
    a, b, lam = genes[0:6:2], genes[1:6:2], genes[6:]
    state = new_state()
    x0 = np.array([0.9, 0.95, 1.02, 0.1, -0.2, 0.05])
    x1 = x0 + np.array([1e-4, -2e-4, 3e-4, 0.01, 0.02, -0.01])
    first = step(config, 0.0, x0, state=state)

    def expected_v(t, s, s_dot, x):
        reference = np.array([joint_reference(t, row) for row in REFERENCE])
        sw = [switching_term(si, sdi, settings) for si, sdi in zip(s, s_dot)]
        return reference[:, 2] + (a / b) * (reference[:, 1] - x[3:]) + (lam / b) * sw

    np.testing.assert_allclose(first[4], expected_v(0.0, first[1], np.zeros(3), x0), rtol=1e-14)
    dt = 1e-4
    second = step(config, dt, x1, state=state)
    s_dot = (second[1] - first[1]) / dt
    assert np.all(np.abs(s_dot / settings[3]) < 1.0)  # inside the fuzzy input range
    np.testing.assert_allclose(second[4], expected_v(dt, second[1], s_dot, x1), rtol=1e-12)
    # A reset of the simulated time (t back to 0) forgets the previous s.
    again = step(config, 0.0, x1, state=state)
    np.testing.assert_allclose(again[4], expected_v(0.0, again[1], np.zeros(3), x1),
                               rtol=1e-14)


def test_torque_limit_clips_each_joint():
    limit = (5.0, 400.0, 20.0)
    free = ControllerConfig(CONVENTIONAL)
    limited = ControllerConfig(CONVENTIONAL, torque_limit=limit)
    xs, ts = random_states(2)
    clipped = 0
    for x, t in zip(xs, ts):
        tau, tau_limited = step(free, t, x)[0], step(limited, t, x)[0]
        np.testing.assert_array_equal(tau_limited, np.clip(tau, -np.array(limit), limit))
        clipped += np.sum(tau != tau_limited)
    assert clipped > 50  # the limits were active on many of the samples


# -- the switching terms ----------------------------------------------------------------------

def test_sign_and_boundary_layer_switching():
    sign = ControllerConfig(CONVENTIONAL).settings_array()
    layer = ControllerConfig(CONVENTIONAL, boundary_layer=0.1).settings_array()
    assert [switching_term(s, 0.0, sign) for s in (-3.0, -1e-300, 0.0, 1e-300, 2.0)] == [
        -1.0, -1.0, 0.0, 1.0, 1.0]
    assert [switching_term(s, 0.0, layer) for s in (-3.0, -0.05, 0.0, 0.025, 0.1, 7.0)] == [
        -1.0, -0.5, 0.0, 0.25, 1.0, 1.0]


def test_fuzzy_switching_saturates_its_inputs():
    settings = PRESETS['fuzzy_smc'].settings_array()
    for s, s_dot in [(0.01, 100.0), (-0.2, 3000.0), (0.07, -600.0), (0.0, 0.0)]:
        x, y = np.clip(s / 0.05, -1, 1), np.clip(s_dot / 500.0, -1, 1)
        assert switching_term(s, s_dot, settings) == fuzzy_switch(x, y)


def rule_table():
    return np.array([[np.clip((m + n) / 2, -1, 1) for n in range(-2, 3)] for m in range(-2, 3)])


def test_fuzzy_rule_table_at_the_grid_points():
    table = rule_table()
    for m in range(-2, 3):
        for n in range(-2, 3):
            assert fuzzy_switch(m / 2, n / 2) == table[m + 2, n + 2]
    assert table[4, 4] == 1.0 and table[0, 0] == -1.0 and table[4, 0] == 0.0


def test_fuzzy_memberships_are_a_partition_of_unity():
    for x in np.linspace(-1.0, 1.0, 401):
        weights = [_membership(x, c) for c in (-1.0, -0.5, 0.0, 0.5, 1.0)]
        assert all(0.0 <= w <= 1.0 for w in weights)
        assert sum(weights) == pytest.approx(1.0, abs=1e-15)
        assert sum(w > 0.0 for w in weights) <= 2  # triangles of half-width 0.5


def test_fuzzy_switch_is_the_bilinear_interpolation_of_the_rules():
    """Product t-norm + weighted average over a partition of unity = bilinear interpolation of
    the 5×5 table; also odd, monotone, and within [−1, 1]."""
    table = rule_table()
    rng = np.random.default_rng(3)
    grid = np.linspace(-1.0, 1.0, 5)
    for x, y in rng.uniform(-1.0, 1.0, (500, 2)):
        i, j = min(int((x + 1) / 0.5), 3), min(int((y + 1) / 0.5), 3)
        u, w = (x - grid[i]) / 0.5, (y - grid[j]) / 0.5
        bilinear = ((1 - u) * (1 - w) * table[i, j] + u * (1 - w) * table[i + 1, j]
                    + (1 - u) * w * table[i, j + 1] + u * w * table[i + 1, j + 1])
        value = fuzzy_switch(x, y)
        assert value == pytest.approx(bilinear, abs=1e-14)
        assert -1.0 <= value <= 1.0
        assert fuzzy_switch(-x, -y) == pytest.approx(-value, abs=1e-15)
        assert fuzzy_switch(min(x + 0.01, 1.0), y) >= value - 1e-15
        assert fuzzy_switch(x, min(y + 0.01, 1.0)) >= value - 1e-15
    assert fuzzy_switch(0.0, 0.0) == 0.0
    for x in np.linspace(-1.0, 1.0, 21):
        assert fuzzy_switch(x, 0.0) == pytest.approx(x, abs=1e-15)


# -- scaling invariance of the sign law (SPEC 5) --------------------------------------------

def scaled(genes, joint, k):
    genes = list(genes)
    for index in (2 * joint, 2 * joint + 1, 6 + joint):
        genes[index] *= k
    return tuple(genes)


@pytest.mark.parametrize('k', [1e-3, 0.37, 3.0, 41.0, 1e3])
@pytest.mark.parametrize('joint', [0, 1, 2])
def test_sign_law_is_invariant_to_scaling_a_joints_gains(joint, k):
    base = ControllerConfig(TABLE2)
    other = ControllerConfig(scaled(TABLE2, joint, k))
    xs, ts = random_states(4)
    for x, t in zip(xs, ts):
        np.testing.assert_allclose(step(other, t, x)[0], step(base, t, x)[0], rtol=1e-12,
                                   atol=1e-9)


def test_boundary_layer_breaks_the_scaling_invariance():
    """The flat directions are a property of sign(s): sat(s/φ) sees the scale of s."""
    x, t = np.array([0.9, 0.95, 1.02, 0.1, -0.2, 0.05]), 0.0
    base = ControllerConfig(CONVENTIONAL, boundary_layer=0.5)
    other = ControllerConfig(scaled(CONVENTIONAL, 0, 0.01), boundary_layer=0.5)
    assert abs(step(other, t, x)[0, 0] - step(base, t, x)[0, 0]) > 1.0


# -- the validated gains object ---------------------------------------------------------------

@pytest.mark.parametrize('name', sorted(PRESETS))
def test_presets_are_valid(name):
    config = PRESETS[name]
    assert validate_genes(config.genes) == []
    assert config.gene_array().shape == (9,)
    assert GENE_NAMES == ('c1', 'c2', 'c3', 'c4', 'c5', 'c6', 'lambda1', 'lambda2', 'lambda3')


def with_gene(name, value):
    genes = list(CONVENTIONAL)
    genes[GENE_NAMES.index(name)] = value
    return genes


@pytest.mark.parametrize('genes, reason', [
    (with_gene('c2', 0.0), 'c2 (b1, the ė weight) must be > 0, got 0.0'),
    (with_gene('c4', -1.0), 'c4 (b2, the ė weight) must be > 0, got -1.0'),
    (with_gene('c6', -1e-9), 'c6 (b3, the ė weight) must be > 0, got -1e-09'),
    (with_gene('lambda2', -1.0), 'lambda2 must be >= 0, got -1.0'),
    (with_gene('c1', math.nan), 'c1 must be finite, got nan'),
    (with_gene('c6', math.nan), 'c6 must be finite, got nan'),
    (with_gene('lambda3', math.inf), 'lambda3 must be finite, got inf'),
    (with_gene('c3', -math.inf), 'c3 must be finite, got -inf'),
    (CONVENTIONAL[:8], 'a gain set has 9 values c1..c6, lambda1..lambda3, got shape (8,)'),
])
def test_invalid_gains_are_refused_naming_the_gene(genes, reason):
    with pytest.raises(ValueError) as raised:
        ControllerConfig(genes)
    assert reason in str(raised.value)
    assert validate_genes(genes) == [reason]


@pytest.mark.parametrize('kwargs, reason', [
    (dict(law='pid'), "law must be one of ['fuzzy_smc', 'smc'], got 'pid'"),
    (dict(boundary_layer=-0.1), 'boundary_layer must be finite and >= 0, got -0.1'),
    (dict(boundary_layer=math.nan), 'boundary_layer must be finite and >= 0, got nan'),
    (dict(phi_s=0.0), 'fuzzy.phi_s must be finite and > 0, got 0.0'),
    (dict(phi_r=math.inf), 'fuzzy.phi_r must be finite and > 0, got inf'),
    (dict(torque_limit=(0.0, 1.0, 1.0)), 'torque_limit must be 3 values > 0'),
    (dict(torque_limit=(1.0, math.nan, 1.0)), 'torque_limit must be 3 values > 0'),
    (dict(torque_limit=(1.0, 1.0)), 'torque_limit must be 3 values > 0'),
])
def test_invalid_settings_are_refused_with_the_reason(kwargs, reason):
    with pytest.raises(ValueError) as raised:
        ControllerConfig(CONVENTIONAL, **kwargs)
    assert reason in str(raised.value)


def test_every_problem_is_reported_at_once():
    genes = with_gene('c2', 0.0)
    genes[GENE_NAMES.index('lambda1')] = -2.0
    with pytest.raises(ValueError) as raised:
        ControllerConfig(genes, law='bang_bang')
    reasons = str(raised.value).split('; ')
    assert len(reasons) == 3
    assert reasons[0].startswith('c2') and reasons[1].startswith('lambda1')
    assert reasons[2].startswith('law')


def test_edge_values_are_accepted():
    """λ = 0 (no switching), tiny b, infinite torque limit, boundary layer 0 (sign)."""
    genes = with_gene('lambda1', 0.0)
    genes[1] = 1e-12
    config = ControllerConfig(genes, torque_limit=(math.inf, 1.0, 2.0))
    assert config.genes[1] == 1e-12 and config.genes[6] == 0.0
    np.testing.assert_array_equal(config.settings_array(),
                                  [0.0, 0.0, 0.05, 500.0, math.inf, 1.0, 2.0])
