"""Physics of the `lagrange` plant (SPEC 1.1): identities of M, C, G, F and the dynamics.
(The printed `paper` model of SPEC 1.2 is test_paper_dynamics'.)

    M(q) q̈ + C(q, q̇) q̇ + F(q̇) + G(q) = τ − f_ext

The checks do not trust the hand-written C: it is rebuilt from M by finite differences of the
Christoffel symbols. (Ṁ − 2C skew-symmetric along the trajectories the plant's integrator
produces is cyl_arm_sim/test/test_integrator.py's.)
"""

import dataclasses

import numpy as np
import pytest

from cyl_arm_model.dynamics import acceleration
from cyl_arm_model.dynamics import C
from cyl_arm_model.dynamics import coriolis_vector
from cyl_arm_model.dynamics import F
from cyl_arm_model.dynamics import forward_dynamics
from cyl_arm_model.dynamics import G
from cyl_arm_model.dynamics import inverse_dynamics
from cyl_arm_model.dynamics import kinetic_energy
from cyl_arm_model.dynamics import M
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_model.dynamics import potential_energy
from cyl_arm_model.dynamics import RCOND_SINGULAR
from cyl_arm_model.dynamics import rigid_body_torque
from cyl_arm_model.dynamics import solve3


# The paper's arm, a heavier and lighter variant, and one with friction: identities must hold
# for every valid parameter set, not only the default.
PARAMS = {
    'paper_table1': PlantParams(),
    'heavy_radial': PlantParams(m2=3.0, m3=80.0, I1=0.2),
    'friction': PlantParams(friction=(1.5, 20.0, 4.0)),
    'light': PlantParams(m1=1.0, m2=0.5, m3=0.25, I1=0.05, g=1.62),
}
N_STATES = 200


def random_states(seed, n=N_STATES):
    """(q, q̇, q̈) triples over the workspace: θ1 any angle, |q2| ≤ 1 m, |q3| ≤ 2 m."""
    rng = np.random.default_rng(seed)
    q = rng.uniform([-np.pi, -1.0, -2.0], [np.pi, 1.0, 2.0], size=(n, 3))
    qd = rng.uniform(-3.0, 3.0, size=(n, 3))
    qdd = rng.uniform(-20.0, 20.0, size=(n, 3))
    return q, qd, qdd


def dM_dq(q, p, eps=1e-6):
    """∂M/∂q_k by central differences: (3, 3, 3), index [k] for q_k."""
    out = np.empty((3, 3, 3))
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        out[k] = (M(q + step, p) - M(q - step, p)) / (2.0 * eps)
    return out


def christoffel_C(q, qd, p):
    """C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k from finite differences of M."""
    d = dM_dq(q, p)  # d[k, i, j] = ∂M_ij/∂q_k
    c = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                c[i, j] += 0.5 * (d[k, i, j] + d[j, i, k] - d[i, j, k]) * qd[k]
    return c


@pytest.fixture(params=sorted(PARAMS))
def params(request):
    return PARAMS[request.param]


def test_inertia_matches_spec_closed_form(params):
    p = params.as_array()
    for q in random_states(1)[0]:
        expected = np.diag([params.I1 + params.m3 * q[2] ** 2, params.m2 + params.m3, params.m3])
        np.testing.assert_allclose(M(q, p), expected, rtol=1e-15, atol=0.0)


def test_inertia_symmetric_positive_definite(params):
    p = params.as_array()
    for q in random_states(2)[0]:
        inertia = M(q, p)
        np.testing.assert_array_equal(inertia, inertia.T)
        assert np.linalg.eigvalsh(inertia).min() > 0.0
        np.linalg.cholesky(inertia)  # raises LinAlgError if not positive definite
        # The smallest eigenvalue is at least min(I1, m3, m2 + m3), whatever q3.
        assert np.linalg.eigvalsh(inertia).min() >= min(params.I1, params.m3,
                                                        params.m2 + params.m3) * (1 - 1e-15)


def test_gravity_and_friction_match_spec(params):
    p = params.as_array()
    q, qd, _ = random_states(3)
    for qi, qdi in zip(q, qd):
        np.testing.assert_array_equal(G(qi, p), [0.0, (params.m2 + params.m3) * params.g, 0.0])
        np.testing.assert_array_equal(F(qdi, p), np.array(params.friction) * qdi)


