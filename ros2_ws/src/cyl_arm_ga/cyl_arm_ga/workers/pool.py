"""Evaluating gain sets over ROS on a pool of workers.

A pool either spawns its workers (`sim` + `smc` child processes in namespaces
`/cyl_arm_<run>_w<i>`, or one `pair` process each with `composed`) or attaches to workers
already running anywhere on the ROS domain (`-r __ns:=/w1` in other shells or on other
hosts). Individuals are handed to free workers; a worker that dies, hangs or loses samples
is replaced (when spawned) or dropped (when attached) and its individual re-run elsewhere,
so no evaluation is lost and, since an episode is deterministic, the results do not depend
on which worker ran what.
"""

import time

from cyl_arm_ga.workers.episode_runner import load_analysis
from cyl_arm_ga.workers.episode_runner import RosEpisodeRunner
from cyl_arm_ga.workers.episode_runner import WorkerFailure
from cyl_arm_ga.workers.processes import Worker
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import SIM_RESET
from cyl_arm_interface.topics import SMC_NODE


WORKER_START_TIMEOUT = 60.0  # s: first start compiles the numba kernels if not cached
ATTEMPTS = 3  # workers an episode is tried on before the run gives up on it


class NoWorkers(Exception):
    """No worker is left to run episodes on, or an episode failed on every attempt."""


