"""Model `paper` (SPEC 1.2): the matrices of the paper's Section 5 as printed.

    τ = M(q)·q̈ + V(q)·[θ̇1², q̇2², q̇3²] + X(q)·[θ̇1q̇2, θ̇1q̇3, q̇2q̇3] + G (+ F + f_ext)

The printed entries are rebuilt here from SPEC 1.2 in plain numpy; the compiled functions must
match them, and the dynamics must be one model (forward of inverse is the identity, the
written-out hot-loop functions equal the generic ones). The integrator's guard that ends an
episode at their singularity is cyl_arm_sim/test/test_paper_singularity.py's.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from cyl_arm_model.dynamics import acceleration
from cyl_arm_model.dynamics import C
from cyl_arm_model.dynamics import coriolis_vector
from cyl_arm_model.dynamics import F
from cyl_arm_model.dynamics import forward_dynamics
from cyl_arm_model.dynamics import G
from cyl_arm_model.dynamics import inertia_det
from cyl_arm_model.dynamics import inertia_det_sign
from cyl_arm_model.dynamics import inverse_dynamics
from cyl_arm_model.dynamics import M
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_model.dynamics import rigid_body_torque
from cyl_arm_model.dynamics import solve3
from cyl_arm_model.dynamics import V
from cyl_arm_model.dynamics import X


PAPER = PlantParams(model='paper')
P = PAPER.as_array()
ZERO = np.zeros(3)


def printed(q, params=PAPER):
    """M, V, X and G of SPEC 1.2, entry by entry (I3 is the I1 parameter)."""
    s, c = math.sin(q[0]), math.cos(q[0])
    m1, m2, m3, i3, g = params.m1, params.m2, params.m3, params.I1, params.g
    q3 = q[2]
    inertia = np.array([[(4 * m1 * s - 4 * m2 * c) * q3 + i3, 0.0, (m1 + m2) * s * c * q3],
                        [0.0, m3, 0.0],
                        [m1 * s * c, 0.0, 2 * (m1 * s + m2 * c)]])
    squares = np.array([[(m1 * s - m2 * c) * q3, 0.0, -m1 * c + m2 * s],
                        [0.0, 0.0, 0.0],
                        [2 * q3 * (m1 * s - m2 * c), 0.0, 0.0]])
    cross = np.array([[0.0, -(m1 + m2) * s * c * q3, 0.0],
                      [0.0, 0.0, 0.0],
                      [0.0, -(m1 + m2) * s * c, 0.0]])
    return inertia, squares, cross, np.array([0.0, g * (m2 + m3), 0.0])


def velocity_products(qd):
    return (np.array([qd[0] ** 2, qd[1] ** 2, qd[2] ** 2]),
            np.array([qd[0] * qd[1], qd[0] * qd[2], qd[1] * qd[2]]))


def regular_states(seed, n=200):
    """(q, q̇, q̈) with θ1 any angle, |q2| ≤ 1, |q3| ≤ 2, keeping those where M is far from
    singular (rcond ≥ 1e-4), where the round trips are well conditioned."""
    rng = np.random.default_rng(seed)
    q = rng.uniform([-np.pi, -1.0, -2.0], [np.pi, 1.0, 2.0], size=(4 * n, 3))
    keep = [i for i in range(len(q)) if solve3(M(q[i], P), np.ones(3))[1] >= 1e-4][:n]
    assert len(keep) == n
    qd = rng.uniform(-3.0, 3.0, size=(n, 3))
    qdd = rng.uniform(-20.0, 20.0, size=(n, 3))
    return q[keep], qd, qdd


def test_matrices_are_the_printed_ones():
    q, qd, _ = regular_states(1)
    for qi, qdi in zip(q, qd):
        inertia, squares, cross, gravity = printed(qi)
        np.testing.assert_allclose(M(qi, P), inertia, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(V(qi, P), squares, rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(X(qi, P), cross, rtol=1e-14, atol=1e-13)
        np.testing.assert_array_equal(G(qi, P), gravity)
        sq, cr = velocity_products(qdi)
        np.testing.assert_allclose(coriolis_vector(qi, qdi, P), squares @ sq + cross @ cr,
                                   rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(C(qi, qdi, P) @ qdi, coriolis_vector(qi, qdi, P),
                                   rtol=1e-12, atol=1e-11)


def test_printed_inertia_is_not_symmetric_and_its_determinant_takes_both_signs():
    q = regular_states(2)[0]
    asymmetry = [abs(M(qi, P)[0, 2] - M(qi, P)[2, 0]) for qi in q]
    assert min(asymmetry) >= 0.0 and np.median(asymmetry) > 1.0
    inertia = M(np.array([0.5, 0.0, 0.5]), P)
    assert not np.array_equal(inertia, inertia.T)
    signs = {inertia_det_sign(qi, P) for qi in q}
    assert signs == {-1.0, 1.0}


def test_inertia_det_is_the_determinant():
    for qi in regular_states(3)[0]:
        assert inertia_det(qi, P) == pytest.approx(np.linalg.det(M(qi, P)), rel=1e-12)
        # closed form of SPEC 1.2: det M = m3·(M11·M33 − M13·M31)
        m = printed(qi)[0]
        assert inertia_det(qi, P) == pytest.approx(
            PAPER.m3 * (m[0, 0] * m[2, 2] - m[0, 2] * m[2, 0]), rel=1e-12)


def det_on_the_diagonal(r):
    """det M at θ1 = q3 = r (q2 does not enter)."""
    return inertia_det(np.array([r, 0.0, r]), P)


def test_det_along_theta1_equal_q3_changes_sign_exactly_three_times():
    r = np.linspace(-1.0, 1.0, 20_001)
    det = np.array([det_on_the_diagonal(v) for v in r])
    assert np.all(det != 0.0)
    changes = np.flatnonzero(np.sign(det[1:]) != np.sign(det[:-1]))
    assert len(changes) == 3
    roots = [brentq(det_on_the_diagonal, r[i], r[i + 1], xtol=1e-12) for i in changes]
    np.testing.assert_allclose(roots, [-0.359, 0.021, 0.339], atol=1e-3)
    assert det_on_the_diagonal(0.01) > 0.0  # the initial state's side (SPEC 2: q = 0.01)


def test_forward_and_inverse_dynamics_are_one_model():
    q, qd, qdd = regular_states(4)
    rng = np.random.default_rng(4)
    for qi, qdi, qddi in zip(q, qd, qdd):
        f_ext = rng.uniform(-100.0, 100.0, 3)
        tau = inverse_dynamics(qi, qdi, qddi, P) + f_ext
        back, ok = forward_dynamics(qi, qdi, tau, f_ext, P)
        assert ok
        np.testing.assert_allclose(back, qddi, rtol=1e-9, atol=1e-9)
        inertia, squares, cross, gravity = printed(qi)
        sq, cr = velocity_products(qdi)
        np.testing.assert_allclose(inertia @ qddi + squares @ sq + cross @ cr + gravity
                                   + F(qdi, P), tau - f_ext, rtol=1e-11, atol=1e-9)


def test_written_out_functions_equal_the_generic_ones():
    """What the hot loop and the controller run (acceleration, rigid_body_torque) is the
    printed model too."""
    friction = dataclasses.replace(PAPER, friction=(1.5, 20.0, 4.0)).as_array()
    q, qd, qdd = regular_states(5)
    rng = np.random.default_rng(5)
    for qi, qdi, qddi in zip(q, qd, qdd):
        x = np.concatenate([qi, qdi])
        tau, f_ext = rng.uniform(-500.0, 500.0, 3), rng.uniform(-100.0, 100.0, 3)
        expected, ok = forward_dynamics(qi, qdi, tau, f_ext, friction)
        *got, got_ok = acceleration(x, tau, f_ext, friction)
        assert got_ok == ok is True
        np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(rigid_body_torque(x, qddi, P),
                                   inverse_dynamics(qi, qdi, qddi, P), rtol=1e-13, atol=1e-11)
        assert rigid_body_torque(x, qddi, friction) == rigid_body_torque(x, qddi, P)
