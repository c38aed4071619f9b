"""`make bench`: how fast and how good, each figure against a baseline measured in this run.

    python bench/run.py              # the full benchmark (~25 min on 2 cores)
    python bench/run.py --quick      # fewer repeats and smaller budgets (~3 min)
    python bench/run.py --only twin,ga

Prints a table and writes bench/results.json (machine, date, and for every figure its value,
baseline and ratio with median, spread (q25..q75) and repeats). bench/README.md explains the
figures and their baselines. Run it in the ROS shell (`source env.sh`), as `make bench` does.
"""

import argparse
from datetime import datetime
from datetime import timezone
import json
import os
import platform
import subprocess
import sys
import time


HERE = os.path.dirname(os.path.abspath(__file__))
FIGURES = ('twin', 'throughput', 'ros', 'ga', 'e2e', 'pareto', 'starvation')

# Our own ROS domain (150..160, or CYL_ARM_BENCH_DOMAIN_ID), discovery on this host only: set
# before any rclpy context exists; every child process inherits it.
os.environ['ROS_DOMAIN_ID'] = os.environ.get('CYL_ARM_BENCH_DOMAIN_ID',
                                             str(150 + os.getpid() % 11))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import e2e_figures  # noqa: E402
import ga_figures  # noqa: E402
import numba  # noqa: E402
import pareto_figures  # noqa: E402
import ros_figures  # noqa: E402
import starvation  # noqa: E402
import twin_figures  # noqa: E402


SETTINGS = {
    'full': {'episode_pairs': 41, 'throughput_repeats': 5, 'ros_episodes': 7,
             'ga_seeds': (0, 1, 2, 3, 4), 'ga_budget': 2680, 'e2e_repeats': 1,
             'generation_repeats': 3, 'sizes': twin_figures.POPULATION_SIZES,
             'pareto_seeds': (0, 1, 2), 'pareto_generations': 100},
    'quick': {'episode_pairs': 11, 'throughput_repeats': 2, 'ros_episodes': 2,
              'ga_seeds': (0, 1), 'ga_budget': 600, 'e2e_repeats': 1, 'generation_repeats': 1,
              'sizes': (1, 20, 200),
              'pareto_seeds': (0,), 'pareto_generations': 20},
}


def machine():
    model = platform.processor() or 'unknown'
    try:
        with open('/proc/cpuinfo') as stream:
            for line in stream:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=HERE,
                                capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no', '--',
                                'ros2_ws/src'], cwd=os.path.dirname(HERE),
                               capture_output=True, text=True).stdout.split('\n')
    except OSError:
        commit, dirty = '', []
    return {'cpu': model, 'cores': os.cpu_count(), 'python': platform.python_version(),
            'platform': platform.platform(), 'numba': numba.__version__,
            'numba_threads': numba.config.NUMBA_NUM_THREADS,
            'gcc': twin_figures.gcc_version(),
            'rmw': os.environ.get('RMW_IMPLEMENTATION', ''),
            'ros_domain_id': os.environ['ROS_DOMAIN_ID'], 'git_commit': commit,
            'uncommitted_in_ros2_ws_src': [line[3:] for line in dirty if line.strip()],
            'load_average_at_start': os.getloadavg()}


def _fmt(value, digits=3):
    if value is None:
        return '-'
    if abs(value) >= 1000:
        return f'{value:.0f}'
    return f'{value:.{digits}g}'


def _rows(results):
    for figure in results['figures'].values():
        for row in figure:
            yield row
            if 'peak_memory' in row:
                yield row['peak_memory']


def table(results):
    lines = []
    header = (f'{"figure":<66} {"median [q25..q75]":>26} {"baseline":>10} '
              f'{"ratio [q25..q75]":>22} {"target":>7} {"n":>3}')
    lines += [header, '-' * len(header)]
    for row in _rows(results):
        if 'skipped' in row:
            lines.append(f'{row["name"]:<66} skipped: {row["skipped"]}')
            continue
        v, b, r = row['value'], row['baseline'], row['ratio']
        value = f'{_fmt(v["median"])} [{_fmt(v["q25"])}..{_fmt(v["q75"])}] {row["unit"]}'
        ratio = f'{r["median"]:.3g} [{r["q25"]:.3g}..{r["q75"]:.3g}]'
        target = ''
        if row.get('target') is not None:
            higher = row['name'].startswith('twin throughput') or row.get('better') == 'higher'
            sign = '>=' if higher else '<='
            target = f'{sign}{row["target"]:g} ' + ('ok' if row.get('meets_target') else 'MISS')
        lines.append(f'{row["name"]:<66} {value:>26} {_fmt(b["median"]):>10} {ratio:>22} '
                     f'{target:>7} {row["repeats"]:>3}')
        if 'speedup_2_over_1_thread' in row:
            up = row['speedup_2_over_1_thread']
            lines.append(f'{"  2 threads / 1 thread (same repeats)":<66} {"":>26} {"":>10} '
                         f'{up["median"]:.3g} [{up["q25"]:.3g}..{up["q75"]:.3g}]'
                         f'  cores used {row["cores_used"]["median"]:.2f}')
    baselines = {}
    for row in _rows(results):
        if 'baseline' in row:
            baselines.setdefault(row['baseline']['name'], row['unit'])
    lines.append('')
    lines.append('baselines: ' + '; '.join(baselines))
    return '\n'.join(lines)