class WorkerPool:
    """Workers go from starting (until _ready) to running episodes. A spawned one that
    fails is killed (a hung one would not act on SIGINT) and, once its processes are gone,
    started again in its namespace. Each step is taken by the loop that polls the episodes
    (_tend), never waited for: the other workers' episodes go on meanwhile, on their own
    stall clocks, and a failure of theirs is found and replaced alike."""

    def __init__(self, node, executor, scenario, namespaces, spawn, log_dir=None,
                 stall_timeout=5.0, logger=None, composed=False):
        self.node = node
        self.composed = composed  # spawned workers: sim and smc in one process
        self.executor = executor
        self.scenario = scenario
        self.spawn = spawn
        self.log_dir = log_dir
        self.stall_timeout = stall_timeout
        self.logger = logger or node.get_logger()
        self.workers = {}   # namespace -> Worker (spawned) or None (attached)
        self.runners = {}   # namespace -> RosEpisodeRunner
        self.starting = {}  # namespace -> monotonic s it must be ready by (None: not timed)
        self.ending = {}    # namespace -> its failed Worker, killed, until its processes end
        self.replacements = 0
        for namespace in namespaces:
            self._add(namespace, deadline=None)
        if self.runners:  # while the workers start
            load_analysis(next(iter(self.runners.values())).spec_of(None))

    def _add(self, namespace, deadline):
        worker = Worker(namespace, self.scenario.name, self.log_dir, model=self.scenario.model,
                        composed=self.composed).start() if self.spawn else None
        self.workers[namespace] = worker
        self.runners[namespace] = RosEpisodeRunner(
            self.node, namespace, self.scenario, stall_timeout=self.stall_timeout)
        self.starting[namespace] = deadline

    def _connected(self, namespace):
        """The worker's loop is wired: the smc publishes commands the sim subscribes to, and
        it subscribes to the sim's states."""
        node, ns = self.node, namespace.rstrip('/')
        return (node.count_publishers(f'{ns}/{COMMANDS}') >= 1
                and node.count_subscribers(f'{ns}/{COMMANDS}') >= 1
                and node.count_publishers(f'{ns}/{JOINT_STATES}') >= 1
                and node.count_subscribers(f'{ns}/{JOINT_STATES}') >= 1)

    def wait_ready(self, timeout=WORKER_START_TIMEOUT):
        """Wait until every worker (replacements too) is ready; NoWorkers if one exits while
        starting or is not ready within `timeout`."""
        deadline = time.monotonic() + timeout
        while True:
            # This side sees the graph; the sim and smc may see each other later (on other
            # hosts, up to a DDS announcement period): the sim says when they do.
            self._tend()
            if not self.starting and not self.ending:
                return
            if time.monotonic() > deadline:
                raise self._not_up(list(self.starting) + list(self.ending), timeout)
            self.executor.spin_once(timeout_sec=0.1)

    def _ready(self, namespace):
        runner = self.runners[namespace]
        return (runner.services_ready() and self._connected(namespace)
                and runner.controller_connected())

    def _not_up(self, missing, timeout):
        return NoWorkers(f'workers {missing} did not come up within {timeout:g} s (no '
                         f'{missing[0]}/{SIM_RESET} or {missing[0]}/{SMC_NODE} parameter '
                         'service, or '
                         f'the sim and smc of {missing[0]} are not connected)')

    def _tend(self):
        """One step of each worker that is ending or starting: a failed one's processes
        reaped, then its replacement started; a starting one ready, or NoWorkers if it
        exited or its deadline passed."""
        now = time.monotonic()
        for namespace, worker in list(self.ending.items()):
            # The replacement's runner subscribes once the failed processes are gone: none
            # of their statuses can then pass for the replacement's.
            if worker.ended():
                del self.ending[namespace]
                self._add(namespace, deadline=now + WORKER_START_TIMEOUT)
        for namespace, deadline in list(self.starting.items()):
            worker = self.workers[namespace]
            if self._ready(namespace):
                del self.starting[namespace]
            elif worker is not None and not worker.alive():
                raise NoWorkers(f'worker {namespace} exited while starting '
                                f'(see its log in {self.log_dir})')
            elif deadline is not None and now > deadline:
                raise self._not_up([namespace], WORKER_START_TIMEOUT)

    def _replace(self, namespace, reason):
        """Take the failed worker out: a spawned one ends and is started again (_tend)."""
        self.logger.warning(f'worker {namespace} failed ({reason}); '
                            + ('replacing it' if self.spawn else 'dropping it'))
        self.runners.pop(namespace).close()
        worker = self.workers.pop(namespace)
        if worker is not None:
            worker.kill()
            self.ending[namespace] = worker
        if self.spawn:
            self.replacements += 1
        elif not self.runners:
            raise NoWorkers('every attached worker failed')

    def evaluate(self, specs, publish_diagnostics=False, on_episode=None, on_spin=None,
                 plants=None):
        """Run one episode per EpisodeSpec (or per ControllerConfig in the pool's scenario,
        see RosEpisodeRunner.spec_of); returns the Episodes in input order. `plants` (one
        PlantParams or None per spec) runs each on its own plant.

        on_episode(index, spec, episode, namespace) is called as each one finishes;
        on_spin() after every executor round (e.g. to drain a recording tap)."""
        results = [None] * len(specs)
        failures = [0] * len(specs)
        queue = list(range(len(specs)))
        busy = {}  # namespace -> index of the individual it runs
        self._time_starts()
        while queue or busy:
            self._tend()
            self._replace_exited(busy)
            for namespace, runner in self.runners.items():
                if namespace not in busy and namespace not in self.starting and queue:
                    index = queue.pop(0)
                    busy[namespace] = index
                    runner.start(specs[index], publish_diagnostics,
                                 None if plants is None else plants[index])
            self.executor.spin_once(timeout_sec=0.01)
            if on_spin is not None:
                on_spin()
            for namespace in list(busy):
                runner = self.runners[namespace]
                if not runner.poll():
                    continue
                index = busy.pop(namespace)
                try:
                    results[index] = runner.result()
                    if on_episode is not None:
                        on_episode(index, specs[index], results[index], namespace)
                except WorkerFailure as failure:
                    failures[index] += 1
                    if failures[index] >= ATTEMPTS:
                        raise NoWorkers(f'the episode of {runner.spec.controller.genes} '
                                        f'failed on {ATTEMPTS} workers; last: {failure}'
                                        ) from None
                    queue.insert(0, index)
                    self._replace(namespace, failure)
        return results

    def _time_starts(self):
        """Workers still starting that no wait_ready timed: ready within the start timeout."""
        for namespace, deadline in self.starting.items():
            if deadline is None:
                self.starting[namespace] = time.monotonic() + WORKER_START_TIMEOUT

    def _replace_exited(self, busy):
        """A running worker whose process exited: its episode fails (poll finds it), or if it
        has none it is replaced at once, not when it is next given one."""
        for namespace, worker in list(self.workers.items()):
            if worker is None or namespace in self.starting or worker.alive():
                continue
            runner = self.runners[namespace]
            if namespace not in busy:
                self._replace(namespace, WorkerFailure(f'{namespace} process exited'))
            elif runner.phase != 'finished':
                runner._fail(WorkerFailure(f'{namespace} process exited'))

    def close(self):
        for runner in self.runners.values():
            runner.close()
        for worker in [*self.workers.values(), *self.ending.values()]:
            if worker is not None:
                worker.stop()
        self.runners = {}
        self.workers = {}
        self.starting = {}
        self.ending = {}
