"""`make bench`: how fast and how good, each figure against a baseline measured in this run.

    python bench/run.py              # the full benchmark (~30 min on 2 cores)
    python bench/run.py --quick      # fewer repeats and smaller budgets (~5 min)
    python bench/run.py --only twin,ga
    python bench/run.py --table      # only rewrite bench/README.md's table from the results

Prints a table and writes bench/results.json (for every figure its value, baseline and ratio
with median, spread (q25..q75) and repeats, and the machine, mode and commit it was measured
on; a run of some figures replaces those and keeps the others), then rewrites the table in
bench/README.md from that file. bench/README.md explains the figures and their baselines. Run
it in the ROS shell (`source env.sh`), as `make bench` does.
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
README = os.path.join(HERE, 'README.md')
TABLE_START = '<!-- the table below is written by bench/run.py from bench/results.json -->'
TABLE_END = '<!-- end of the table -->'

# Our own ROS domain (150..160, or CYL_ARM_BENCH_DOMAIN_ID), discovery on this host only: set
# before any rclpy context exists; every child process inherits it.
os.environ['ROS_DOMAIN_ID'] = os.environ.get('CYL_ARM_BENCH_DOMAIN_ID',
                                             str(150 + os.getpid() % 11))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import e2e_figures  # noqa: E402
import ga_figures  # noqa: E402
import graph_figures  # noqa: E402
import numba  # noqa: E402
import pareto_figures  # noqa: E402
import ros_figures  # noqa: E402
import starvation  # noqa: E402
import twin_figures  # noqa: E402


# Figures that need nothing from the others: name -> (key in results.json, its rows from the
# settings). A new figure module registers here and gets its settings in SETTINGS.
INDEPENDENT = {
    'ga': ('4_ga_quality', lambda s: ga_figures.measure(s['ga_seeds'], s['ga_budget'])),
    'pareto': ('6_pareto_front',
               lambda s: pareto_figures.measure(s['pareto_seeds'], s['pareto_generations'])),
    'graph': ('7_ros2_graph', lambda s: graph_figures.measure(s['graph_batches'])),
    'starvation': ('8_starvation', lambda s: starvation.measure(s['starvation_hogs'])),
}
FIGURES = ('twin', 'throughput', 'ros', 'e2e', *INDEPENDENT)


SETTINGS = {
    'full': {'episode_pairs': 41, 'throughput_repeats': 5, 'ros_episodes': 7,
             'ga_seeds': (0, 1, 2, 3, 4), 'ga_budget': 2680, 'e2e_repeats': 1,
             'generation_repeats': 3, 'sizes': twin_figures.POPULATION_SIZES,
             'pareto_seeds': (0, 1, 2), 'pareto_generations': 100, 'graph_batches': 5,
             'starvation_hogs': starvation.HOGS},
    'quick': {'episode_pairs': 11, 'throughput_repeats': 2, 'ros_episodes': 2,
              'ga_seeds': (0, 1), 'ga_budget': 600, 'e2e_repeats': 1, 'generation_repeats': 1,
              'sizes': (1, 20, 200),
              'pareto_seeds': (0,), 'pareto_generations': 20, 'graph_batches': 2,
              'starvation_hogs': starvation.HOGS},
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


def merged(previous, results):
    """`results` with the figures of `previous` it did not measure, each with its own run."""
    runs = dict(previous.get('runs', {}))
    for key in results['figures']:
        runs[key] = {name: results[name] for name in ('mode', 'date', 'machine', 'settings')}
    figures = {**previous.get('figures', {}), **results['figures']}
    return {**results, 'figures': dict(sorted(figures.items())), 'runs': runs}


def _cell(summary, unit=''):
    if summary.get('median') is None:
        return '-'
    return (f'{_fmt(summary["median"])} [{_fmt(summary["q25"])}..{_fmt(summary["q75"])}]'
            + (f' {unit}' if unit else ''))


def markdown_table(results):
    """bench/README.md's table: one line per figure row of the results."""
    lines = ['| figure | value: median [q25..q75] | baseline | ratio: median [q25..q75] '
             '| target | n |', '|---|---|---|---|---|---|']
    for row in _rows(results):
        if 'skipped' in row:
            lines.append(f'| {row["name"]} | skipped: {row["skipped"]} | | | | |')
            continue
        target = ''
        if row.get('target') is not None:
            higher = row['name'].startswith('twin throughput') or row.get('better') == 'higher'
            target = (('≥ ' if higher else '≤ ') + f'{row["target"]:g} '
                      + ('(met)' if row.get('meets_target') else '(**missed**)'))
        lines.append(f'| {row["name"]} | {_cell(row["value"], row["unit"])} | '
                     f'{row["baseline"]["name"]}: {_fmt(row["baseline"]["median"])} | '
                     f'{_cell(row["ratio"])} | {target} | {row["repeats"]} |')
    return '\n'.join(lines)


