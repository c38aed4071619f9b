"""`tune(settings)`: one tuning run of either objective, from Python or from the optimizer node.

    from cyl_arm_ga import tune, TuningSettings
    result = tune(TuningSettings(objective='pareto', verify='none', output_dir='runs/a'))
    result.chosen_config          # the ControllerConfig to deploy
    result.front                  # the front (objective ise: its one best point)

The run writes its run directory (result.json, history.csv, checkpoint.json, ...) as the
optimizer node's does. A run on the twin alone (evaluation twin, verify and record none)
needs no ROS; evaluation, verification or recording over ROS need the workers of a node:
`workers(scenario, namespaces, log_dir)` returns its workers.pool.WorkerPool.
"""

from dataclasses import dataclass

from cyl_arm_ga.tuning.ise_search import ise_run
from cyl_arm_ga.tuning.ise_start import start_run
from cyl_arm_ga.tuning.pareto_search import pareto_run
from cyl_arm_ga.tuning.problems import config_of
from cyl_arm_ga.tuning.problems import PARETO_GENE_NAMES
from cyl_arm_ga.tuning.problems import RosProblem
from cyl_arm_ga.tuning.problems import TwinProblem
from cyl_arm_ga.tuning.run import PrintLogger
from cyl_arm_ga.tuning.run import SilentSink
from cyl_arm_ga.tuning.run_directory import RunDirectory
from cyl_arm_smc.laws import GENE_NAMES


# Every result.json holds these keys, whatever its objective (docs/reference/run-directory.md).
RESULT_KEYS = {
    'objective': str, 'success': bool, 'message': str, 'stop_reason': str,
    'best_fitness': (float, type(None)), 'best_genes': (dict, type(None)),
    'chosen': (dict, type(None)), 'front': list, 'generations': int, 'evaluations': int,
    'wall_time_s': float, 'scenario': str, 'seed': int, 'evaluation': str, 'backend': str,
    'law': str, 'boundary_layer': (int, float, type(None)), 'verification': list,
    'timing': dict}


def result_schema_errors(record):
    """What in a result.json dict does not follow RESULT_KEYS (empty: it follows them)."""
    errors = [f'{key}: missing' for key in RESULT_KEYS if key not in record]
    errors += [f'{key}: {type(record[key]).__name__}, not {kinds}'
               for key, kinds in RESULT_KEYS.items()
               if key in record and not isinstance(record[key], kinds)]
    if record.get('objective') not in ('ise', 'pareto'):
        errors.append(f"objective: {record.get('objective')!r}, not 'ise' or 'pareto'")
    for point in record.get('front') or []:
        if not isinstance(point, dict) or 'genes' not in point:
            errors.append(f'front: a point without genes, {point!r}')
    return errors


@dataclass
class TuningResult:
    """The outcome of a tuning run of either objective; `record` is its result.json."""

    objective: str
    success: bool
    message: str
    stop_reason: str
    chosen_config: object | None   # ControllerConfig of the chosen (ise: best) genes
    front: list                    # result.json's front: one point for objective ise
    chosen: int | None             # index of the chosen point in the front
    history: list
    generations: int
    evaluations: int
    timing: dict
    verification: list
    directory: str
    record: dict

    @classmethod
    def of(cls, run, record):
        """The result of a finished run.Run and its result.json."""
        search = run.search
        pareto = run.objective == 'pareto'
        genes, config = record['best_genes'], None
        if genes is not None and pareto:
            config = config_of([genes[n] for n in PARETO_GENE_NAMES], search.scenario)
        elif genes is not None:
            config = search.config_of([genes[n] for n in GENE_NAMES])
        return cls(objective=record['objective'], success=record['success'],
                   message=record['message'], stop_reason=record['stop_reason'],
                   chosen_config=config, front=record['front'],
                   chosen=search.front.chosen if pareto else 0, history=search.history,
                   generations=record['generations'], evaluations=record['evaluations'],
                   timing=record['timing'], verification=record['verification'],
                   directory=run.directory.given, record=record)


class ProgressSink(SilentSink):
    """A run's progress rows to a callable (or nowhere); run.SilentSink otherwise.
    A row holds what the optimizer's progress topics publish: generation, evaluations, best,
    mean, worst, elapsed_s, best_x (objective pareto: the chosen point's, with
    best_chattering, hypervolume, feasible and front_size)."""

    def __init__(self, progress=None):
        self._progress = progress

    def progress(self, row):
        if self._progress is not None:
            self._progress(row)


class Tuning:
    """One tuning run, opened with its resources and closed: `tune` runs one to its end; the
    optimizer node holds one so that it closes it after its own signal handling."""

    def __init__(self, settings, progress=None, out=None, logger=None, sink=None,
                 workers=None):
        """The run of the objective asked for, or, to resume, of the checkpoint's objective.
        `progress(row)` after every generation (or a `sink` as run.SilentSink);
        `out(line)` the display (default: none); `workers` as this module says."""
        sink = sink if sink is not None else ProgressSink(progress)
        out = out if out is not None else (lambda line: None)
        if resumed_objective(settings) == 'pareto':
            self.run = pareto_run(settings, out, sink=sink, logger=logger, workers=workers)
            return
        start = start_run(settings, logger or PrintLogger())
        pool = None
        if start.needs_ros:
            if workers is None:
                raise ValueError('evaluation, verify or record over ROS needs the workers of '
                                 "a node (a run on the twin alone: evaluation 'twin', verify "
                                 "'none', record 'none')")
            pool = workers(start.scenario, start.settings.worker_namespaces,
                           start.directory.path)
        try:
            problem = (RosProblem(start.spec, pool) if start.settings.evaluation == 'ros'
                       else TwinProblem(start.spec))
            self.run = ise_run(problem, start, out, sink=sink, logger=logger, pool=pool)
        except BaseException:
            if pool is not None:
                pool.close()
            raise

    @property
    def objective(self):
        return self.run.objective

    @property
    def directory(self):
        return self.run.directory

    def __call__(self):
        """Run it to its end; its TuningResult."""
        self.run.open()
        record = self.run.run()
        return TuningResult.of(self.run, record)

    def close(self):
        self.run.close()


def tune(settings, progress=None, **options):
    """Run a tuning to its end (options: those of Tuning) and return its TuningResult."""
    tuning = Tuning(settings, progress, **options)
    try:
        return tuning()
    finally:
        tuning.close()


def resumed_objective(settings):
    """The objective of the run: the checkpoint's when resuming (none: the one asked for)."""
    if settings.resume:
        try:
            return RunDirectory(settings.output_dir).read_checkpoint().get('objective', 'ise')
        except (OSError, ValueError):
            pass   # RunDirectory.prepare says what is wrong with the directory
    return settings.objective

