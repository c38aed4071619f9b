"""Rigid-body dynamics of the 3-DOF cylindrical (RPP) manipulator.

    M(q) q̈ + C(q, q̇) q̇ + F(q̇) + G(q) = τ − f_ext

q = [θ1, q2, q3]: θ1 revolute about the vertical axis (rad), q2 prismatic vertical (m), q3
prismatic radial (m). τ and f_ext are [N·m, N, N]. All vectors have shape (3,), M and C (3, 3).

Model `lagrange` (SPEC 1.1), from L = K − P with the column's inertia I1 and the radial
link's mass m3 at radius q3:
    M(q) = diag(I1 + m3·q3², m2 + m3, m3)
    C(q, q̇) q̇ = [2·m3·q3·q̇3·θ̇1, 0, −m3·q3·θ̇1²]
    G(q) = [0, (m2 + m3)·g, 0],   F(q̇) = Fv ⊙ q̇
m1 does not enter: the column rotates but does not translate.

Model `paper` (SPEC 1.2): the matrices of the paper's Section 5 exactly as printed, with
s = sin θ1, c = cos θ1, I3 = the I1 parameter:
    τ = M(q)·q̈ + V(q)·[θ̇1², q̇2², q̇3²] + X(q)·[θ̇1q̇2, θ̇1q̇3, q̇2q̇3] + G (+ F + f_ext)
    M = [[(4·m1·s − 4·m2·c)·q3 + I3, 0, (m1 + m2)·s·c·q3], [0, m3, 0],
         [m1·s·c, 0, 2·(m1·s + m2·c)]]
    V = [[(m1·s − m2·c)·q3, 0, −m1·c + m2·s], [0, 0, 0], [2·q3·(m1·s − m2·c), 0, 0]]
    X = [[0, −(m1 + m2)·s·c·q3, 0], [0, 0, 0], [0, −(m1 + m2)·s·c, 0]]
Here C(q, q̇) q̇ stands for V·q̇² + X·(cross products). This M is not symmetric and is
indefinite: det M = m3·(M11·M33 − M13·M31) changes sign on the paper's own reference, so the
integrator's guard (rcond, finite solve, the sign of det M) ends such episodes.

The functions are numba-compiled and take the parameters packed as a float array
(`PlantParams.as_array()`, the last entry the model's code), so that the simulator node, the
controller's nominal model and the in-process twin run the very same machine code. The
functions branch on the code (the integrator picks `lagrange_acceleration` or
`printed_acceleration` once per control period); the `lagrange` arithmetic is unchanged.
"""

from dataclasses import dataclass
import math

import numba
import numpy as np


# Indices into the packed parameter array.
M1, M2, M3, I1, GRAVITY, FV1, FV2, FV3, MODEL = range(9)
N_PARAMS = 9

MODELS = ('lagrange', 'paper')
LAGRANGE, PAPER = 0.0, 1.0  # model codes in p[MODEL]
# Below this reciprocal condition number M is treated as singular (SPEC 1.2).
RCOND_SINGULAR = 1e-9