def write_readme_table(results, path=README):
    with open(path) as stream:
        text = stream.read()
    before, rest = text.split(TABLE_START, 1)
    _, after = rest.split(TABLE_END, 1)
    with open(path, 'w') as stream:
        stream.write(f'{before}{TABLE_START}\n{markdown_table(results)}\n{TABLE_END}{after}')


def measure(only, s, quick, results, progress):
    """Fill results['figures'] with the figures in `only`; returns the notes."""
    notes = []
    c_loop = twin_figures.CLoop()
    try:
        if 'twin' in only:
            progress('twin episode cost against the C loop')
            results['figures']['1_twin_episode'] = [
                twin_figures.episode_cost(c_loop, name, s['episode_pairs'])
                for name in ('paper', '1khz')]
            results['figures']['1b_full_episode'] = [
                twin_figures.full_episode_cost('paper', s['episode_pairs'])]
        if 'throughput' in only or 'e2e' in only:
            progress('population throughput')
            sizes = s['sizes'] if 'throughput' in only else (20,)
            throughput = twin_figures.throughput(c_loop, s['throughput_repeats'], sizes)
            if 'throughput' in only:
                results['figures']['2_throughput'] = throughput
    finally:
        c_loop.close()
    ping_pong_us = None
    if 'ros' in only or 'e2e' in only:
        progress('ROS lockstep step against the ping-pong')
        rows = ros_figures.measure(s['ros_episodes'], node_executors=('single', 'events'))
        ping_pong_us = rows[0]['baseline']['median']
        if 'ros' in only:
            results['figures']['3_ros_step'] = rows
    if 'e2e' in only:
        progress('end to end')
        population_20 = [r for r in throughput if r['population'] == 20]
        episode_s = 1.0 / population_20[-1]['value']['median']  # all threads
        results['figures']['5_end_to_end'] = e2e_figures.measure(
            s['e2e_repeats'], episode_s, ping_pong_us, quick=quick, progress=progress,
            generation_repeats=s['generation_repeats'])
        if s['e2e_repeats'] == 1:
            notes.append('end-to-end figures are single runs (each costs minutes), but for the '
                         f'ros generations ({s["generation_repeats"]} each, alternating)')
    for name, (key, rows_of) in INDEPENDENT.items():
        if name in only:
            progress(name)
            results['figures'][key] = rows_of(s)
    return notes


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats, smaller budgets')
    parser.add_argument('--only', default=','.join(FIGURES),
                        help=f'comma-separated figures among {",".join(FIGURES)}')
    parser.add_argument('--output', default=os.path.join(HERE, 'results.json'))
    parser.add_argument('--table', action='store_true',
                        help='measure nothing: rewrite bench/README.md\'s table from --output')
    args = parser.parse_args(argv)
    previous = {}
    if os.path.exists(args.output):
        with open(args.output) as stream:
            previous = json.load(stream)
    if args.table:
        write_readme_table(previous)
        print(table(previous))
        return 0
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

    def progress(text):
        print(f'[{time.perf_counter() - started:6.0f} s] {text}', file=sys.stderr, flush=True)
        save(results, args.output + '.partial')  # what is done so far, if the run is cut

    notes = measure(only, s, args.quick, results, progress)
    results['machine']['load_average_at_end'] = os.getloadavg()
    results['wall_time_s'] = time.perf_counter() - started
    results['notes'] = notes
    m = results['machine']
    print(f'cyl_arm bench ({mode}), {results["date"]}: {m["cpu"]}, {m["cores"]} cores, '
          f'Python {m["python"]}, numba {m["numba"]}, {m["gcc"]}, {m["rmw"]}; load average '
          f'{m["load_average_at_start"][0]:.1f} at start, {m["load_average_at_end"][0]:.1f} '
          f'at end')
    print(table(results))
    for note in notes:
        print(f'note: {note}')
    everything = merged(previous, results)
    save(everything, args.output)
    if os.path.exists(args.output + '.partial'):
        os.remove(args.output + '.partial')
    if os.path.abspath(args.output) == os.path.join(HERE, 'results.json'):
        write_readme_table(everything)
    print(f'results: {os.path.relpath(args.output)} ({results["wall_time_s"]:.0f} s), '
          'table: bench/README.md')
    return 0


if __name__ == '__main__':
    sys.exit(main())
