"""Reference trajectories q_d(t) with exact first and second derivatives.

Each joint has a row [kind, p1, p2, p3, p4] (a (3, 5) array for the compiled loops):
- sine (kind 0), the paper's: q_d = A·sin(2πf·t + φ0) + offset, row [0, A, f, φ0, offset]
- quintic step (kind 1): from q0 to q1 over [t0, t0 + T] with zero velocity and acceleration
  at both ends, row [1, q0, q1, t0, T]
"""

from dataclasses import dataclass
import math

import numpy as np

from cyl_arm_model.dynamics import jit


SINE, QUINTIC = 0, 1


@dataclass(frozen=True)
class Sine:
    amplitude: float = 1.0
    frequency: float = 1.0
    phase: float = math.pi / 2
    offset: float = 0.0

    def row(self):
        values = (self.amplitude, self.frequency, self.phase, self.offset)
        if not all(math.isfinite(v) for v in values) or self.frequency < 0.0:
            raise ValueError('sine reference: amplitude, frequency (>= 0), phase and offset '
                             'must be finite')
        return [SINE, *values]


@dataclass(frozen=True)
class QuinticStep:
    start_position: float = 0.0
    end_position: float = 1.0
    start_time: float = 0.0
    duration: float = 1.0

    def row(self):
        values = (self.start_position, self.end_position, self.start_time, self.duration)
        if not all(math.isfinite(v) for v in values) or self.duration <= 0.0:
            raise ValueError('quintic reference: positions and start time must be finite and '
                             'the duration > 0')
        return [QUINTIC, *values]


# The smc's (and the optimizer's) parameters reference.<field>: one value per joint each.
SINE_FIELDS = ('amplitude', 'frequency', 'phase', 'offset')


def sine_parameters(joints):
    """{'reference.<field>': [joint 1, joint 2, joint 3]} of three Sine trajectories."""
    return {f'reference.{name}': [float(getattr(joint, name)) for joint in joints]
            for name in SINE_FIELDS}


def sines_of_parameters(values):
    """The three Sine trajectories of reference.<field> parameters (a dict holding the four
    keys); ValueError names the parameter at fault."""
    columns = {}
    for name in SINE_FIELDS:
        given = values[f'reference.{name}']
        try:
            column = [float(v) for v in given]
        except (TypeError, ValueError):
            column = []
        if len(column) != 3 or not all(math.isfinite(v) for v in column):
            raise ValueError(f'reference.{name}: needs 3 finite numbers, one per joint, '
                             f'got {given!r}')
        columns[name] = column
    if min(columns['frequency']) < 0.0:
        raise ValueError(f"reference.frequency: needs values >= 0, got {columns['frequency']}")
    return tuple(Sine(*(columns[name][i] for name in SINE_FIELDS)) for i in range(3))


def paper_reference():
    """The paper's reference on all three joints: sin(2π·t + π/2)."""
    return reference_table([Sine()] * 3)


def reference_table(joints):
    """(3, 5) array of the three joints' reference rows."""
    if len(joints) != 3:
        raise ValueError(f'a reference needs one trajectory per joint (3), got {len(joints)}')
    return np.array([joint.row() for joint in joints], dtype=float)


@jit
def joint_reference(t, row):
    """(q_d, q̇_d, q̈_d) of one joint at time t."""
    if int(row[0]) == SINE:
        amplitude, frequency, phase, offset = row[1], row[2], row[3], row[4]
        w = 2.0 * math.pi * frequency
        angle = w * t + phase
        s, c = math.sin(angle), math.cos(angle)
        return amplitude * s + offset, amplitude * w * c, -amplitude * w * w * s
    q0, q1, t0, duration = row[1], row[2], row[3], row[4]
    tau = min(1.0, max(0.0, (t - t0) / duration))
    inside = 0.0 < tau < 1.0
    span = q1 - q0
    position = q0 + span * tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    velocity = span * 30.0 * tau * tau * (1.0 - tau) ** 2 / duration if inside else 0.0
    acceleration = (span * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / duration ** 2
                    if inside else 0.0)
    return position, velocity, acceleration


@jit
def reference_samples(t, reference):
    """q_d at each time of t (K,): (K, 3), computed as the controller computes it."""
    out = np.empty((t.shape[0], 3))
    for k in range(t.shape[0]):
        for i in range(3):
            out[k, i] = joint_reference(t[k], reference[i])[0]
    return out