# error_model='numpy': a float division by zero gives inf/nan (caught by the guards) instead
# of a Python exception, which also keeps the hot loops branch-free.
jit = numba.njit(cache=True, nogil=True, error_model='numpy')


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the arm (paper Table 1); validated on construction."""

    m1: float = 36.367405
    m2: float = 12.632222
    m3: float = 23.735183
    I1: float = 1.0
    g: float = 9.8
    friction: tuple = (0.0, 0.0, 0.0)
    model: str = 'lagrange'

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")
        for name in ('m1', 'm2', 'm3', 'I1'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        if not (math.isfinite(self.g) and self.g >= 0.0):
            raise ValueError(f'g must be finite and >= 0, got {self.g!r}')
        friction = tuple(float(v) for v in self.friction)
        if len(friction) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in friction):
            raise ValueError(f'friction must be 3 finite values >= 0, got {self.friction!r}')
        object.__setattr__(self, 'friction', friction)

    def scaled(self, m1=1.0, m2=1.0, m3=1.0, I1=1.0):
        """The same arm with masses/inertia scaled: a plant that differs from its nominal."""
        return PlantParams(self.m1 * m1, self.m2 * m2, self.m3 * m3, self.I1 * I1, self.g,
                           self.friction, self.model)

    def as_array(self):
        return np.array([self.m1, self.m2, self.m3, self.I1, self.g, *self.friction,
                         MODELS.index(self.model)], dtype=float)


@jit
def _printed_inertia(theta1, q3, p):
    """The four entries of the printed M that are not constant: (M11, M13, M31, M33)."""
    s, c = math.sin(theta1), math.cos(theta1)
    m1, m2 = p[M1], p[M2]
    return ((4.0 * m1 * s - 4.0 * m2 * c) * q3 + p[I1], (m1 + m2) * s * c * q3, m1 * s * c,
            2.0 * (m1 * s + m2 * c))


@jit
def _printed_velocity_terms(theta1, q3, theta1_dot, q3_dot, p):
    """Rows 1 and 3 of V·[θ̇1², q̇2², q̇3²] + X·[θ̇1q̇2, θ̇1q̇3, q̇2q̇3] (row 2 is zero)."""
    s, c = math.sin(theta1), math.cos(theta1)
    m1, m2 = p[M1], p[M2]
    v11 = (m1 * s - m2 * c) * q3
    x12 = -(m1 + m2) * s * c
    row0 = (v11 * theta1_dot * theta1_dot + (-m1 * c + m2 * s) * q3_dot * q3_dot
            + x12 * q3 * theta1_dot * q3_dot)
    row2 = 2.0 * v11 * theta1_dot * theta1_dot + x12 * theta1_dot * q3_dot
    return row0, row2


@jit
def M(q, p):
    """Inertia matrix M(q): `lagrange` symmetric positive definite, `paper` as printed."""
    out = np.zeros((3, 3))
    if p[MODEL] == PAPER:
        out[0, 0], out[0, 2], out[2, 0], out[2, 2] = _printed_inertia(q[0], q[2], p)
        out[1, 1] = p[M3]
        return out
    out[0, 0] = p[I1] + p[M3] * q[2] * q[2]
    out[1, 1] = p[M2] + p[M3]
    out[2, 2] = p[M3]
    return out


@jit
def V(q, p):
    """The printed matrix of the squared velocities [θ̇1², q̇2², q̇3²] (model `paper`)."""
    s, c = math.sin(q[0]), math.cos(q[0])
    m1, m2 = p[M1], p[M2]
    out = np.zeros((3, 3))
    out[0, 0] = (m1 * s - m2 * c) * q[2]
    out[0, 2] = -m1 * c + m2 * s
    out[2, 0] = 2.0 * q[2] * (m1 * s - m2 * c)
    return out


@jit
def X(q, p):
    """The printed matrix of the cross products [θ̇1q̇2, θ̇1q̇3, q̇2q̇3] (model `paper`)."""
    s, c = math.sin(q[0]), math.cos(q[0])
    out = np.zeros((3, 3))
    out[0, 1] = -(p[M1] + p[M2]) * s * c * q[2]
    out[2, 1] = -(p[M1] + p[M2]) * s * c
    return out


@jit
def inertia_det(q, p):
    """det M(q), in closed form (q may also be a state [q, q̇])."""
    if p[MODEL] == PAPER:
        m11, m13, m31, m33 = _printed_inertia(q[0], q[2], p)
        return p[M3] * (m11 * m33 - m13 * m31)
    return (p[I1] + p[M3] * q[2] * q[2]) * (p[M2] + p[M3]) * p[M3]


@jit
def inertia_det_sign(q, p):
    """+1 or −1, the sign of det M(q); 0 where it is zero or not finite. Along a continuous
    path the sign cannot change without passing through a singular M (SPEC 1.2)."""
    det = inertia_det(q, p)
    return 1.0 if det > 0.0 else (-1.0 if det < 0.0 else 0.0)


@jit
def C(q, qd, p):
    """Coriolis/centrifugal matrix. `lagrange`: from the Christoffel symbols (Ṁ − 2C is
    skew-symmetric). `paper`: the printed V and X arranged so that C q̇ = V·q̇² + X·(q̇ cross
    products), which is not a Christoffel matrix (the printed M is not symmetric)."""
    out = np.zeros((3, 3))
    if p[MODEL] == PAPER:
        v, x = V(q, p), X(q, p)
        for i in range(3):
            out[i, 0] = v[i, 0] * qd[0] + x[i, 0] * qd[1] + x[i, 1] * qd[2]
            out[i, 1] = v[i, 1] * qd[1] + x[i, 2] * qd[2]
            out[i, 2] = v[i, 2] * qd[2]
        return out
    m3q3 = p[M3] * q[2]
    out[0, 0] = m3q3 * qd[2]
    out[0, 2] = m3q3 * qd[0]
    out[2, 0] = -m3q3 * qd[0]
    return out


@jit
def coriolis_vector(q, qd, p):
    """C(q, q̇) q̇, written out (what the integrator and the controller use)."""
    if p[MODEL] == PAPER:
        row0, row2 = _printed_velocity_terms(q[0], q[2], qd[0], qd[2], p)
        return np.array([row0, 0.0, row2])
    m3q3 = p[M3] * q[2]
    return np.array([2.0 * m3q3 * qd[2] * qd[0], 0.0, -m3q3 * qd[0] * qd[0]])


@jit
def G(q, p):
    """Gravity vector: only the vertical joint q2 carries weight (as printed, too)."""
    return np.array([0.0, (p[M2] + p[M3]) * p[GRAVITY], 0.0])


@jit
def F(qd, p):
    """Viscous friction Fv ⊙ q̇."""
    return np.array([p[FV1] * qd[0], p[FV2] * qd[1], p[FV3] * qd[2]])


@jit
def solve3(A, b):
    """Solve A x = b for a 3×3 A by Gaussian elimination with partial pivoting.

    Returns (x, rcond) with rcond the reciprocal 1-norm condition number (from the adjugate);
    x is only meaningful when rcond >= RCOND_SINGULAR and everything is finite.
    """
    cof = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            r0, r1 = (i + 1) % 3, (i + 2) % 3
            c0, c1 = (j + 1) % 3, (j + 2) % 3
            cof[i, j] = A[r0, c0] * A[r1, c1] - A[r0, c1] * A[r1, c0]
    det = A[0, 0] * cof[0, 0] + A[0, 1] * cof[0, 1] + A[0, 2] * cof[0, 2]
    norm_a = 0.0
    norm_adj = 0.0
    for j in range(3):
        norm_a = max(norm_a, abs(A[0, j]) + abs(A[1, j]) + abs(A[2, j]))
        norm_adj = max(norm_adj, abs(cof[j, 0]) + abs(cof[j, 1]) + abs(cof[j, 2]))
    denominator = norm_a * norm_adj
    rcond = abs(det) / denominator if denominator > 0.0 else 0.0
    x = np.zeros(3)
    if not (rcond >= RCOND_SINGULAR):
        return x, rcond
    a = A.copy()
    y = b.copy()
    for k in range(3):
        pivot = k
        for i in range(k + 1, 3):
            if abs(a[i, k]) > abs(a[pivot, k]):
                pivot = i
        if pivot != k:
            for j in range(3):
                a[k, j], a[pivot, j] = a[pivot, j], a[k, j]
            y[k], y[pivot] = y[pivot], y[k]
        for i in range(k + 1, 3):
            factor = a[i, k] / a[k, k]
            if factor != 0.0:
                for j in range(k, 3):
                    a[i, j] -= factor * a[k, j]
                y[i] -= factor * y[k]
    for i in range(2, -1, -1):
        acc = y[i]
        for j in range(i + 1, 3):
            acc -= a[i, j] * x[j]
        x[i] = acc / a[i, i]
    return x, rcond


@jit
def forward_dynamics(q, qd, tau, f_ext, p):
    """q̈ = M⁻¹ (τ − f_ext − C q̇ − F − G), by a guarded solve.

    Returns (q̈, ok); ok is False when M is near-singular or the solve is not finite.
    """
    rhs = tau - f_ext - coriolis_vector(q, qd, p) - F(qd, p) - G(q, p)
    qdd, rcond = solve3(M(q, p), rhs)
    ok = rcond >= RCOND_SINGULAR and np.isfinite(qdd).all()
    return qdd, ok


@jit
def inverse_dynamics(q, qd, qdd, p):
    """τ that produces q̈ with f_ext = 0: M q̈ + C q̇ + F + G."""
    return M(q, p) @ qdd + coriolis_vector(q, qd, p) + F(qd, p) + G(q, p)


@jit
def printed_acceleration(x, tau, f_ext, p):
    """forward_dynamics of `paper` at the state x = [q, q̇], written out for the hot loop
    (nothing allocated). Returns (q̈1, q̈2, q̈3, det M, ok).

    The printed M is [[a, 0, b], [0, m3, 0], [d, 0, e]]:
    its adjugate is [[m3·e, 0, −m3·b], [0, ae − bd, 0], [−m3·d, 0, m3·a]], which gives solve3's
    reciprocal 1-norm condition number in closed form, and the solve is q̈2 = r2/m3 and a 2×2
    elimination with partial pivoting."""
    a, b, d, e = _printed_inertia(x[0], x[2], p)
    m = p[M3]
    row0, row2 = _printed_velocity_terms(x[0], x[2], x[3], x[5], p)
    r0 = tau[0] - f_ext[0] - row0 - p[FV1] * x[3]
    r1 = tau[1] - f_ext[1] - p[FV2] * x[4] - (p[M2] + p[M3]) * p[GRAVITY]
    r2 = tau[2] - f_ext[2] - row2 - p[FV3] * x[5]
    block = a * e - b * d
    norm_a = max(abs(a) + abs(d), m, abs(b) + abs(e))
    norm_adj = max(m * (abs(e) + abs(d)), abs(block), m * (abs(b) + abs(a)))
    denominator = norm_a * norm_adj
    det = m * block
    rcond = abs(det) / denominator if denominator > 0.0 else 0.0
    if not (rcond >= RCOND_SINGULAR):
        return 0.0, 0.0, 0.0, det, False
    if abs(d) > abs(a):
        a, b, r0, d, e, r2 = d, e, r2, a, b, r0
    factor = d / a
    a2 = (r2 - factor * r0) / (e - factor * b)
    a0 = (r0 - b * a2) / a
    a1 = r1 / m
    return a0, a1, a2, det, math.isfinite(a0 + a1 + a2)


@jit
def lagrange_acceleration(x, tau, f_ext, p):
    """forward_dynamics of `lagrange` at the state x = [q, q̇], written out for the hot loop
    (no temporaries, no array views). Returns (q̈1, q̈2, q̈3, det M, ok).

    M is diagonal, so its reciprocal condition number is min(M_ii) / max(M_ii).
    """
    m3q3 = p[M3] * x[2]
    m11 = p[I1] + m3q3 * x[2]
    m22 = p[M2] + p[M3]
    m33 = p[M3]
    rhs0 = tau[0] - f_ext[0] - 2.0 * m3q3 * x[5] * x[3] - p[FV1] * x[3]
    rhs1 = tau[1] - f_ext[1] - p[FV2] * x[4] - (p[M2] + p[M3]) * p[GRAVITY]
    rhs2 = tau[2] - f_ext[2] + m3q3 * x[3] * x[3] - p[FV3] * x[5]
    a0, a1, a2 = rhs0 / m11, rhs1 / m22, rhs2 / m33
    rcond = min(m11, m22, m33) / max(m11, m22, m33)
    ok = rcond >= RCOND_SINGULAR and math.isfinite(a0 + a1 + a2)
    return a0, a1, a2, m11 * m22 * m33, ok


@jit
def acceleration(x, tau, f_ext, p):
    """forward_dynamics at the state x = [q, q̇] by the model's written-out function.
    Returns (q̈1, q̈2, q̈3, ok). (The integrator picks the function once per period.)"""
    if p[MODEL] == PAPER:
        a0, a1, a2, _, ok = printed_acceleration(x, tau, f_ext, p)
    else:
        a0, a1, a2, _, ok = lagrange_acceleration(x, tau, f_ext, p)
    return a0, a1, a2, ok


@jit
def rigid_body_torque(x, qdd, p):
    """M q̈ + C q̇ + G at the state x = [q, q̇], written out (no friction): the computed-torque
    term of the controller's nominal model. Returns a 3-tuple; equals inverse_dynamics with
    Fv = 0."""
    return rigid_body_torque_of(x, qdd[0], qdd[1], qdd[2], p)


@jit
def rigid_body_torque_of(x, qdd0, qdd1, qdd2, p):
    """rigid_body_torque with q̈ given as three numbers (no array view in the control loop)."""
    if p[MODEL] == PAPER:
        m11, m13, m31, m33 = _printed_inertia(x[0], x[2], p)
        row0, row2 = _printed_velocity_terms(x[0], x[2], x[3], x[5], p)
        return (m11 * qdd0 + m13 * qdd2 + row0,
                p[M3] * qdd1 + (p[M2] + p[M3]) * p[GRAVITY],
                m31 * qdd0 + m33 * qdd2 + row2)
    m3q3 = p[M3] * x[2]
    tau0 = (p[I1] + m3q3 * x[2]) * qdd0 + 2.0 * m3q3 * x[5] * x[3]
    tau1 = (p[M2] + p[M3]) * qdd1 + (p[M2] + p[M3]) * p[GRAVITY]
    tau2 = p[M3] * qdd2 - m3q3 * x[3] * x[3]
    return tau0, tau1, tau2


@jit
def kinetic_energy(q, qd, p):
    return 0.5 * qd @ (M(q, p) @ qd)


@jit
def potential_energy(q, p):
    return (p[M2] + p[M3]) * p[GRAVITY] * q[1]
