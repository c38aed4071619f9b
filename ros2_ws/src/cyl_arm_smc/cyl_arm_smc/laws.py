"""Sliding-mode control laws of SPEC 2, computed the same way by the node and the twin.

Per joint i, with e = q_d − q and ė = q̇_d − q̇:
    s_i = a_i·e_i + b_i·ė_i                                  sliding surface (paper eq. 5)
    ṡ_i = −λ_i·sw(s_i)                                       reaching law (paper eq. 8)
    v_i = q̈d_i + (a_i/b_i)·ė_i + (λ_i/b_i)·sw(s_i)
    τ = M̂(q)·v + Ĉ(q, q̇)·q̇ + Ĝ(q)                        computed torque on the nominal model
which realises the reaching law exactly when the nominal model is the plant (the paper's
eq. 9 is garbled in print). Friction is not compensated.

Switching terms sw(s): `smc` sign(s) (sign(0) = 0); `smc` with boundary layer φ > 0
sat(s/φ); `fuzzy_smc` a zero-order Sugeno system of x = sat(s/Φs) and y = sat(ṡ/Φr), ṡ by a
backward difference over the control period (0 at the first step).

Gains are rows [c1 … c6, λ1 … λ3] with (a_i, b_i) = (c_{2i−1}, c_{2i}); settings are
[law, boundary_layer, Φs, Φr, τmax1, τmax2, τmax3] (τmax = inf for no limit). Both are float
arrays so that a population of controllers is a (n, 9) array.
"""

from dataclasses import dataclass
from dataclasses import field
import math

import numba
import numpy as np

from cyl_arm_model.dynamics import jit
from cyl_arm_model.dynamics import rigid_body_torque_of
from cyl_arm_smc.reference import joint_reference


LAWS = {'smc': 0, 'fuzzy_smc': 1}
GENE_NAMES = ('c1', 'c2', 'c3', 'c4', 'c5', 'c6', 'lambda1', 'lambda2', 'lambda3')
N_GENES = 9
N_SETTINGS = 7  # entries of a settings row (module docstring)
# Controller state between steps: [s1, s2, s3, t_prev, has_prev].
N_STATE = 5
# Rows of a control step's output.
TAU, SURFACE, ERROR, REFERENCE, ACCELERATION = range(5)


def validate_genes(genes):
    """Reasons why a gain set is not a valid controller (empty list when it is)."""
    genes = np.asarray(genes, dtype=float)
    if genes.shape != (N_GENES,):
        return [f'a gain set has {N_GENES} values c1..c6, lambda1..lambda3, '
                f'got shape {genes.shape}']
    problems = []
    for name, value in zip(GENE_NAMES, genes):
        if not math.isfinite(value):
            problems.append(f'{name} must be finite, got {value}')
    for joint in range(3):
        b_name, b = GENE_NAMES[2 * joint + 1], genes[2 * joint + 1]
        if math.isfinite(b) and b <= 0.0:
            problems.append(f'{b_name} (b{joint + 1}, the ė weight) must be > 0, got {b}')
        lam_name, lam = GENE_NAMES[6 + joint], genes[6 + joint]
        if math.isfinite(lam) and lam < 0.0:
            problems.append(f'{lam_name} must be >= 0, got {lam}')
    return problems


