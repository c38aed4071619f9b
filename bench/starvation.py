"""Figure 8: how much CPU starvation the realtime loop survives.

`realtime_check` (the sim in realtime mode with the 1khz_deploy plant and actuator limits,
the smc with a gain file, both as a user starts them) runs with the deployment gains of
docs/deployment/pareto_run (what `make run` tunes) and with the conventional_smc preset,
while 0, 1, 2 and 3 CPU hogs (busy Python processes) share the machine. Each row: whether the
arm stayed bounded, the ISE of the first 2 s against the twin's prediction for the same gains
(the ratio; the loop's realtime ISE is comparable only while timing is kept), and the 99th
percentile of the loop delay in control periods (0: every τ applied in the period after its
state). A single run per cell: it says what this machine did under that load, not a spread.
"""

import json
import os
import subprocess
import sys
import tempfile

import stats

from cyl_arm_ga.workers.processes import executable


HERE = os.path.dirname(os.path.abspath(__file__))
DEPLOYMENT_GAINS = os.path.join(os.path.dirname(HERE), 'docs', 'deployment', 'pareto_run',
                                'best_gains.yaml')
HOGS = (0, 1, 2, 3)
DURATION = 4.0  # s of simulated time to stay bounded for (the ISE window is the first 2 s)
RUN_TIMEOUT = 300.0  # s for one realtime_check, start-up included
HOG = 'while True: pass'


def gain_sources():
    return (('deployment', ['--params-file', DEPLOYMENT_GAINS]),
            ('conventional', ['--preset', 'conventional_smc']))


def realtime_check(source_args, output_dir):
    """The realtime_check.json of one run (None if it did not finish)."""
    command = [executable('cyl_arm_ga', 'realtime_check'), *source_args,
               '--duration', str(DURATION), '--output-dir', output_dir]
    process = stats.start_process(command)
    try:
        process.wait(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:  # a hung check is a result too: no row values
        stats.stop_process(process)
        return None
    path = os.path.join(output_dir, 'realtime_check.json')
    if not os.path.exists(path):
        return None
    with open(path) as stream:
        return json.load(stream)


def row(label, hogs, check):
    name = f'starvation {label}, {hogs} hogs: ISE vs twin'
    if check is None:
        return {'name': name, 'skipped': 'realtime_check did not finish', 'hogs': hogs}
    delay = check['delay_periods'].get('p99')
    facts = {'hogs': hogs, 'bounded': check['bounded'], 'reason': check['reason'],
             'delay_p99_periods': delay, 'timing_kept': check['timing_kept'],
             'within_tolerance': check['within_tolerance']}
    if not check['bounded'] or check['ise'] is None or not check['twin_ise']:
        return {'name': name, 'skipped': f"not bounded ({check['reason'] or 'short'}); "
                f'loop delay p99 {delay} periods', **facts}
    return stats.figure(f'{name} (p99 delay {delay:g})', 'ISE', [check['ise']],
                        'twin ISE, 1khz_deploy (one period of delay)', [check['twin_ise']],
                        **facts)


def measure(hog_counts=HOGS):
    """Figure 8's rows, one per gain source and hog count."""
    rows = []
    for hogs in hog_counts:
        started = [stats.start_process([sys.executable, '-c', HOG]) for _ in range(hogs)]
        try:
            for label, source_args in gain_sources():
                with tempfile.TemporaryDirectory(prefix='starvation_') as output_dir:
                    check = realtime_check(source_args, output_dir)
                rows.append(row(label, hogs, check))
        finally:
            for process in started:
                stats.stop_process(process)
    return rows
