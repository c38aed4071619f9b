"""Shared helpers of the benchmark: medians and spreads, figures as JSON rows, child processes.

A figure is a dict with its value, its baseline and their ratio, each summarised over the
repeats by the median and the spread (the interquartile range, q25..q75). Ratios are taken
pair by pair (each measurement against the baseline measured next to it), so that a load
change on the shared machine moves both sides of a pair alike.
"""

import os
import signal
import statistics
import subprocess
import time


def summary(values):
    """{'median', 'q25', 'q75', 'min', 'max', 'n'} of a list of numbers."""
    values = sorted(float(v) for v in values)
    n = len(values)
    if n == 0:
        return {'median': None, 'q25': None, 'q75': None, 'min': None, 'max': None, 'n': 0}
    if n == 1:
        q25 = q75 = values[0]
    else:
        q25, _, q75 = statistics.quantiles(values, n=4, method='inclusive')
    return {'median': statistics.median(values), 'q25': q25, 'q75': q75,
            'min': values[0], 'max': values[-1], 'n': n}


def figure(name, unit, values, baseline_name, baseline_values, ratios=None, target=None,
           better='lower', **extra):
    """One row of results.json: the measurement, its baseline and the ratio.

    `ratios` defaults to the pairwise quotients values[i] / baseline_values[i]; `target` is a
    bound on the median ratio (<= when better is 'lower', >= when 'higher').
    """
    if ratios is None:
        ratios = [v / b for v, b in zip(values, baseline_values)]
    ratio = summary(ratios)
    row = {'name': name, 'unit': unit, 'value': summary(values),
           'baseline': {'name': baseline_name, **summary(baseline_values)},
           'ratio': ratio, 'repeats': len(values), 'target': target}
    if target is not None:
        ok = ratio['median'] <= target if better == 'lower' else ratio['median'] >= target
        row['meets_target'] = bool(ok)
    row.update(extra)
    return row


def timed(function, *args):
    """(seconds, result) of one call, by the monotonic high-resolution clock."""
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def start_process(command, **kwargs):
    """A child in its own process group (so that stop_process ends all of it)."""
    kwargs.setdefault('stdin', subprocess.DEVNULL)
    kwargs.setdefault('stdout', subprocess.DEVNULL)
    kwargs.setdefault('stderr', subprocess.DEVNULL)
    return subprocess.Popen(command, start_new_session=True, **kwargs)


def stop_process(process, timeout=5.0):
    """SIGINT to the child's group, SIGKILL after `timeout`; returns the exit code."""
    for signum in (signal.SIGINT, signal.SIGKILL):
        if process.poll() is not None:
            break
        try:
            os.killpg(process.pid, signum)
        except ProcessLookupError:
            break
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            continue
    try:  # grandchildren left in the group
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    return process.wait()
