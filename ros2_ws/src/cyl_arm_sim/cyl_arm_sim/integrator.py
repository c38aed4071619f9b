"""Sampled-data integration of the plant (SPEC 1.3) and the external disturbances.

The command τ is held over each control period Δ (zero-order hold); within the period the
plant is integrated by classical RK4 with `substeps` equal steps h = Δ/substeps, and f_ext is
evaluated at each RK4 stage time. `advance_state` maps a state tuple x = [q, q̇] (6 floats) to
the next (the twin's loop inlines it), `advance` does it in place on an array (the sim node);
neither integrates through a failure: at every RK4 stage M is singular (SPEC 1.2) when its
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

from cyl_arm_model.dynamics import jit
from cyl_arm_model.dynamics import lagrange_acceleration
from cyl_arm_model.dynamics import MODEL
from cyl_arm_model.dynamics import PAPER
from cyl_arm_model.dynamics import printed_acceleration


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


# Inlined (numba IR) into the RK4 loop and into the twin's episode: the state and the RK4
# slopes are tuples of floats, so they live in registers. (As rows of a scratch array, every
# store could alias the parameter array, whose entries were then reloaded at every stage.)
_inline = numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')


@_inline
def _slope(x, tau, t, p, disturbances, det_sign, printed):
    """([q̇, q̈], ok) at (t, x) for the state tuple x; ok is False where M is singular, q̈ is
    not finite, or det M has left the sign `det_sign` of the episode's start. `printed` is a
    constant (True: `paper`)."""
    # No rows (most scenarios): f_ext = 0 exactly, as external_force would sum it.
    f_ext = (0.0, 0.0, 0.0) if disturbances.shape[0] == 0 else external_force(t, disturbances)
    if printed:
        a0, a1, a2, det, ok = printed_acceleration(x, tau, f_ext, p)
        ok &= det * det_sign > 0.0
    else:
        # det M = (I1 + m3·q3²)·(m2 + m3)·m3 > 0 for every valid plant: its sign cannot change.
        a0, a1, a2, _, ok = lagrange_acceleration(x, tau, f_ext, p)
    return (x[3], x[4], x[5], a0, a1, a2), ok


@_inline
def _stage(x, k, factor):
    return (x[0] + factor * k[0], x[1] + factor * k[1], x[2] + factor * k[2],
            x[3] + factor * k[3], x[4] + factor * k[4], x[5] + factor * k[5])


@_inline
def _rk4_step(x, k0, k1, k2, k3, h):
    return (x[0] + h / 6.0 * (k0[0] + 2.0 * k1[0] + 2.0 * k2[0] + k3[0]),
            x[1] + h / 6.0 * (k0[1] + 2.0 * k1[1] + 2.0 * k2[1] + k3[1]),
            x[2] + h / 6.0 * (k0[2] + 2.0 * k1[2] + 2.0 * k2[2] + k3[2]),
            x[3] + h / 6.0 * (k0[3] + 2.0 * k1[3] + 2.0 * k2[3] + k3[3]),
            x[4] + h / 6.0 * (k0[4] + 2.0 * k1[4] + 2.0 * k2[4] + k3[4]),
            x[5] + h / 6.0 * (k0[5] + 2.0 * k1[5] + 2.0 * k2[5] + k3[5]))


@_inline
def _rk4_period(x, tau, t0, dt, substeps, p, disturbances, det_sign, printed):
    """advance_state for one model (`printed`: a constant, True for `paper`)."""
    start = x
    h = dt / substeps
    for j in range(substeps):
        t = t0 + j * h
        k0, ok0 = _slope(x, tau, t, p, disturbances, det_sign, printed)
        k1, ok1 = _slope(_stage(x, k0, 0.5 * h), tau, t + 0.5 * h, p, disturbances, det_sign,
                         printed)
        k2, ok2 = _slope(_stage(x, k1, 0.5 * h), tau, t + 0.5 * h, p, disturbances, det_sign,
                         printed)
        k3, ok3 = _slope(_stage(x, k2, h), tau, t + h, p, disturbances, det_sign, printed)
        if not (ok0 and ok1 and ok2 and ok3):
            return SINGULAR_INERTIA, start
        x = _rk4_step(x, k0, k1, k2, k3, h)
    return check_bounds(x), x


@_inline
def advance_state(x, tau, t0, dt, substeps, p, disturbances, det_sign):
    """One control period [t0, t0 + dt] with τ held from the state tuple x (6 floats) and
    the applied τ tuple (3): returns (status, x afterwards). On SINGULAR_INERTIA that is x
    itself (nothing is integrated through a singular M); on STATE_BOUND the state reached.
    `det_sign` is the sign of det M at the episode's start. Inlined into the twin's loop."""
    # The model is chosen here, once per period, as a compile-time constant (`_slope` is
    # inlined with the value; the RK4 loop is inlined at both calls): a branch on the model
    # in every stage, or a call to a separate RK4 function, made the `lagrange` twin episode
    # up to twice as slow.
    if p[MODEL] == PAPER:
        return _rk4_period(x, tau, t0, dt, substeps, p, disturbances, det_sign, True)
    return _rk4_period(x, tau, t0, dt, substeps, p, disturbances, det_sign, False)


@jit
def advance(x, tau, t0, dt, substeps, p, disturbances, det_sign):
    """advance_state on arrays, in place: x (6,) = [q, q̇] is integrated over one control
    period with tau (3,) held; returns the status code. On SINGULAR_INERTIA x is left at t0.
    """
    status, after = advance_state((x[0], x[1], x[2], x[3], x[4], x[5]),
                                  (tau[0], tau[1], tau[2]), t0, dt, substeps, p, disturbances,
                                  det_sign)
    if status != SINGULAR_INERTIA:
        for i in range(6):
            x[i] = after[i]
    return status


@_inline
def check_bounds(x):
    """STATE_BOUND when a position or velocity of x is beyond its bound (SPEC 1.3)."""
    for i in range(3):
        if not (abs(x[i]) < POSITION_BOUND and abs(x[i + 3]) < VELOCITY_BOUND):
            return STATE_BOUND  # also catches NaN: comparisons with NaN are False
    return RUNNING


def step_time(k, period_ns):
    """t_k in seconds from integer nanoseconds: the one definition the nodes and the twin use
    (a JointState stamp carries exactly k·period_ns)."""
    return (k * period_ns) / 1e9
