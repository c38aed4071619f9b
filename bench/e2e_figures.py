"""Figure 5: wall time and peak memory of whole commands, each in a temporary directory.

Peak memory is the peak of the summed resident set (VmRSS) of the command's process tree
(the `ros2 run` wrapper, the optimizer and the workers it spawns), polled every 50 ms from
/proc; the largest single process's VmHWM is reported next to it.

Baselines, measured in the same run:
- memory: the same peak for a bare rclpy node process (import rclpy, create a node, exit);
- the default optimizer run: the pure compute of its evaluations on the twin (evaluations ×
  the twin's cost per episode at population 20, figure 2, all threads);
- an `evaluation:=ros` generation (once with `compose_workers:=false`, once `true`) with 1
  worker: its steps × the ping-pong round trip of
  figure 3 (the transport-bound ideal); with 2 workers: the 1-worker generation, as the
  command's wall time and as the generation's own time (the optimizer's `search_s` in
  result.json: the workers' start-up, four processes on two cores with 2 workers, is not
  part of a generation; target <= 0.6), beside the machine's own floor for that
  ratio: two copies of a CPU-bound job (a pure Python loop, one process each, as the
  workers are) run at once, against twice one copy run alone (0.5 on two free cores);
- `compare --quick`: the bare rclpy process (memory) and, for its wall time, the default
  optimizer run's (both are whole commands a user runs).
"""

import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

import stats

from cyl_arm_sim.scenarios import get_scenario


BARE_NODE = ('import rclpy; rclpy.init(); node = rclpy.create_node("bench_bare"); '
             'node.destroy_node(); rclpy.shutdown()')
CPU_JOB = 'x = 0\nfor i in range(20_000_000):\n    x += i'  # about 1 s


