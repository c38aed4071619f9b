"""The reference's clock and the controller's joints, as a real arm needs them.

A controller computes q_d(t) at each state. The time t is the state's stamp counted from an
origin: with `first_state` (the default) the origin is the stamp of the first state the
controller answers after it starts, is activated, or sees the stamps go back (a reset), so
that an arm whose stamps are the system clock (about 1.8·10⁹ s) starts its reference at
t = 0, as the sim's simulated time does; with `stamp` t is the stamp itself. The sim's
episodes start at stamp 0, so both give the same t there, to the bit.
"""

import math

from cyl_arm_interface.topics import JOINT_NAMES


TIME_ORIGINS = ('first_state', 'stamp')
N_JOINTS = 3


class ReferenceClock:
    """t (s) of each state's stamp (ns); says when the reference starts over."""

    def __init__(self, origin='first_state'):
        if origin not in TIME_ORIGINS:
            raise ValueError(f'time_origin must be one of {TIME_ORIGINS}, got {origin!r}')
        self.origin = origin
        self.restart()

    def restart(self):
        """The next state is the reference's t = 0 (in `first_state` mode)."""
        self._origin_ns = None
        self._last_ns = None

    def time_of(self, stamp_ns):
        """(t, started): `started` is true when this state starts the reference over (the
        first one, or one stamped before the last), so that the controller's memory goes."""
        started = self._last_ns is None or stamp_ns < self._last_ns
        if started:
            self._origin_ns = stamp_ns if self.origin == 'first_state' else 0
        self._last_ns = stamp_ns
        # integer ns first: (stamp − 0) / 1e9 is stamp / 1e9, bit for bit
        return (stamp_ns - self._origin_ns) / 1e9, started


def joints_of(value):
    """The controller's joint names (the command array's order) of the `joints` parameter;
    ValueError names the parameter."""
    names = list(value) if isinstance(value, (list, tuple)) else None
    if (names is None or len(names) != N_JOINTS or len(set(names)) != N_JOINTS
            or not all(isinstance(name, str) and name.strip() for name in names)):
        raise ValueError(f'joints needs {N_JOINTS} distinct joint names, in the order of the '
                         f'command array (default {JOINT_NAMES}), got {value!r}')
    return names


def timeout_of(value):
    """The `state_timeout` (s, 0: no watchdog); ValueError names the parameter."""
    timeout = float(value)
    if not (math.isfinite(timeout) and timeout >= 0.0):
        raise ValueError(f'state_timeout must be finite and >= 0 (0: none), got {value!r}')
    return timeout
