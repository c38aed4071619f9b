"""The actuator between a controller's command and the plant (SPEC 4.1).

With an actuation delay of one control period the command computed from the state at t_k is
applied over [t_(k+1), t_(k+2)) (over [0, Δ) the applied τ is 0): what a ROS loop whose answer
misses the next tick applies at worst. The applied τ_i is then clipped to ±limit_i (inf: no
limit). The `sim` node and the twin both call `actuate`, so they apply the same τ.
"""

from cyl_arm_sim.model import jit


@jit
def actuate(command, pending, delay, limit, applied):
    """Fill `applied` (3,) with the τ applied over this period: the command of this step
    (delay 0) or of the previous one (delay 1: `pending` holds it and takes this command),
    clipped to ±limit. A NaN passes through (the integrator's bounds catch it)."""
    for i in range(3):
        value = command[i]
        if delay > 0:
            value, pending[i] = pending[i], command[i]
        if value > limit[i]:
            value = limit[i]
        elif value < -limit[i]:
            value = -limit[i]
        applied[i] = value