@dataclass(frozen=True)
class ControllerConfig:
    """A validated controller: gains, law and its settings, optional torque limits."""

    genes: tuple
    law: str = 'smc'
    boundary_layer: float = 0.0
    phi_s: float = 0.05
    phi_r: float = 500.0
    torque_limit: tuple = field(default=(math.inf, math.inf, math.inf))

    def __post_init__(self):
        problems = validate_genes(self.genes)
        if self.law not in LAWS:
            problems.append(f"law must be one of {sorted(LAWS)}, got {self.law!r}")
        if not (math.isfinite(self.boundary_layer) and self.boundary_layer >= 0.0):
            problems.append(f'boundary_layer must be finite and >= 0, got {self.boundary_layer}')
        for name in ('phi_s', 'phi_r'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                problems.append(f'fuzzy.{name} must be finite and > 0, got {value}')
        limit = tuple(float(v) for v in self.torque_limit)
        if len(limit) != 3 or not all(v > 0.0 and not math.isnan(v) for v in limit):
            problems.append(f'torque_limit must be 3 values > 0 (inf: none), got {limit}')
        if problems:
            raise ValueError('; '.join(problems))
        object.__setattr__(self, 'genes', tuple(float(v) for v in self.genes))
        object.__setattr__(self, 'torque_limit', limit)

    def gene_array(self):
        return np.array(self.genes)

    def settings_array(self):
        return np.array([LAWS[self.law], self.boundary_layer, self.phi_s, self.phi_r,
                         *self.torque_limit])


def new_state():
    return np.zeros(N_STATE)


@jit
def _sat(x):
    return min(1.0, max(-1.0, x))


@jit
def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@jit
def _membership(x, centre):
    """Triangular set of half-width 0.5 at `centre` (the five sets partition [−1, 1])."""
    return max(0.0, 1.0 - abs(x - centre) / 0.5)


@jit
def fuzzy_switch(x, y):
    """Zero-order Sugeno output for x, y in [−1, 1]: rule (m, n) gives clip((m + n)/2, ±1),
    product t-norm, weighted-average defuzzification."""
    numerator = 0.0
    denominator = 0.0
    for m in range(-2, 3):
        mu_x = _membership(x, 0.5 * m)
        if mu_x == 0.0:
            continue
        for n in range(-2, 3):
            weight = mu_x * _membership(y, 0.5 * n)
            numerator += weight * _sat(0.5 * (m + n))
            denominator += weight
    return numerator / denominator if denominator > 0.0 else 0.0


@jit
def switching_term(s, s_dot, settings):
    """sw(s) of one joint for the law in `settings`."""
    if int(settings[0]) == 1:
        return fuzzy_switch(_sat(s / settings[2]), _sat(s_dot / settings[3]))
    if settings[1] > 0.0:
        return _sat(s / settings[1])
    return _sign(s)


@jit
def control(t, x, genes, settings, reference, nominal, state, out):
    """One control step: fills out (5, 3) = [τ, s, e, q_d, v] and updates the controller state.

    t is the sample time (s), x = [q, q̇] the measured state, `reference` the (3, 5) table,
    `nominal` the controller's model parameters (cyl_arm_model.dynamics), `state` the (5,) memory
    of the previous step (for ṡ); a time that goes back (an episode reset) clears it.
    """
    desired = np.empty((1, 3, 3))
    for i in range(3):
        desired[0, i, 0], desired[0, i, 1], desired[0, i, 2] = joint_reference(t, reference[i])
    control_step(t, x, genes, gain_ratios(genes), settings, desired, 0, nominal, state, out)


@jit
def gain_ratios(genes):
    """[a_i/b_i, λ_i/b_i] of the three joints (6,): what `control_step` needs of the gains
    besides a and b, computed once per gain set by the twin (per step by `control`)."""
    ratios = np.empty(6)
    for i in range(3):
        ratios[i] = genes[2 * i] / genes[2 * i + 1]
        ratios[3 + i] = genes[6 + i] / genes[2 * i + 1]
    return ratios


@jit
def tabulate_reference(reference, period_ns, steps):
    """(q_d, q̇_d, q̈_d) of each joint at t_k = k·Δ, k < steps: (steps, 3, 3), the values
    `control` computes at those times (the twin tabulates them once per scenario)."""
    table = np.empty((steps, 3, 3))
    for k in range(steps):
        t = (k * period_ns) / 1e9
        for i in range(3):
            table[k, i, 0], table[k, i, 1], table[k, i, 2] = joint_reference(t, reference[i])
    return table


_inline = numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')


@_inline
def _joint_control(i, has_prev, dt, x, genes, ratios, settings, desired, k, s_previous):
    """(s, e, v) of joint i (see the module docstring); ṡ only for the fuzzy law, the one
    that reads it."""
    a, b = genes[2 * i], genes[2 * i + 1]
    e = desired[k, i, 0] - x[i]
    e_dot = desired[k, i, 1] - x[3 + i]
    s = a * e + b * e_dot
    s_dot = (s - s_previous) / dt if has_prev and int(settings[0]) == 1 else 0.0
    v = desired[k, i, 2] + ratios[i] * e_dot + ratios[3 + i] * switching_term(s, s_dot, settings)
    return s, e, v


@_inline
def control_law(t, x, genes, ratios, settings, desired, k, nominal, s_previous, t_previous,
                has_memory):
    """The control step on tuples, the arithmetic the node and the twin share: returns
    (τ, s, e, v), each a 3-tuple, for the state x (6 floats) at t, the reference desired[k]
    (3, 3) = per joint (q_d, q̇_d, q̈_d) of a table (`tabulate_reference`) and the gains'
    ratios from `gain_ratios`. s_previous (3-tuple) and t_previous are the previous step's,
    has_memory says there was one. Inlined into the twin's loop, where it stays in registers."""
    has_prev = has_memory and t > t_previous
    dt = t - t_previous
    s0, e0, v0 = _joint_control(0, has_prev, dt, x, genes, ratios, settings, desired, k,
                                s_previous[0])
    s1, e1, v1 = _joint_control(1, has_prev, dt, x, genes, ratios, settings, desired, k,
                                s_previous[1])
    s2, e2, v2 = _joint_control(2, has_prev, dt, x, genes, ratios, settings, desired, k,
                                s_previous[2])
    tau0, tau1, tau2 = rigid_body_torque_of(x, v0, v1, v2, nominal)
    tau = (min(settings[4], max(-settings[4], tau0)), min(settings[5], max(-settings[5], tau1)),
           min(settings[6], max(-settings[6], tau2)))
    return tau, (s0, s1, s2), (e0, e1, e2), (v0, v1, v2)


@_inline
def control_step(t, x, genes, ratios, settings, desired, k, nominal, state, out):
    """`control_law` on arrays: fills out (5, 3) = [τ, s, e, q_d, v] and updates `state`
    [s1, s2, s3, t_prev, has_prev]."""
    tau, s, e, v = control_law(t, x, genes, ratios, settings, desired, k, nominal,
                               (state[0], state[1], state[2]), state[3], state[4] > 0.0)
    for i in range(3):
        out[0, i] = tau[i]
        out[1, i] = s[i]
        out[2, i] = e[i]
        out[3, i] = desired[k, i, 0]
        out[4, i] = v[i]
        state[i] = s[i]
    state[3] = t
    state[4] = 1.0
