"""Objective ise's search: the GA (cyl_arm_ga.ga) on the ISE of one EpisodeSpec, the
paper's tuning (SPEC 5), as a run.Run drives it.

Its problem is a TwinProblem or a RosProblem of the run's EpisodeSpec (cyl_arm_ga.tuning.problems),
the one value that says what every episode runs, on the twin and over ROS alike; it starts
where ise_start says (directory, settings, checkpoint). Over ROS it records the episodes
into the run bag (record 'all'), verifies the best gains against the twin (verify
'improvements' or 'final'), and writes result.json and best_gains.yaml.
"""

import math
import time

import numpy as np

from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_ga.ga import GA
from cyl_arm_ga.strict_json import dumps
from cyl_arm_ga.tuning.divergences import diverged_cell
from cyl_arm_ga.tuning.divergences import DivergenceLog
from cyl_arm_ga.tuning.divergences import worst_reason
from cyl_arm_ga.tuning.ise_start import SETTINGS_OF_THE_RUN
from cyl_arm_ga.tuning.ise_start import start_run
from cyl_arm_ga.tuning.ise_summary import deployment_warning
from cyl_arm_ga.tuning.problems import genes_dict
from cyl_arm_ga.tuning.problems import RosProblem
from cyl_arm_ga.tuning.problems import TwinProblem
from cyl_arm_ga.tuning.run import HEADER_EVERY
from cyl_arm_ga.tuning.run import PrintLogger
from cyl_arm_ga.tuning.run import Run
from cyl_arm_ga.tuning.run import Search
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import sine_parameters


