"""Episode metrics of SPEC 3, from the control samples k = 0 … K−1.

    ISE = Δ·Σ_k Σ_i e_i(t_k)²          IAE = Δ·Σ_k Σ_i |e_i(t_k)|
    ITAE = Δ·Σ_k t_k·Σ_i |e_i(t_k)|     e_max = max_{t_k >= t_from, i} |e_i(t_k)|
    chattering = (1/T)·Σ_{k>=1} Σ_i |τ_i(t_k) − τ_i(t_{k−1})|     tau_peak_i = max_k |τ_i(t_k)|

Each is also given per joint (joint 1 in rad, joints 2 and 3 in m). The same function serves
the ROS episodes (from the recorded JointState stream) and the twin (from its traces).
"""

import numpy as np

from cyl_arm_model.dynamics import jit


DIVERGED_FITNESS = 1e6
METRICS = ('ise', 'iae', 'itae', 'e_max', 'chattering', 'tau_peak')


@jit
def sum_of_squares(e):
    """Σ_k Σ_i e_i(t_k)², summed in sample order exactly as the twin accumulates its fitness,
    so that an episode's ISE over ROS and on the twin agree to the last bit."""
    total = 0.0
    for k in range(e.shape[0]):
        for i in range(e.shape[1]):
            total += e[k, i] * e[k, i]
    return total


@jit
def per_joint_sums(t, e, tau, t_from):
    """(6, 3): per joint Σ_k e², Σ_k |e|, Σ_k t·|e|, max_{t_k >= t_from} |e|, Σ_{k>=1} |Δτ|
    and max_k |τ|, in one pass over the samples in their order (a NaN propagates into the
    maxima, as numpy's max would)."""
    sums = np.zeros((6, 3))
    for k in range(e.shape[0]):
        for i in range(3):
            a = abs(e[k, i])
            sums[0, i] += e[k, i] * e[k, i]
            sums[1, i] += a
            sums[2, i] += t[k] * a
            if t[k] >= t_from and (a > sums[3, i] or a != a):
                sums[3, i] = a
    for k in range(tau.shape[0]):
        for i in range(3):
            if k > 0:
                sums[4, i] += abs(tau[k, i] - tau[k - 1, i])
            a = abs(tau[k, i])
            if a > sums[5, i] or a != a:
                sums[5, i] = a
    return sums


def episode_metrics(t, e, tau, dt, duration, t_from):
    """Metrics of one episode: t (K,), e (K, 3), tau (K, 3); returns a dict of floats, with
    per-joint lists under `<metric>_per_joint`."""
    t = np.ascontiguousarray(t, dtype=float)
    e = np.ascontiguousarray(e, dtype=float).reshape(-1, 3)
    tau = np.ascontiguousarray(tau, dtype=float).reshape(-1, 3)
    sums = per_joint_sums(t, e, tau, float(t_from))
    per_joint = {'ise': dt * sums[0], 'iae': dt * sums[1], 'itae': dt * sums[2],
                 'e_max': sums[3], 'chattering': sums[4] / duration, 'tau_peak': sums[5]}
    result = {}
    for name, values in per_joint.items():
        summed = values.max() if name in ('e_max', 'tau_peak') else values.sum()
        result[name] = float(summed)
        result[name + '_per_joint'] = [float(v) for v in values]
    result['ise'] = dt * sum_of_squares(e) if len(e) else 0.0
    result['normalized_ise'] = result['ise'] / duration
    return result


def fitness_of(metrics, diverged):
    """The GA's default fitness: the ISE, or the penalty for a diverged episode."""
    return DIVERGED_FITNESS if diverged else metrics['ise']


def relative_difference(a, b):
    """|a − b| / max(|a|, |b|), 0 when both are 0 (for twin-vs-ROS checks)."""
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale > 0.0 else 0.0
