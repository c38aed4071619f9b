"""Sampled-data integration of the plant (SPEC 1.3) and the external disturbances.

The command τ is held over each control period Δ (zero-order hold); within the period the
plant is integrated by classical RK4 with `substeps` equal steps h = Δ/substeps, and f_ext is
evaluated at each RK4 stage time. `advance` works in place on a state x = [q, q̇] (shape (6,))
and never integrates through a failure: at every RK4 stage M is singular (SPEC 1.2) when its
reciprocal condition number is below 1e-9, when the solve is not finite, or when det M has
the other sign than at the episode's start (`det_sign`, from `inertia_det_sign(x0, p)`: a
computed-torque controller on the same model can make the solve step over the zero unseen);
then x is left at the start of the period and the reason reported.

Disturbances are rows of a (n, 6) array [joint, shape, magnitude, start, duration, frequency]
(`disturbance_row` builds one), so that the compiled loop can evaluate them without objects.
"""

import math

import numba
import numpy as np

from cyl_arm_sim.model import jit
from cyl_arm_sim.model import lagrange_acceleration
from cyl_arm_sim.model import MODEL
from cyl_arm_sim.model import PAPER
from cyl_arm_sim.model import printed_acceleration


# Episode status codes (shared with the twin and the nodes).
RUNNING, STATE_BOUND, SINGULAR_INERTIA = 0, 1, 2
STATUS_REASONS = {RUNNING: '', STATE_BOUND: 'state_bound', SINGULAR_INERTIA: 'singular_inertia'}

# Divergence bounds (SPEC 1.3).
POSITION_BOUND = 100.0
VELOCITY_BOUND = 1e4

DISTURBANCE_SHAPES = {'pulse': 1, 'step': 2, 'sine': 3}
NO_DISTURBANCE = np.zeros((0, 6))


def disturbance_row(joint, shape, magnitude, start, duration=0.0, frequency=0.0):
    """One disturbance on joint 1..3 (force in N, or N·m on θ1).

    pulse: magnitude for start <= t < start + duration
    step:  magnitude for t >= start (until start + duration when duration > 0)
    sine:  magnitude·sin(2π·frequency·(t − start)) for t >= start (until start + duration
           when duration > 0)
    """
    if joint not in (1, 2, 3):
        raise ValueError(f'disturbance joint must be 1, 2 or 3, got {joint!r}')
    if shape not in DISTURBANCE_SHAPES:
        raise ValueError(f'disturbance shape must be one of {sorted(DISTURBANCE_SHAPES)}, '
                         f'got {shape!r}')
    values = (magnitude, start, duration, frequency)
    if not all(math.isfinite(v) for v in values):
        raise ValueError('disturbance magnitude, start, duration and frequency must be finite')
    if duration < 0.0 or frequency < 0.0:
        raise ValueError('disturbance duration and frequency must be >= 0')
    if shape == 'pulse' and duration <= 0.0:
        raise ValueError('a pulse disturbance needs a duration > 0')
    return np.array([joint - 1, DISTURBANCE_SHAPES[shape], magnitude, start, duration,
                     frequency], dtype=float)


@jit
def external_force(t, disturbances):
    """f_ext(t), the sum of all disturbance rows, as a 3-tuple (no allocation)."""
    f0 = f1 = f2 = 0.0
    for row in range(disturbances.shape[0]):
        joint, shape = int(disturbances[row, 0]), int(disturbances[row, 1])
        magnitude, start, duration = disturbances[row, 2], disturbances[row, 3], \
            disturbances[row, 4]
        active = t >= start and (duration <= 0.0 or t < start + duration)
        if not active:
            continue
        if shape == 3:
            magnitude *= math.sin(2.0 * math.pi * disturbances[row, 5] * (t - start))
        if joint == 0:
            f0 += magnitude
        elif joint == 1:
            f1 += magnitude
        else:
            f2 += magnitude
    return f0, f1, f2


# Inlined (numba IR) into the RK4 loop: a call per stage passed a dozen array structs and
# kept the stage state in memory; inlined, `printed` is a constant and the dead branch goes.
_inline = numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')