def test_coriolis_vector_matches_spec_formula(params):
    p = params.as_array()
    q, qd, _ = random_states(4)
    for qi, qdi in zip(q, qd):
        m3q3 = params.m3 * qi[2]
        expected = [2.0 * m3q3 * qdi[2] * qdi[0], 0.0, -m3q3 * qdi[0] ** 2]
        np.testing.assert_allclose(coriolis_vector(qi, qdi, p), expected, rtol=1e-15,
                                   atol=1e-15)


def test_c_times_qd_equals_coriolis_vector(params):
    p = params.as_array()
    q, qd, _ = random_states(5)
    for qi, qdi in zip(q, qd):
        np.testing.assert_allclose(C(qi, qdi, p) @ qdi, coriolis_vector(qi, qdi, p),
                                   rtol=1e-14, atol=1e-12)


def test_c_is_the_christoffel_matrix_of_m(params):
    """C is not just any factorisation of the Coriolis vector: it is the Christoffel one
    (which is what makes Ṁ − 2C skew-symmetric)."""
    p = params.as_array()
    q, qd, _ = random_states(6, n=50)
    for qi, qdi in zip(q, qd):
        np.testing.assert_allclose(C(qi, qdi, p), christoffel_C(qi, qdi, p), rtol=1e-7,
                                   atol=1e-7)


def test_inverse_forward_dynamics_round_trip(params):
    p = params.as_array()
    q, qd, qdd = random_states(7)
    zero = np.zeros(3)
    for qi, qdi, qddi in zip(q, qd, qdd):
        tau = inverse_dynamics(qi, qdi, qddi, p)
        back, ok = forward_dynamics(qi, qdi, tau, zero, p)
        assert ok
        np.testing.assert_allclose(back, qddi, rtol=1e-12, atol=1e-12)
        # and the other way round
        np.testing.assert_allclose(inverse_dynamics(qi, qdi, back, p), tau, rtol=1e-12,
                                   atol=1e-10)


def test_external_force_enters_with_minus_sign(params):
    """f_ext acts like a torque −f_ext: M q̈ + C q̇ + F + G = τ − f_ext."""
    p = params.as_array()
    q, qd, qdd = random_states(8, n=50)
    rng = np.random.default_rng(8)
    for qi, qdi, qddi in zip(q, qd, qdd):
        f_ext = rng.uniform(-100.0, 100.0, 3)
        tau = inverse_dynamics(qi, qdi, qddi, p) + f_ext
        np.testing.assert_allclose(forward_dynamics(qi, qdi, tau, f_ext, p)[0], qddi,
                                   rtol=1e-10, atol=1e-10)


def test_gravity_identity(params):
    """inverse_dynamics(q, 0, 0) = G(q): the torque that holds the arm still."""
    p = params.as_array()
    zero = np.zeros(3)
    for q in random_states(9)[0]:
        np.testing.assert_array_equal(inverse_dynamics(q, zero, zero, p), G(q, p))
        # holding that torque at rest, nothing accelerates
        qdd, ok = forward_dynamics(q, zero, G(q, p), zero, p)
        assert ok
        np.testing.assert_array_equal(qdd, zero)


def test_acceleration_equals_forward_dynamics(params):
    p = params.as_array()
    q, qd, _ = random_states(10)
    rng = np.random.default_rng(10)
    for qi, qdi in zip(q, qd):
        tau = rng.uniform(-500.0, 500.0, 3)
        f_ext = rng.uniform(-100.0, 100.0, 3)
        expected, ok = forward_dynamics(qi, qdi, tau, f_ext, p)
        *got, got_ok = acceleration(np.concatenate([qi, qdi]), tau, f_ext, p)
        assert got_ok == ok is True
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)


def test_rigid_body_torque_equals_inverse_dynamics_without_friction(params):
    p = dataclasses.replace(params, friction=(0.0, 0.0, 0.0)).as_array()
    q, qd, qdd = random_states(11)
    for qi, qdi, qddi in zip(q, qd, qdd):
        np.testing.assert_allclose(rigid_body_torque(np.concatenate([qi, qdi]), qddi, p),
                                   inverse_dynamics(qi, qdi, qddi, p), rtol=1e-13, atol=1e-12)