def save(results, path):
    with open(path, 'w') as stream:
        json.dump(results, stream, indent=1)
        stream.write('\n')


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats, smaller budgets')
    parser.add_argument('--only', default=','.join(FIGURES),
                        help=f'comma-separated figures among {",".join(FIGURES)}')
    parser.add_argument('--output', default=os.path.join(HERE, 'results.json'))
    args = parser.parse_args(argv)
    only = [f.strip() for f in args.only.split(',') if f.strip()]
    unknown = set(only) - set(FIGURES)
    if unknown:
        parser.error(f'--only: unknown figures {sorted(unknown)}; known: {", ".join(FIGURES)}')
    mode = 'quick' if args.quick else 'full'
    s = SETTINGS[mode]
    started = time.perf_counter()
    results = {'mode': mode, 'date': datetime.now(timezone.utc).isoformat(timespec='seconds'),
               'machine': machine(), 'settings': {k: list(v) if isinstance(v, tuple) else v
                                                  for k, v in s.items()},
               'figures': {}}
    notes = []

    def progress(text):
        print(f'[{time.perf_counter() - started:6.0f} s] {text}', file=sys.stderr, flush=True)
        save(results, args.output + '.partial')  # what is done so far, if the run is cut

    c_loop = twin_figures.CLoop()
    try:
        if 'twin' in only:
            progress('1. twin episode cost against the C loop')
            results['figures']['1_twin_episode'] = [
                twin_figures.episode_cost(c_loop, name, s['episode_pairs'])
                for name in ('paper', '1khz')]
            results['figures']['1b_full_episode'] = [
                twin_figures.full_episode_cost('paper', s['episode_pairs'])]
        if 'throughput' in only or 'e2e' in only:
            progress('2. population throughput')
            sizes = s['sizes'] if 'throughput' in only else (20,)
            throughput = twin_figures.throughput(c_loop, s['throughput_repeats'], sizes)
            if 'throughput' in only:
                results['figures']['2_throughput'] = throughput
    finally:
        c_loop.close()
    ping_pong_us = None
    if 'ros' in only or 'e2e' in only:
        progress('3. ROS lockstep step against the ping-pong')
        rows = ros_figures.measure(s['ros_episodes'], node_executors=('single', 'events'))
        ping_pong_us = rows[0]['baseline']['median']
        if 'ros' in only:
            results['figures']['3_ros_step'] = rows
    if 'ga' in only:
        progress('4. GA quality at the paper budget')
        results['figures']['4_ga_quality'] = ga_figures.measure(s['ga_seeds'], s['ga_budget'])
    if 'e2e' in only:
        progress('5. end to end')
        population_20 = [r for r in throughput if r['population'] == 20]
        episode_s = 1.0 / population_20[-1]['value']['median']  # all threads
        results['figures']['5_end_to_end'] = e2e_figures.measure(
            s['e2e_repeats'], episode_s, ping_pong_us, quick=args.quick, progress=progress,
            generation_repeats=s['generation_repeats'])
        if s['e2e_repeats'] == 1:
            notes.append('end-to-end figures are single runs (each costs minutes), but for the '
                         f'ros generations ({s["generation_repeats"]} each, alternating)')
    if 'pareto' in only:
        progress('6. deployment front against pymoo NSGA2')
        results['figures']['6_pareto_front'] = pareto_figures.measure(
            s['pareto_seeds'], s['pareto_generations'])
    if 'starvation' in only:
        progress('7. the realtime loop under 0-3 CPU hogs')
        results['figures']['7_starvation'] = starvation.measure()
    results['machine']['load_average_at_end'] = os.getloadavg()
    results['wall_time_s'] = time.perf_counter() - started
    results['notes'] = notes
    save(results, args.output)
    if os.path.exists(args.output + '.partial'):
        os.remove(args.output + '.partial')
    m = results['machine']
    print(f'cyl_arm bench ({mode}), {results["date"]}: {m["cpu"]}, {m["cores"]} cores, '
          f'Python {m["python"]}, numba {m["numba"]}, {m["gcc"]}, {m["rmw"]}; load average '
          f'{m["load_average_at_start"][0]:.1f} at start, {m["load_average_at_end"][0]:.1f} '
          f'at end')
    print(table(results))
    for note in notes:
        print(f'note: {note}')
    print(f'results: {os.path.relpath(args.output)} ({results["wall_time_s"]:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
