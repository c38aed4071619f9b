"""Soak: a long `evaluation: ros` run on 2 spawned workers, memory of every process over time.

    source env.sh && python bench/soak.py [--episodes 400] [--scenario 1khz_quick]

Runs `ros2 run cyl_arm_ga optimizer` as a user would, in a ROS domain and namespace of its own
(`-r __ns:=/soak`, workers /soak/w1 and /soak/w2), and while it runs:
- samples VmRSS of the optimizer and of each of its child processes (/proc/<pid>/status)
  every `--interval` seconds, with the evaluations so far (from checkpoint.json);
- counts the episodes the workers finish from their `sim/status` (one `done` or `diverged`
  status per episode), in this process over DDS;
- looks for zombies among the optimizer's children at every sample.
At the end it checks that memory stayed flat (each process's RSS at its last sample within
`--bound` MiB of its RSS once the first generation was done, the warm-up: compiled kernels
loaded, DDS matched), that no episode was lost or duplicated (finished on the workers ==
the GA's evaluations + those re-run after a worker failure; the result equal to the same
run on the twin), no zombie was seen and no process of the run is left. Prints one JSON
object with the figures; exit code 1 if a check fails. A benchmark, not a test (minutes).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from cyl_arm_ga.workers.processes import executable


NAMESPACE = '/soak'
RESULT_KEYS = ('best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason')


def rss_mib(pid):
    try:
        with open(f'/proc/{pid}/status') as stream:
            for line in stream:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def children(pid):
    """{child pid: (state, label)} of `pid`'s children, label like 'w1/sim'."""
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as stream:
                fields = stream.read().rpartition(')')[2].split()
            if int(fields[1]) != pid:
                continue
            with open(f'/proc/{entry}/cmdline', 'rb') as stream:
                arguments = [a.decode() for a in stream.read().split(b'\0') if a]
        except OSError:
            continue
        label = '?'
        for argument in arguments:
            if argument.startswith(f'__ns:={NAMESPACE}/'):
                label = argument[len(f'__ns:={NAMESPACE}/'):]
        node = 'sim' if any(a.endswith('cyl_arm_sim/sim') for a in arguments) else 'smc'
        found[int(entry)] = (fields[0], f'{label}/{node}' if arguments else '(zombie)')
    return found


def evaluations_so_far(output):
    try:
        with open(os.path.join(output, 'checkpoint.json')) as stream:
            return json.load(stream)['ga']['evaluations']
    except (OSError, ValueError, KeyError, IndexError):
        return 0


class EpisodeCounter:
    """Counts the workers' finished episodes from their sim/status, on a thread of its own."""

    def __init__(self, workers):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('soak_counter', context=self.context)
        self.finished = {}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions = [
            self.node.create_subscription(DiagnosticStatus, f'{NAMESPACE}/w{i + 1}/sim/status',
                                          self._callback(f'w{i + 1}'), qos)
            for i in range(workers)]
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def _callback(self, worker):
        def count(msg):
            status = {kv.key: kv.value for kv in msg.values}.get('status')
            if status in ('done', 'diverged'):
                self.finished[worker] = self.finished.get(worker, 0) + 1
        return count

    def close(self):
        rclpy.try_shutdown(context=self.context)  # ends the spin
        self.thread.join(timeout=10.0)
        self.executor.shutdown()
        self.node.destroy_node()


def optimizer_command(output, settings, namespace=None):
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    for parameter in (f'output_dir:={output}', *settings):
        command += ['-p', parameter]
    return command


def slope(points):
    """Least-squares RSS trend in MiB per 100 episodes over (t, evaluations, rss) points."""
    xs = [p[1] for p in points]
    ys = [p[2] for p in points]
    n = len(xs)
    mean_x, mean_y = sum(xs) / n, sum(ys) / n
    spread = sum((x - mean_x) ** 2 for x in xs)
    if spread == 0:
        return None
    trend = sum((x - mean_x) * (y - mean_y) for x, y in zip(xs, ys)) / spread
    return round(100.0 * trend, 2)