def test_rigid_body_torque_ignores_friction():
    """The controller's computed torque does not compensate F (SPEC 2)."""
    with_friction = PARAMS['friction'].as_array()
    without = PlantParams().as_array()
    x = np.array([0.2, 0.3, 0.4, 1.0, -2.0, 0.5])
    qdd = np.array([1.0, 2.0, 3.0])
    assert rigid_body_torque(x, qdd, with_friction) == rigid_body_torque(x, qdd, without)


def total_energy(q, qd, p):
    return kinetic_energy(q, qd, p) + potential_energy(q, p)


def test_energy_balance_of_forward_dynamics(params):
    """dE/dt = q̇ᵀ(τ − F(q̇) − f_ext) with E = ½ q̇ᵀ M q̇ + P(q): ties forward_dynamics to the
    energies (so C and G are consistent with the Lagrangian)."""
    p = params.as_array()
    q, qd, _ = random_states(12, n=50)
    rng = np.random.default_rng(12)
    eps = 1e-6
    for qi, qdi in zip(q, qd):
        tau = rng.uniform(-200.0, 200.0, 3)
        f_ext = rng.uniform(-50.0, 50.0, 3)
        qdd, ok = forward_dynamics(qi, qdi, tau, f_ext, p)
        assert ok

        ahead = total_energy(qi + eps * qdi, qdi + eps * qdd, p)
        behind = total_energy(qi - eps * qdi, qdi - eps * qdd, p)
        power = (ahead - behind) / (2.0 * eps)
        expected = qdi @ (tau - F(qdi, p) - f_ext)
        assert power == pytest.approx(expected, rel=1e-6, abs=1e-6)


def test_kinetic_energy_is_half_qd_m_qd(params):
    p = params.as_array()
    q, qd, _ = random_states(13)
    for qi, qdi in zip(q, qd):
        assert kinetic_energy(qi, qdi, p) == pytest.approx(0.5 * qdi @ M(qi, p) @ qdi,
                                                           rel=1e-14)
        assert potential_energy(qi, p) == (params.m2 + params.m3) * params.g * qi[1]


# -- the guarded solve (SPEC 1.2): near-singular or non-finite is reported, never used --------

def test_solve3_matches_numpy_and_its_rcond_is_the_1_norm_reciprocal_condition():
    rng = np.random.default_rng(20)
    for _ in range(200):
        a = rng.normal(size=(3, 3)) + 3.0 * np.eye(3) * rng.uniform(0.0, 1.0)
        b = rng.normal(size=3)
        x, rcond = solve3(a, b)
        if rcond < 1e-6:
            continue
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-9, atol=1e-10)
        assert rcond == pytest.approx(1.0 / np.linalg.cond(a, 1), rel=1e-9)


def test_solve3_inputs_are_not_modified():
    a = np.array([[0.0, 2.0, 1.0], [1.0, 0.0, 3.0], [4.0, 1.0, 0.0]])
    b = np.array([1.0, 2.0, 3.0])
    a_copy, b_copy = a.copy(), b.copy()
    x, _ = solve3(a, b)  # pivoting needed: a[0, 0] = 0
    np.testing.assert_array_equal(a, a_copy)
    np.testing.assert_array_equal(b, b_copy)
    np.testing.assert_allclose(a @ x, b, rtol=1e-14, atol=1e-14)


def near_singular(sigma_min, seed=21):
    """A dense 3×3 with singular values 1, 0.5, sigma_min (so rcond ≈ sigma_min)."""
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    v, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return u @ np.diag([1.0, 0.5, sigma_min]) @ v.T


@pytest.mark.parametrize('matrix', [
    np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]),  # rank 2
    np.zeros((3, 3)),
    np.diag([1.0, 1.0, 1e-12]),
    near_singular(1e-11),
    near_singular(1e-13),
], ids=['rank2', 'zero', 'diag_1e-12', 'dense_1e-11', 'dense_1e-13'])
def test_solve3_reports_near_singular_matrices(matrix):
    x, rcond = solve3(matrix, np.array([1.0, -2.0, 0.5]))
    assert not rcond >= RCOND_SINGULAR
    np.testing.assert_array_equal(x, np.zeros(3))  # no garbage solution is returned


def test_solve3_accepts_just_above_the_threshold():
    x, rcond = solve3(near_singular(1e-7), np.array([1.0, -2.0, 0.5]))
    assert rcond >= RCOND_SINGULAR
    assert np.all(np.isfinite(x))


