"""Figures 1 and 2: the twin's episode cost against a compiled scalar C loop, and population
throughput over 1 and 2 numba threads.

The C loop (bench/episode.c) is compiled here with the machine's gcc (-O3 -march=native, no
fp contraction, so that the roundings are the twin's) into a temporary
directory and called through ctypes; it must give the twin's ISE to 1e-12 relative (checked
before anything is timed). Twin and C calls alternate (ABBA order) so that each ratio compares
two runs made a few milliseconds apart.
"""

import ctypes
import os
import shutil
import subprocess
import tempfile
import time

import numba
import numpy as np
import stats

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.scenarios import get_scenario


HERE = os.path.dirname(os.path.abspath(__file__))
TABLE2 = (2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532)
CONVENTIONAL = (20.0, 1.0, 20.0, 1.0, 20.0, 1.0, 50.0, 50.0, 50.0)
# Table 2 diverges within 0.1 s at 1 kHz (a·Δ/b = 2.7 ≫ 1); 1khz is timed with the
# conventional SMC, which runs all 2000 steps.
EPISODE_GAINS = {'paper': TABLE2, '1khz': CONVENTIONAL}
POPULATION_SIZES = (1, 2, 5, 10, 20, 50, 100, 200)
ISE_TOLERANCE = 1e-12
# 2 threads are never slower than 1, and from this population on they come close to what two
# CPU-bound processes at once get from the machine (figure 5's floor).
LARGE_POPULATION = 50
SPEEDUP_TARGET_LARGE = 1.6

_DOUBLES = ctypes.POINTER(ctypes.c_double)
_INTS = ctypes.POINTER(ctypes.c_int64)


def gcc_version():
    out = subprocess.run(['gcc', '--version'], capture_output=True, text=True, check=True)
    return out.stdout.splitlines()[0]


class CLoop:
    """bench/episode.c, compiled with gcc -O3 -march=native and loaded through ctypes."""

    def __init__(self):
        self.directory = tempfile.mkdtemp(prefix='cyl_arm_bench_c_')
        self.library_path = os.path.join(self.directory, 'episode.so')
        self.command = ['gcc', '-O3', '-march=native', '-ffp-contract=off', '-shared', '-fPIC',
                        '-o', self.library_path,
                        os.path.join(HERE, 'episode.c'), '-lm']
        subprocess.run(self.command, check=True)
        self.library = ctypes.CDLL(self.library_path)
        self.library.episode.restype = ctypes.c_double
        self.library.episode.argtypes = [_DOUBLES] * 6 + [ctypes.c_int64] * 3 + [_INTS] * 2

    def close(self):
        shutil.rmtree(self.directory, ignore_errors=True)

    def episode_call(self, twin, genes):
        """A no-argument callable running one C episode of `genes`; returns (ISE, status)."""
        scenario = twin.scenario
        if twin.disturbances.shape[0] or int(twin.settings[0]) != 0 or twin.settings[1] > 0.0:
            raise ValueError('the C loop has the sign law and no disturbance only')
        keep = {
            'genes': np.ascontiguousarray(genes, dtype=float),
            'reference': np.ascontiguousarray(twin.desired),
            'nominal': np.ascontiguousarray(twin.nominal),
            'plant': np.ascontiguousarray(twin.plant),
            'limit': np.ascontiguousarray(twin.settings[4:7]),
            'x0': np.ascontiguousarray(twin.x0),
            'status': np.zeros(1, np.int64), 'last': np.zeros(1, np.int64)}
        args = [keep[k].ctypes.data_as(_DOUBLES)
                for k in ('genes', 'reference', 'nominal', 'plant', 'limit', 'x0')]
        args += [scenario.period_ns, scenario.substeps, scenario.steps,
                 keep['status'].ctypes.data_as(_INTS), keep['last'].ctypes.data_as(_INTS)]
        function = self.library.episode

        def call(keep=keep):
            return function(*args), int(keep['status'][0])
        return call


def check_same_ise(c_call, twin, genes):
    """The C loop is the twin's arithmetic: same ISE to 1e-12 relative, or stop here."""
    c_ise, c_status = c_call()
    twin_ise = float(twin.fitness(np.asarray(genes)[None])[0])
    episode_ise = twin.episode(genes).metrics['ise']
    relative = abs(c_ise - twin_ise) / abs(twin_ise)
    if c_status != RUNNING or relative > ISE_TOLERANCE or twin_ise != episode_ise:
        raise AssertionError(f'{twin.scenario.name}: C loop ISE {c_ise!r} (status {c_status}) '
                             f'!= twin ISE {twin_ise!r} (relative {relative:.3g})')
    return {'c_ise': c_ise, 'twin_ise': twin_ise, 'relative_difference': relative}