def growth(samples, warm_at):
    """Per process (label, pid): RSS once warm, at the end, max, and end - warm (MiB)."""
    series = {}
    for sample in samples:
        for key, rss in sample['rss'].items():
            series.setdefault(key, []).append((sample['t'], sample['evaluations'], rss))
    figures = {}
    for key, points in series.items():
        warm = [p for p in points if p[0] >= warm_at] or points
        figures[key] = {'warm_mib': round(warm[0][2], 1), 'end_mib': round(warm[-1][2], 1),
                        'max_mib': round(max(p[2] for p in warm), 1),
                        'growth_mib': round(warm[-1][2] - warm[0][2], 1),
                        'mib_per_100_episodes': slope(warm),
                        'samples': len(warm), 'from_evaluation': warm[0][1],
                        'to_evaluation': warm[-1][1]}
    return figures


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--episodes', type=int, default=400, help='about this many episodes')
    parser.add_argument('--scenario', default='1khz_quick')
    parser.add_argument('--population', type=int, default=20)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--interval', type=float, default=1.0, help='s between samples')
    parser.add_argument('--bound', type=float, default=10.0,
                        help='MiB an RSS may grow after the first generation')
    parser.add_argument('--domain', type=int, default=199, help='ROS_DOMAIN_ID of the soak')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    elites = -(-args.population // 20)  # ceil(5 %), the default elite count
    generations = max(1, round((args.episodes - args.population)
                               / (args.population - elites)))
    settings = (f'scenario:={args.scenario}', f'population_size:={args.population}',
                f'max_generations:={generations}', f'seed:={args.seed}',
                'stall_generations:=100000', 'fitness_limit:=0.0', 'verify:=none',
                'record:=none')
    work = tempfile.mkdtemp(prefix='cyl_arm_soak_')
    twin = subprocess.run(optimizer_command(os.path.join(work, 'twin'), settings),
                          capture_output=True, text=True, timeout=3600)
    if twin.returncode != 0:
        sys.exit(f'soak: the twin run failed:\n{twin.stderr}')

    counter = EpisodeCounter(args.workers)
    output = os.path.join(work, 'ros')
    log = open(os.path.join(work, 'optimizer.log'), 'w')
    started = time.monotonic()
    optimizer = subprocess.Popen(
        optimizer_command(output, (*settings, 'evaluation:=ros', f'workers:={args.workers}'),
                          namespace=NAMESPACE),
        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    samples, zombies, warm_at, seen = [], [], None, set()
    try:
        while optimizer.poll() is None:
            t = time.monotonic() - started
            rss = {}
            optimizer_rss = rss_mib(optimizer.pid)
            if optimizer_rss is not None:
                rss[f'optimizer:{optimizer.pid}'] = optimizer_rss
            for pid, (state, label) in children(optimizer.pid).items():
                seen.add(pid)
                if state == 'Z':
                    zombies.append({'t': round(t, 1), 'pid': pid, 'label': label})
                    continue
                value = rss_mib(pid)
                if value is not None:
                    rss[f'{label}:{pid}'] = value
            evaluations = evaluations_so_far(output)
            if warm_at is None and evaluations >= args.population:
                warm_at = t
            samples.append({'t': round(t, 2), 'evaluations': evaluations, 'rss': rss})
            time.sleep(args.interval)
    finally:
        if optimizer.poll() is None:
            optimizer.terminate()
        optimizer.wait()
        log.close()
    wall = time.monotonic() - started
    time.sleep(2.0)  # the last statuses
    finished = dict(counter.finished)
    counter.close()

    result = {}
    if optimizer.returncode == 0:
        with open(os.path.join(output, 'result.json')) as stream:
            result = json.load(stream)
    with open(os.path.join(work, 'twin', 'result.json')) as stream:
        reference = json.load(stream)
    left = sorted(pid for pid in seen if os.path.exists(f'/proc/{pid}'))
    memory = growth(samples, warm_at if warm_at is not None else 0.0)
    episodes = sum(finished.values())
    replacements = result.get('worker_replacements', 0)
    checks = {
        'completed': optimizer.returncode == 0,
        'same_result_as_the_twin': bool(result) and all(
            result[k] == reference[k] for k in RESULT_KEYS),
        'no_episode_lost_or_duplicated': bool(result) and (
            result['evaluations'] <= episodes <= result['evaluations'] + replacements),
        'memory_flat': all(abs(m['growth_mib']) <= args.bound for m in memory.values()),
        'no_zombie': not zombies,
        'no_process_left': not left,
    }
    report = {
        'scenario': args.scenario, 'workers': args.workers, 'population': args.population,
        'generations': generations, 'evaluations': result.get('evaluations'),
        'episodes_finished_on_workers': finished, 'worker_replacements': replacements,
        'wall_time_s': round(wall, 1),
        'episodes_per_s': round(episodes / wall, 2) if wall else None,
        'rss_bound_mib': args.bound, 'warm_after_s': warm_at, 'memory': memory,
        'samples': len(samples), 'zombies': zombies, 'left': left, 'checks': checks,
        'run_directory': work,
    }
    print(json.dumps(report, indent=2))
    return 0 if all(checks.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
