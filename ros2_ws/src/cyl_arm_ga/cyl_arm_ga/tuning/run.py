"""One tuning run of either objective, from its first generation (or a checkpoint) to its
result files.

A Run drives its objective's search (ise_search.GASearch: the GA on objective ise;
pareto_search.ParetoSearch: NSGA-II on the plant set of objective pareto) one generation at a
time: the algorithm's ask(), the problem's Evaluation of the batch (cyl_arm_ga.tuning.problems,
on the twin or over ROS), tell(); then the generation's row on the display and the progress
sink, the checkpoint, history.csv and diverged.csv, so that a run stopped at any point resumes
where it was. At its end the search verifies its result over ROS (if asked) and writes the
result files. The Run owns the run's resources, the workers among them, and closes each even if
another fails.

Node-agnostic: tuning.Tuning (which `tune()` and the optimizer node use) builds it; a run on
the twin alone needs no ROS at all. The algorithms (cyl_arm_ga.ga) know nothing of ROS.
"""

import os
import sys
import time

from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.metrics import relative_difference
from cyl_arm_ga.episodes.twin import twin_episode


VERIFY_TOLERANCE = 1e-9
HEADER_EVERY = 30  # generations, as MATLAB's iterative display


class VerificationError(Exception):
    """The same episode gave different metrics over ROS and on the twin."""


def check_metrics(ros, twin):
    """The largest relative difference between the metrics of an episode over ROS and on
    the twin; VerificationError when it exceeds VERIFY_TOLERANCE."""
    differences = {m: relative_difference(ros.metrics[m], twin.metrics[m]) for m in METRICS}
    worst = max(differences, key=differences.get)
    if differences[worst] > VERIFY_TOLERANCE:
        raise VerificationError(
            f'{worst} over ROS {ros.metrics[worst]!r} != twin {twin.metrics[worst]!r} '
            f'(relative difference {differences[worst]:.3g} > {VERIFY_TOLERANCE})')
    return differences[worst]


def compare_episodes(ros, twin, what):
    """The largest relative difference between the metrics of the same episode over ROS
    and on the twin (`what`: which gains, for the message); VerificationError when they
    diverge differently or a metric differs by more than VERIFY_TOLERANCE."""
    if (ros.diverged, ros.reason, ros.diverged_at) != (twin.diverged, twin.reason,
                                                       twin.diverged_at):
        raise VerificationError(
            f'over ROS diverged={ros.diverged} ({ros.reason} at {ros.diverged_at}), on '
            f'the twin diverged={twin.diverged} ({twin.reason} at {twin.diverged_at}) {what}')
    return check_metrics(ros, twin)


class PrintLogger:
    """A logger for a run given none: warnings and errors to stderr, the rest dropped."""

    def info(self, text):
        pass

    debug = info

    def warning(self, text):
        print(f'[WARN] {text}', file=sys.stderr)

    error = warning


class SilentSink:
    """Where a run reports its progress when nobody publishes it (a GA inside a study): its
    `out` lines only. A sink has `progress(row)`, `episode(marker)` (an std_msgs/String) and
    `topic(key)`, the topic name under which the bag files a progress key or 'episode'."""

    def progress(self, row):
        pass

    def episode(self, marker):
        pass

    def topic(self, key):
        return f'/{key}'


def _of_the_run(name):
    return property(lambda search: getattr(search.run, name), doc=f"The run's {name}.")


class Search:
    """The part of a run that depends on its objective; a Run drives it. It reaches the
    run's display, sink, logger, directory, settings and workers through `run`.

    A search has `objective`, `scenario`, `algorithm` (ask/tell), `elapsed_before` (s, of a
    resumed run), `divergences` (a DivergenceLog) and these methods, in the order a Run
    calls them: open() for resources of its own (the Run closes them); before_search();
    opening_line(); per generation best(), evaluate(X) -> what tell and row take (the GA:
    the fitness; NSGA-II: the Evaluation), tell(X, evaluated), row(X, evaluated, elapsed)
    -> the generation's row, report(row), after_generation(row, best_before),
    checkpoint(elapsed) -> dict, write_history(); then stopped_line() and finish(started)
    -> result.json's dict."""

    run = None
    records = False   # whether the run keeps a bag (objective ise, record not 'none')

    out = _of_the_run('out')
    sink = _of_the_run('sink')
    logger = _of_the_run('logger')
    pool = _of_the_run('pool')
    directory = _of_the_run('directory')
    settings = _of_the_run('settings')
    bag = _of_the_run('bag')
    recorder = _of_the_run('recorder')

    def best(self):
        """What after_generation compares the generation's result with (None: nothing)."""
        return None

    def open(self):
        pass