class GASearch(Search):
    objective = 'ise'

    def __init__(self, problem, start):
        """The GA on `problem` (a TwinProblem or RosProblem of start.spec, or any problem of
        cyl_arm_ga.tuning.problems) from `start` (ise_start.start_run)."""
        self.problem = problem
        self.spec = problem.spec
        self.scenario = self.spec.scenario
        settings = start.settings
        self.records = settings.record != 'none'
        if start.checkpoint is not None:
            self.algorithm = self.ga = GA.from_state_dict(start.checkpoint['ga'])
            self.elapsed_before = start.checkpoint['elapsed_s']
            self.verified = start.checkpoint.get('verified', [])
        else:
            self.algorithm = self.ga = GA(settings.ga)
            self.elapsed_before = 0.0
            self.verified = []
        self.episodes_recorded = 0
        self.timing = {}
        self.divergences = DivergenceLog(
            start.directory, ('where', 'reason', 'diverged_at', 'fitness', *GENE_NAMES),
            resume=start.checkpoint is not None)
        self._diverged = []   # this generation's: (individual, where, episode, genes)

    @property
    def history(self):
        return self.ga.history

    def config_of(self, genes):
        """The ControllerConfig of a gain set in this run (law, φ, torque limit)."""
        return self.spec.with_genes(genes).controller

    # -- one generation, as run.Run asks ---------------------------------------------------
    def before_search(self):
        """The workers ready (and recording, with record 'all') before the first episode."""
        self.started = time.monotonic()
        if self.pool is not None:
            self.pool.wait_ready()
            if self.bag is not None and self.settings.record == 'all':
                self.run.start_recorder()
        self.search_started = time.monotonic()

    def opening_line(self):
        s = self.settings
        return (f'cyl_arm optimizer: scenario {self.scenario.name}, law {s.law}, '
                f'evaluation {s.evaluation}, seed {s.seed}, run directory '
                f'{self.directory.given}')

    def best(self):
        return self.ga.best_f

    def tell(self, population, fitness):
        self.ga.tell(fitness)

    def row(self, population, fitness, elapsed):
        """The GA's history row of the generation, with its time and divergences."""
        row = dict(self.ga.history[-1], elapsed_s=elapsed,
                   **self._divergence_columns(fitness))
        self.ga.history[-1] = row
        return row

    def after_generation(self, row, best_before):
        s = self.settings
        if s.verify == 'improvements' and self.ga.best_f < best_before:
            self.verify(self.ga.best_x, record=s.record == 'all')

    def checkpoint(self, elapsed):
        s = self.settings
        return {'settings': {k: s.value(k) for k in SETTINGS_OF_THE_RUN},
                'ga': self.ga.state_dict(), 'elapsed_s': elapsed, 'verified': self.verified}

    def write_history(self):
        self.directory.write_history(self.ga.history)

    def stopped_line(self):
        return f'ga stopped because {self.ga.message}.'

    def finish(self, started):
        """Where the run's seconds went (for the closing lines), the final verification
        over ROS, the result files."""
        s = self.settings
        self.timing = {'workers_ready_s': self.search_started - started,
                       'search_s': time.monotonic() - self.search_started}
        final = None
        if s.verify != 'none' or s.record != 'none':
            verify_started = time.monotonic()
            final = self.verify(self.ga.best_x, record=True)
            self.timing['verification_s'] = time.monotonic() - verify_started
        wall = self.elapsed_before + time.monotonic() - started
        return self.write_results(wall, final)

    def evaluate(self, population):
        """The fitness of a generation, from the run's problem; each diverged episode is
        kept for the generation's row and diverged.csv (and logged at debug level), and over
        ROS with record 'all' each episode is marked in the bag."""
        self._diverged = []
        if not isinstance(self.problem, RosProblem):
            evaluation = self.problem(population)
            for index, (genes, episode) in enumerate(zip(population, evaluation.episodes)):
                if episode.diverged:
                    self._note_divergence(index, 'twin', genes, episode)
            return evaluation.fitness
        record = self.bag is not None and self.settings.record == 'all'

        def finished(index, spec, episode, namespace):
            if episode.diverged:
                self._note_divergence(index, namespace, spec.controller.genes, episode)
            if record:
                self._mark_episode(index, spec, episode, namespace)

        evaluation = self.problem(population, publish_diagnostics=record, on_episode=finished,
                                  on_spin=self.recorder.drain if record else None)
        if record:
            self.recorder.drain_until_quiet()
        return list(evaluation.fitness)

    def _note_divergence(self, index, where, genes, episode):
        """A diverged episode costs the penalty fitness and the GA goes on: a count in the
        generation's row, a row of diverged.csv, a debug line."""
        self._diverged.append((index, where, episode, [float(v) for v in genes]))
        gains = ', '.join(f'{name}={value:.4g}' for name, value in zip(GENE_NAMES, genes))
        self.logger.debug(f'episode diverged on {where} ({episode.reason} at t = '
                          f'{episode.diverged_at:g} s): fitness {episode.fitness:g}, {gains}')

    def _divergence_columns(self, fitness):
        """The generation's median fitness over the episodes that stayed bounded, how many
        diverged and the worst reason; the diverged ones go to diverged.csv."""
        generation = self.ga.history[-1]['generation']
        for index, where, episode, genes in sorted(self._diverged, key=lambda d: d[0]):
            self.divergences.add(generation, index, (where, episode.reason,
                                                     episode.diverged_at, episode.fitness,
                                                     *genes))
        diverged = {index for index, *_ in self._diverged}
        bounded = [float(f) for i, f in enumerate(fitness) if i not in diverged]
        return {'median': float(np.median(bounded)) if bounded else None,
                'diverged': len(diverged),
                'diverged_reason': worst_reason(e.reason for _, _, e, _ in self._diverged)}

    def _mark_episode(self, index, spec, episode, namespace):
        """An /optimizer/episode marker: which gains and fitness the recorded episode had."""
        from std_msgs.msg import String  # a recorded run only: tune() on the twin needs none
        config = spec.controller
        self.episodes_recorded += 1
        start_ns = episode.start_time_ns or time.time_ns()
        marker = String(data=dumps({
            'episode': self.episodes_recorded, 'generation': self.ga.generation + 1,
            'worker': namespace, 'gains': genes_dict(config.genes), 'law': config.law,
            'scenario': self.scenario.name, 'fitness': episode.fitness,
            'diverged': episode.diverged, 'reason': episode.reason,
            'start_time_ns': start_ns}))
        self.sink.episode(marker)
        self.bag.write_message(self.sink.topic('episode'), marker, log_time_ns=start_ns)

    def verify(self, genes, record):
        """The gains over ROS against the twin: every metric equal to 1e-9 relative."""
        spec = self.spec.with_genes(genes)
        config = spec.controller
        if record and self.bag is not None and self.recorder is None:
            self.run.start_recorder()
        recording = record and self.recorder is not None
        gains = genes_dict(config.genes)
        ros, twin, difference = self.run.verify(
            spec, f'for {gains}', publish_diagnostics=record,
            on_episode=self._mark_episode if recording else None,
            on_spin=self.recorder.drain if recording else None)
        drain_started = time.monotonic()
        if record and self.recorder is not None:
            self.recorder.drain_until_quiet()
        self.timing['recording_drain_s'] = time.monotonic() - drain_started
        self.timing['recorded'] = recording
        check = {'gains': gains, 'ros_fitness': ros.fitness, 'twin_fitness': twin.fitness,
                 'max_relative_difference': difference}
        self.verified.append(check)
        self.logger.info(
            f'verified over ROS: fitness {ros.fitness:.10g}, twin {twin.fitness:.10g}, '
            f'largest relative difference {check["max_relative_difference"]:.2g}')
        return {'ros': ros, 'twin': twin, 'check': check}

    def report(self, row):
        g = row['generation']
        if g % HEADER_EVERY == 0:
            self.out('\n                                  Best           Mean      Stall\n'
                     'Generation         Func-count        f(x)           f(x)    Generations'
                     '    Diverged')
        mean = row['mean'] if row['mean'] is not None else math.inf
        cell = diverged_cell(row.get('diverged', 0), row.get('diverged_reason', ''), 14)
        self.out(f'{g:5d}         {row["evaluations"]:10d}    {row["best"]:11.5g}    '
                 f'{mean:11.5g}    {row["stall"]:5d}{cell}')
        self.sink.progress(row)
        if self.bag is not None:
            from std_msgs.msg import Float64
            now = time.time_ns()
            # the topics as published (under the node's name)
            self.bag.write_message(self.sink.topic('best'),
                                   Float64(data=float(row['best'])), log_time_ns=now)
            self.bag.write_message(self.sink.topic('mean'),
                                   Float64(data=float(mean)), log_time_ns=now)

    def write_results(self, wall, final):
        ga, s = self.ga, self.settings
        best = self.config_of(ga.best_x)
        table2 = load_preset('table2')
        table2_episode = twin_episode(self.spec.with_genes(table2.genes))
        best_episode = twin_episode(self.spec.with_genes(best.genes))
        best_point = {'genes': genes_dict(best.genes), 'ise': ga.best_f}
        result = {
            'objective': self.objective,
            'success': not best_episode.diverged,
            'best_fitness': ga.best_f,
            'best_genes': genes_dict(best.genes),
            'chosen': best_point,
            'front': [best_point],   # the GA's front: its best point
            'generations': ga.generation,
            'evaluations': ga.evaluations,
            'stop_reason': ga.stop_reason,
            'message': f'ga stopped because {ga.message}.',
            'wall_time_s': wall,
            'scenario': self.scenario.name,
            'model': self.scenario.model,
            'seed': s.seed,
            'evaluation': s.evaluation,
            'backend': s.evaluation,
            'law': s.law,
            'boundary_layer': s.boundary_layer,
            'reference': sine_parameters(self.spec.reference),
            'ga_settings': {k: v for k, v in vars(ga.options).items()},
            'best_metrics': best_episode.metrics,
            'table2': {'genes': genes_dict(table2.genes), 'fitness': table2_episode.fitness,
                       'diverged': table2_episode.diverged},
            'verification': self.verified,
            'worker_replacements': self.pool.replacements if self.pool else 0,
            'timing': self.timing,
        }
        if s.command:   # the optimizer node's command line (a study's run has none)
            result['command'] = s.command
        self.directory.write_json('result.json', result)
        # The gains hold for the reference they were tuned on: one other than SPEC 2's goes
        # into the file, so that the smc it drives follows it.
        reference = None if self.spec.reference == PAPER_REFERENCE else self.spec.reference
        self.directory.write_best_gains(
            best, '\n'.join([f'GA best gains, scenario {self.scenario.name}, seed {s.seed}: '
                             f'ISE {ga.best_f:.10g} ({ga.stop_reason})',
                             *deployment_warning(self.scenario),
                             'ros2 run cyl_arm_smc smc --ros-args --params-file '
                             'best_gains.yaml']), reference=reference)
        return result


def ise_run(problem, start, out=print, sink=None, logger=None, pool=None):
    """The Run of the GA on `problem` from `start` (see GASearch and run.Run)."""
    return Run(GASearch(problem, start), start.directory, start.settings, out=out, sink=sink,
               logger=logger, pool=pool)


def run_on_twin(settings, out=print, logger=None):
    """A run that needs no ROS (evaluation twin, verify and record none), e.g. a study's."""
    start = start_run(settings, logger or PrintLogger())
    if start.needs_ros:
        raise ValueError('a run on the twin alone needs evaluation twin, verify none and '
                         'record none')
    return ise_run(TwinProblem(start.spec), start, out=out, logger=logger)