@_inline
def _derivative(x, tau, t, p, disturbances, k, row, det_sign, printed):
    """k[row] = [q̇, q̈] at (t, x); False where M is singular, q̈ is not finite, or det M has
    left the sign `det_sign` of the episode's start. `printed` is a constant (True: `paper`)."""
    # No rows (most scenarios): f_ext = 0 exactly, as external_force would sum it.
    f_ext = (0.0, 0.0, 0.0) if disturbances.shape[0] == 0 else external_force(t, disturbances)
    if printed:
        a0, a1, a2, det, ok = printed_acceleration(x, tau, f_ext, p)
        ok &= det * det_sign > 0.0
    else:
        # det M = (I1 + m3·q3²)·(m2 + m3)·m3 > 0 for every valid plant: its sign cannot change.
        a0, a1, a2, _, ok = lagrange_acceleration(x, tau, f_ext, p)
    k[row, 0], k[row, 1], k[row, 2] = x[3], x[4], x[5]
    k[row, 3], k[row, 4], k[row, 5] = a0, a1, a2
    return ok


@_inline
def _stage(x, k, row, factor, work):
    for i in range(6):
        work[4, i] = x[i] + factor * k[row, i]


@jit
def advance(x, tau, t0, dt, substeps, p, disturbances, work, det_sign):
    """Integrate x over one control period [t0, t0 + dt] with τ held; returns a status code.

    `work` (6, 6) is scratch, so that the hot loop allocates nothing: rows 0-3 the RK4
    slopes, row 4 the stage state, row 5 x at t0 (restored on failure: nothing is integrated
    through a singular M). `det_sign` is the sign of det M at the episode's start.
    """
    # The model is chosen here, once per period, as a compile-time constant (`_derivative` is
    # inlined with the value; the RK4 loop is inlined at both calls): a branch on the model
    # in every stage, or a call to a separate RK4 function, made the `lagrange` twin episode
    # up to twice as slow.
    if p[MODEL] == PAPER:
        return _rk4_period(x, tau, t0, dt, substeps, p, disturbances, work, det_sign, True)
    return _rk4_period(x, tau, t0, dt, substeps, p, disturbances, work, det_sign, False)


@_inline
def _rk4_period(x, tau, t0, dt, substeps, p, disturbances, work, det_sign, printed):
    """The body of advance for one model (`printed`: a constant, True for `paper`)."""
    stage = work[4]
    for i in range(6):
        work[5, i] = x[i]
    h = dt / substeps
    for j in range(substeps):
        t = t0 + j * h
        ok = _derivative(x, tau, t, p, disturbances, work, 0, det_sign, printed)
        _stage(x, work, 0, 0.5 * h, work)
        ok &= _derivative(stage, tau, t + 0.5 * h, p, disturbances, work, 1, det_sign,
                          printed)
        _stage(x, work, 1, 0.5 * h, work)
        ok &= _derivative(stage, tau, t + 0.5 * h, p, disturbances, work, 2, det_sign,
                          printed)
        _stage(x, work, 2, h, work)
        ok &= _derivative(stage, tau, t + h, p, disturbances, work, 3, det_sign,
                          printed)
        if not ok:
            for i in range(6):
                x[i] = work[5, i]
            return SINGULAR_INERTIA
        for i in range(6):
            x[i] += h / 6.0 * (work[0, i] + 2.0 * work[1, i] + 2.0 * work[2, i] + work[3, i])
    return check_bounds(x)


@jit
def check_bounds(x):
    for i in range(3):
        if not (abs(x[i]) < POSITION_BOUND and abs(x[i + 3]) < VELOCITY_BOUND):
            return STATE_BOUND  # also catches NaN: comparisons with NaN are False
    return RUNNING


def step_time(k, period_ns):
    """t_k in seconds from integer nanoseconds: the one definition the nodes and the twin use
    (a JointState stamp carries exactly k·period_ns)."""
    return (k * period_ns) / 1e9
