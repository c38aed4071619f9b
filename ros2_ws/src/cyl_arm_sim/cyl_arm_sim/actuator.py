"""The actuator between a controller's command and the plant (SPEC 4.1).

With an actuation delay of one control period the command computed from the state at t_k is
applied over [t_(k+1), t_(k+2)) (over [0, Δ) the applied τ is 0): what a ROS loop whose answer
misses the next tick applies at worst. The applied τ_i is then clipped to ±limit_i (inf: no
limit). The `sim` node and the twin both go through `actuated`, so they apply the same τ.
"""

import numba

from cyl_arm_model.dynamics import jit


@numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')
def _clipped(value, limit):
    """value clipped to ±limit; a NaN passes through (the integrator's bounds catch it)."""
    if value > limit:
        return limit
    elif value < -limit:
        return -limit
    return value


@numba.njit(cache=True, nogil=True, error_model='numpy', inline='always')
def actuated(command, pending, delay, limit):
    """(applied τ, pending) of this period for the command tuple (3 floats): the command
    (delay 0) or the pending one of the previous step (delay 1; the command becomes pending),
    clipped to ±limit (3,). Inlined into the twin's loop."""
    value = command
    if delay > 0:
        value, pending = pending, command
    return (_clipped(value[0], limit[0]), _clipped(value[1], limit[1]),
            _clipped(value[2], limit[2])), pending


@jit
def actuate(command, pending, delay, limit, applied):
    """`actuated` on arrays: fills `applied` (3,) with the τ applied over this period and
    `pending` (delay 1) with the command it applies next."""
    tau, after = actuated((command[0], command[1], command[2]),
                          (pending[0], pending[1], pending[2]), delay, limit)
    for i in range(3):
        applied[i] = tau[i]
        pending[i] = after[i]