class Run:
    def __init__(self, search, directory, settings, out=print, sink=None, logger=None,
                 pool=None):
        """A run of `search` in `directory` (run_directory.RunDirectory, prepared) with its
        TuningSettings; `pool` (workers.pool.WorkerPool, the run owns and closes it)
        serves the episodes, verification and recording over ROS; progress goes to `sink`
        (the optimizer node's topics, by default nowhere)."""
        self.search = search
        self.objective = search.objective
        self.directory = directory
        self.settings = settings
        self.out = out
        self.sink = sink if sink is not None else SilentSink()
        self.logger = logger if logger is not None else PrintLogger()
        self.pool = pool
        self.bag = None
        self.recorder = None
        search.run = self

    def open(self):
        """The run bag, when the search records (objective ise, record not 'none'), and the
        search's own resources."""
        if self.search.records:
            self._open_bag()
        self.search.open()

    def _open_bag(self):
        from cyl_arm_bag import BagWriter
        from cyl_arm_bag import reindex
        name, n = 'bag', 0
        while os.path.isdir(self.directory.file(name)):
            path = self.directory.file(name)
            if not os.path.isfile(os.path.join(path, 'metadata.yaml')):
                reindex(path)  # a killed run's bag: recover it, then start another
                self.logger.info(f'recovered the bag of the interrupted run: {path}')
            n += 1
            name = f'bag_resumed_{n}'
        self.bag = BagWriter(self.directory.file(name), flush_interval=1.0,
                             custom_data={'cyl_arm.scenario': self.search.scenario.name,
                                          'cyl_arm.seed': str(self.settings.seed)})

    def start_recorder(self):
        """Record the workers' topics into the run bag."""
        from cyl_arm_ga.workers.recording import WorkerTap  # rclpy: a run on the twin needs none
        self.recorder = WorkerTap(self.pool.node.context, self.bag, list(self.pool.runners),
                                  parameter_events=True)
        self.recorder.open(self.pool.executor.spin_once, self.logger)

    def close(self):
        """Close the recorder, the workers and the bag, each even if another one fails."""
        for name, what in (('recorder', 'recording'), ('pool', 'workers'), ('bag', 'run bag')):
            resource = getattr(self, name)
            setattr(self, name, None)
            if resource is None:
                continue
            try:
                resource.close()
            except OSError as error:  # a full disk: the bag stays as a killed run's would
                self.logger.error(
                    f'could not close the {what} ({error}); a bag left without '
                    f'metadata.yaml is recovered by `resume` (or reindex)')

    def verify(self, spec, what, **options):
        """(over ROS, on the twin, largest relative difference) of the episode of `spec` on
        the run's workers (`options` those of WorkerPool.evaluate) and on the twin, checked
        by compare_episodes."""
        (ros,) = self.pool.evaluate([spec], **options)
        twin = twin_episode(spec)
        return ros, twin, compare_episodes(ros, twin, what)

    def run(self):
        """Every generation to the algorithm's end, then the result files; result.json's
        dict."""
        search = self.search
        started = time.monotonic()
        search.before_search()
        self.out(search.opening_line())
        while not search.algorithm.done:
            best_before = search.best()
            X = search.algorithm.ask()
            evaluation = search.evaluate(X)
            search.tell(X, evaluation)
            elapsed = search.elapsed_before + time.monotonic() - started
            row = search.row(X, evaluation, elapsed)
            search.report(row)
            search.after_generation(row, best_before)
            self.directory.write_checkpoint(search.checkpoint(elapsed))
            search.write_history()
            search.divergences.write()
        self.out(search.stopped_line())
        return search.finish(started)