def test_solve3_with_non_finite_matrix_is_reported():
    for bad in (np.nan, np.inf):
        a = np.eye(3)
        a[1, 2] = bad
        _, rcond = solve3(a, np.ones(3))
        assert not rcond >= RCOND_SINGULAR


# A valid lagrange parameter set on which M becomes near-singular inside the bounds of SPEC 1.3:
# rcond(M) = m3 / (I1 + m3·q3²) drops below 1e-9 for |q3| > 10 m.
SINGULAR_BEYOND_10M = PlantParams(m2=1e-4, m3=1e-4, I1=1e5 - 0.01)


def test_forward_dynamics_reports_singular_inertia_of_a_valid_plant():
    p = SINGULAR_BEYOND_10M.as_array()
    zero = np.zeros(3)
    qd = np.array([0.1, 0.0, 0.0])
    fine, ok = forward_dynamics(np.array([0.0, 0.0, 9.5]), qd, zero, zero, p)
    assert ok and np.all(np.isfinite(fine))
    _, ok = forward_dynamics(np.array([0.0, 0.0, 10.5]), qd, zero, zero, p)
    assert not ok
    *_, ok = acceleration(np.array([0.0, 0.0, 10.5, 0.1, 0.0, 0.0]), zero, zero, p)
    assert not ok


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_forward_dynamics_reports_non_finite_results(bad):
    p = PlantParams().as_array()
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([0.5, 0.0, -0.5])
    for vector in ('tau', 'f_ext', 'qd'):
        args = {'tau': np.zeros(3), 'f_ext': np.zeros(3), 'qd': qd.copy()}
        args[vector][0] = bad
        _, ok = forward_dynamics(q, args['qd'], args['tau'], args['f_ext'], p)
        assert not ok, vector
        *_, ok = acceleration(np.concatenate([q, args['qd']]), args['tau'], args['f_ext'], p)
        assert not ok, vector


# -- parameters -----------------------------------------------------------------------------

def test_default_parameters_are_the_papers():
    p = PlantParams()
    assert (p.m1, p.m2, p.m3, p.I1, p.g) == (36.367405, 12.632222, 23.735183, 1.0, 9.8)
    assert p.friction == (0.0, 0.0, 0.0)
    np.testing.assert_array_equal(p.as_array(),
                                  [36.367405, 12.632222, 23.735183, 1.0, 9.8, 0.0, 0.0, 0.0,
                                   0.0])  # the last entry: model code 0, `lagrange`


@pytest.mark.parametrize('field', ['m1', 'm2', 'm3', 'I1'])
@pytest.mark.parametrize('value', [0.0, -1.0, np.nan, np.inf])
def test_masses_and_inertia_must_be_finite_and_positive(field, value):
    with pytest.raises(ValueError, match=rf'^{field} must be finite and > 0'):
        PlantParams(**{field: value})


@pytest.mark.parametrize('value', [-9.8, np.nan, np.inf])
def test_gravity_must_be_finite_and_non_negative(value):
    with pytest.raises(ValueError, match=r'^g must be finite and >= 0'):
        PlantParams(g=value)


@pytest.mark.parametrize('friction', [(1.0, 2.0), (1.0, 2.0, 3.0, 4.0), (-1.0, 0.0, 0.0),
                                      (0.0, np.nan, 0.0), (0.0, 0.0, np.inf)])
def test_friction_must_be_three_finite_non_negative_values(friction):
    with pytest.raises(ValueError, match=r'^friction must be 3 finite values >= 0'):
        PlantParams(friction=friction)


def test_unknown_model_is_refused():
    with pytest.raises(ValueError,
                       match=r"model must be one of \('lagrange', 'paper'\), got 'rrr'"):
        PlantParams(model='rrr')


def test_parameters_are_frozen_and_friction_normalised():
    p = PlantParams(friction=[1, 2, 3])
    assert p.friction == (1.0, 2.0, 3.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m3 = 1.0


def test_scaled_plant():
    base = PlantParams(friction=(1.0, 2.0, 3.0))
    scaled = base.scaled(m2=2.0, m3=0.5, I1=1.5)
    assert (scaled.m1, scaled.m2, scaled.m3, scaled.I1) == (
        base.m1, 2.0 * base.m2, 0.5 * base.m3, 1.5 * base.I1)
    assert (scaled.g, scaled.friction, scaled.model) == (base.g, base.friction, base.model)
    with pytest.raises(ValueError, match='m3 must be finite and > 0'):
        base.scaled(m3=-1.0)