def episode_cost(c_loop, scenario_name, repeats):
    """Figure 1 for one scenario: Twin.fitness of one individual / one C episode."""
    twin = Twin(get_scenario(scenario_name))
    genes = np.array(EPISODE_GAINS[scenario_name])
    c_call = c_loop.episode_call(twin, genes)
    numba.set_num_threads(1)
    check = check_same_ise(c_call, twin, genes)  # also compiles/loads the kernels
    population = genes[None]
    twin_times, c_times = [], []
    for r in range(repeats):
        pair = ((twin_times, lambda: twin.fitness(population)), (c_times, c_call))
        for times, call in (pair if r % 2 == 0 else pair[::-1]):
            times.append(stats.timed(call)[0])
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    steps = twin.scenario.steps
    return stats.figure(
        f'twin episode, {scenario_name} ({steps} steps)', 'ms/episode',
        [t * 1e3 for t in twin_times], 'C scalar loop (gcc -O3)', [t * 1e3 for t in c_times],
        target=1.5, gains='table2' if genes.tolist() == list(TABLE2) else 'conventional_smc',
        ise_check=check, ns_per_step_twin=stats.summary([t / steps * 1e9 for t in twin_times]),
        ns_per_step_c=stats.summary([t / steps * 1e9 for t in c_times]), numba_threads=1)


def full_episode_cost(scenario_name, repeats):
    """Figure 1b: one episode with its traces and every metric of SPEC 3 (Twin.episode, what
    `evaluate` times) / the fitness-only episode (Twin.fitness of one individual)."""
    twin = Twin(get_scenario(scenario_name))
    genes = np.array(EPISODE_GAINS[scenario_name])
    numba.set_num_threads(1)
    twin.episode(genes)  # compile or load the kernels outside the timing
    twin.fitness(genes[None])
    full_times, fitness_times = [], []
    for r in range(repeats):
        pair = ((full_times, lambda: twin.episode(genes)),
                (fitness_times, lambda: twin.fitness(genes[None])))
        for times, call in (pair if r % 2 == 0 else pair[::-1]):
            times.append(stats.timed(call)[0])
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return stats.figure(
        f'episode with traces and all metrics, {scenario_name}', 'ms/episode',
        [t * 1e3 for t in full_times], 'fitness-only episode (Twin.fitness)',
        [t * 1e3 for t in fitness_times], target=2.0, numba_threads=1)


def stable_population(n, seed=0):
    """Random gain sets that run the whole episode at 10 kHz and 1 kHz (a/b·Δ ≪ 1)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(5.0, 40.0, (n, 3))
    b = rng.uniform(0.5, 2.0, (n, 3))
    lam = rng.uniform(10.0, 100.0, (n, 3))
    return np.concatenate([np.stack([a, b], axis=2).reshape(n, 6), lam], axis=1)


def throughput(c_loop, repeats, sizes=POPULATION_SIZES, threads=(1, 2), c_episodes=5):
    """Figure 2: episodes per second of Twin.fitness in `paper`, against the C loop's rate on
    one core (c_episodes of the same individuals, run next to each measurement)."""
    twin = Twin(get_scenario('paper'))
    population = stable_population(max(sizes))
    fitness = twin.fitness(population)
    if not np.all(fitness < 1e6):
        raise AssertionError('throughput population: some episodes diverged')
    c_calls = [c_loop.episode_call(twin, genes) for genes in population[:c_episodes]]

    def c_rate():
        seconds = sum(stats.timed(call)[0] for call in c_calls)
        return len(c_calls) / seconds

    available = numba.config.NUMBA_NUM_THREADS
    threads = [n for n in threads if n <= available]
    values, baseline, cores = {}, {}, {}
    for n in sizes:
        for r in range(repeats):
            # The thread counts alternate within each repeat (1, 2 then 2, 1): the speed-up
            # pairs two runs made a moment apart, under the same load.
            for n_threads in (threads if r % 2 == 0 else threads[::-1]):
                numba.set_num_threads(n_threads)
                twin.fitness(population[:2])  # wake the thread pool
                baseline.setdefault((n_threads, n), []).append(c_rate())
                cpu_before = time.process_time()
                seconds, _ = stats.timed(twin.fitness, population[:n])
                # CPU seconds of the process per wall second: how many cores the threads
                # got (on a shared machine 2 threads cannot give 2x on 1.3 free cores).
                cores.setdefault((n_threads, n), []).append(
                    (time.process_time() - cpu_before) / seconds)
                values.setdefault((n_threads, n), []).append(n / seconds)
    numba.set_num_threads(available)
    rows = []
    for n_threads in threads:
        for n in sizes:
            key = (n_threads, n)
            rows.append(stats.figure(
                f'twin throughput, paper, population {n}, {n_threads} thread(s)',
                'episodes/s', values[key], 'C scalar loop, 1 core', baseline[key],
                better='higher', population=n, numba_threads=n_threads,
                cores_used=stats.summary(cores[key])))
    if 1 in threads and 2 in threads:
        for n in sizes:
            rows.append(stats.figure(
                f'twin throughput, paper, population {n}, 2 threads against 1', 'episodes/s',
                values[2, n], '1 thread, same repeats', values[1, n], better='higher',
                target=SPEEDUP_TARGET_LARGE if n >= LARGE_POPULATION else 1.0,
                population=n, numba_threads=2))
    return rows