def _tree(root):
    """pids of `root` and all its descendants (any session or process group)."""
    parents = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as stream:
                ppid = int(stream.read().rsplit(')', 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        parents.setdefault(ppid, []).append(int(entry))
    pids, stack = [], [root]
    while stack:
        pid = stack.pop()
        pids.append(pid)
        stack.extend(parents.get(pid, ()))
    return pids


def _memory_kib(pid):
    """(VmRSS, VmHWM) in KiB, (0, 0) once the process is gone."""
    rss = hwm = 0
    try:
        with open(f'/proc/{pid}/status') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    rss = int(line.split()[1])
                elif line.startswith('VmHWM:'):
                    hwm = int(line.split()[1])
    except OSError:
        pass
    return rss, hwm


class MemoryPoll(threading.Thread):
    def __init__(self, pid, interval=0.05):
        super().__init__(daemon=True)
        self.pid = pid
        self.interval = interval
        self.peak_tree_kib = 0
        self.peak_process_kib = 0
        self.processes = 0
        self._stop_event = threading.Event()

    def run(self):
        while not self._stop_event.is_set():
            pids = _tree(self.pid)
            sample = [_memory_kib(pid) for pid in pids]
            self.peak_tree_kib = max(self.peak_tree_kib, sum(rss for rss, _ in sample))
            self.peak_process_kib = max([self.peak_process_kib] + [hwm for _, hwm in sample])
            self.processes = max(self.processes, len(pids))
            self._stop_event.wait(self.interval)

    def stop(self):
        self._stop_event.set()
        self.join()


def run_command(command, timeout, cwd=None):
    """Wall time (s), peak tree RSS (MiB), largest VmHWM (MiB), exit code, output tail."""
    log = tempfile.TemporaryFile(mode='w+')
    start = time.perf_counter()
    process = stats.start_process(command, stdout=log, stderr=subprocess.STDOUT, cwd=cwd)
    poll = MemoryPoll(process.pid)
    poll.start()
    try:
        code = process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        code = stats.stop_process(process)
    wall = time.perf_counter() - start
    poll.stop()
    stats.stop_process(process)  # nothing of the group left behind
    log.seek(0)
    tail = log.read()[-2000:]
    log.close()
    return {'wall_s': wall, 'peak_tree_rss_mib': poll.peak_tree_kib / 1024,
            'peak_process_hwm_mib': poll.peak_process_kib / 1024, 'exit_code': code,
            'processes': poll.processes, 'output_tail': tail}


def _read_result(directory):
    import json
    with open(os.path.join(directory, 'result.json')) as stream:
        return json.load(stream)


def measure(repeats, twin_episode_s, ping_pong_us, quick=False, timeout=1800,
            compare_timeout=900, progress=print, generation_repeats=None):
    """The figure 5 rows. twin_episode_s: the twin's cost of one `paper` episode at
    population 20 (figure 2); ping_pong_us: the ping-pong round trip (figure 3). The ros
    generations run `generation_repeats` times each (default `repeats`), 1 and 2 workers
    alternating."""
    work = tempfile.mkdtemp(prefix='cyl_arm_bench_e2e_')
    rows = []
    try:
        bare = [run_command([sys.executable, '-c', BARE_NODE], 120) for _ in range(repeats)]
        bare_mib = [b['peak_tree_rss_mib'] for b in bare]

        def optimizer(name, *parameters):
            out = os.path.join(work, name)
            args = [p for kv in parameters for p in ('-p', kv)]
            progress(f'optimizer {" ".join(parameters) or "(defaults)"}')
            run = run_command(['ros2', 'run', 'cyl_arm_ga', 'optimizer', '--ros-args',
                               '-p', f'output_dir:={out}', *args], timeout)
            if run['exit_code'] != 0:
                raise RuntimeError(f'optimizer {parameters} exited {run["exit_code"]}:\n'
                                   f'{run["output_tail"]}')
            run['result'] = _read_result(out)
            shutil.rmtree(out, ignore_errors=True)
            return run

        # `make run OBJECTIVE=ise`: the optimizer with its defaults (--quick caps the generations).
        default_args = ('max_generations:=30',) if quick else ()
        default = [optimizer(f'default_{i}', *default_args) for i in range(repeats)]
        compute = [r['result']['evaluations'] * twin_episode_s for r in default]
        rows.append(_row('optimizer, defaults (make run OBJECTIVE=ise)'
                         + (' [--quick: 30 generations]' if quick else ''),
                         default, 'twin compute of its evaluations', compute, bare_mib,
                         evaluations=[r['result']['evaluations'] for r in default],
                         stop_reason=[r['result']['stop_reason'] for r in default]))

        # One evaluation:=ros generation of 20 (1khz: 2000 steps an episode).
        scenario = '1khz_quick' if quick else '1khz'
        generation = ('evaluation:=ros', 'population_size:=20', 'max_generations:=0',
                      f'scenario:={scenario}', 'verify:=none', 'record:=none')
        for composed in ('false', 'true'):
            rows += _generation_rows(optimizer, generation, composed, scenario, ping_pong_us,
                                     bare_mib, generation_repeats or repeats)
        rows.append(_parallel_floor(generation_repeats or repeats))
        if quick:
            rows.append({'name': 'compare --quick', 'skipped': 'not in bench --quick'})
            return rows

        compare = []
        for i in range(repeats):
            out = os.path.join(work, f'compare_{i}')
            progress('compare --quick')
            run = run_command(['ros2', 'run', 'cyl_arm_ga', 'compare', '--quick',
                               '--output-dir', out], compare_timeout)
            if run['exit_code'] != 0:
                rows.append({'name': 'compare --quick',
                             'skipped': f'exited {run["exit_code"]} after {run["wall_s"]:.0f} s '
                                        f'(timeout {compare_timeout:g} s)',
                             'output_tail': run['output_tail']})
                return rows
            compare.append(run)
        rows.append(_row('compare --quick', compare, 'optimizer, defaults (wall)',
                         [r['wall_s'] for r in default], bare_mib))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def _generation_rows(optimizer, generation, composed, scenario, ping_pong_us, bare_mib,
                     repeats):
    """The rows of one evaluation:=ros generation on 1 and 2 workers (alternating), the
    workers' sim and smc in one process each (composed 'true') or in two."""
    ros = {1: [], 2: []}
    for i in range(repeats):
        for workers in (1, 2):
            ros[workers].append(optimizer(f'ros{workers}_{composed}_{i}', *generation,
                                          f'workers:={workers}', f'compose_workers:={composed}'))
    steps = 20 * get_scenario(scenario).steps
    ideal = [steps * ping_pong_us / 1e6] * len(ros[1])
    name = (f'optimizer, one evaluation:=ros generation (20 x {scenario}), '
            f'compose_workers:={composed}')
    rows = [_row(f'{name}, workers:=1', ros[1], 'its steps x ping-pong round trip', ideal,
                 bare_mib, scenario=scenario,
                 evaluations=[r['result']['evaluations'] for r in ros[1]]),
            _row(f'{name}, workers:=2', ros[2], 'the same generation, workers:=1',
                 [r['wall_s'] for r in ros[1]], bare_mib, scenario=scenario,
                 evaluations=[r['result']['evaluations'] for r in ros[2]])]
    search = {w: [r['result']['timing']['search_s'] for r in ros[w]] for w in (1, 2)}
    rows.append(stats.figure(
        f'{name}: the generation alone (search_s), workers:=2', 's', search[2],
        'the same, workers:=1', search[1], target=0.6, scenario=scenario,
        workers_ready_s={w: [r['result']['timing']['workers_ready_s'] for r in ros[w]]
                         for w in (1, 2)}))
    return rows


def _parallel_floor(repeats):
    """Two copies of CPU_JOB at once against twice one copy alone: the ratio two CPU-bound
    workers that shared nothing but the machine would reach on it (0.5 on two free cores;
    a worker that also waits on its loop can do better)."""
    alone, together = [], []
    for _ in range(repeats):
        alone.append(_run_jobs(1))
        together.append(_run_jobs(2))
    return stats.figure('machine: 2 CPU-bound processes at once (a pure Python loop each)',
                        's', together, '2 x one of them alone', [2 * t for t in alone])


def _run_jobs(count):
    start = time.perf_counter()
    jobs = [subprocess.Popen([sys.executable, '-c', CPU_JOB]) for _ in range(count)]
    for job in jobs:
        job.wait()
    return time.perf_counter() - start


def _row(name, runs, baseline_name, baseline_s, bare_mib, **extra):
    wall = [r['wall_s'] for r in runs]
    memory = [r['peak_tree_rss_mib'] for r in runs]
    row = stats.figure(name, 's', wall, baseline_name, baseline_s, **extra)
    row['peak_memory'] = stats.figure(
        name + ', peak memory', 'MiB (process tree RSS)', memory,
        'bare rclpy node process', bare_mib,
        largest_process_hwm_mib=stats.summary([r['peak_process_hwm_mib'] for r in runs]),
        processes=max(r['processes'] for r in runs))
    return row
