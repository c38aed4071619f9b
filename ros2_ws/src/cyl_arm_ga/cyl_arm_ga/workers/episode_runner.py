"""Episodes over ROS: send a worker everything an episode depends on, reset its sim, take
the episode's states when it ends.

The worker's `sim` and `smc` run the loop by themselves; this side sends the EpisodeSpec
(cyl_arm_ga.episodes.episode) with one atomic parameter call to the smc (gains, law, boundary
layer, fuzzy scales, torque limit, reference, nominal model) and, for what differs from what
the sim last accepted, one to the sim (plant, sampling, length, initial state, disturbance,
actuation delay and actuator limits), so that the loop runs exactly what the twin runs; then it
calls `sim/reset` and takes the episode's states from `sim/episode_states`, the one message the
sim publishes when the episode ends (this side reads no `joint_states`: a second reader of
every state slows the loop down). The episode's number is the one `sim/status` announces after
the reset; the statuses the sim publishes while it runs show it advancing. The Episode is then
computed from the states by episode.episode_from_states, as a bag's episodes are.
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rcl_interfaces.srv import SetParametersAtomically
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from cyl_arm_ga.episodes.episode import episode_from_states
from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.episode import states_problem
from cyl_arm_ga.workers.episode_parameters import controller_parameters
from cyl_arm_ga.workers.episode_parameters import parameter
from cyl_arm_ga.workers.episode_parameters import sim_values
from cyl_arm_interface.topics import EPISODE_KEY
from cyl_arm_interface.topics import episode_of_states
from cyl_arm_interface.topics import EPISODE_STATE_COLUMNS
from cyl_arm_interface.topics import EPISODE_STATES_QOS
from cyl_arm_interface.topics import JOINT_NAMES
from cyl_arm_interface.topics import LOOP_MATCH_KEYS
from cyl_arm_interface.topics import loop_wired
from cyl_arm_interface.topics import match_counts
from cyl_arm_interface.topics import REASON_KEY
from cyl_arm_interface.topics import SIM_EPISODE_STATES
from cyl_arm_interface.topics import SIM_NODE
from cyl_arm_interface.topics import SIM_RESET
from cyl_arm_interface.topics import SIM_STATUS
from cyl_arm_interface.topics import SMC_NODE
from cyl_arm_interface.topics import SMC_STATUS
from cyl_arm_interface.topics import STATUS_KEY
from cyl_arm_interface.topics import STATUS_QOS
from cyl_arm_interface.topics import STATUS_READER_QOS
from cyl_arm_interface.topics import STEP_KEY
from cyl_arm_interface.topics import TIME_KEY
from cyl_arm_sim.simulator import DIVERGED
from cyl_arm_sim.simulator import DONE
from cyl_arm_sim.simulator import READY
from cyl_arm_smc.laws import ControllerConfig


# s: a call still unanswered after this is sent again. A call or its answer can be lost (a
# worker's smc can leave one parameter call of many unanswered). Setting the same values
# twice is harmless, and only an answer to this episode's call moves the episode on; a reset
# is sent again only while its episode is not announced, and should both resets happen, the
# second one starts the episode over (the sim's sim/episode_states start at its state 0).
RESEND_AFTER = 2.0



class WorkerFailure(Exception):
    """The worker did not complete the episode (dead, hung, or lost samples)."""


def decode_states(message):
    """(stamps ns (n,), positions (n, 3), efforts (n, 3), the rows (n, 10)) of a
    sim/episode_states message."""
    return _columns(np.array(message.data, dtype=float))


def _columns(data):
    rows = data.reshape(-1, len(EPISODE_STATE_COLUMNS))
    position, effort = (EPISODE_STATE_COLUMNS.index(JOINT_NAMES[0]),
                        EPISODE_STATE_COLUMNS.index(f'{JOINT_NAMES[0]}_effort'))
    return (rows[:, 0].astype(np.int64), rows[:, position:position + 3],
            rows[:, effort:effort + 3], rows)


def load_analysis(spec):
    """Load the compiled kernels that turn an episode's states into its metrics, by
    analysing a two-state stream of `spec` laid out as decode_states lays out a real one
    (numba compiles per array layout). Their first call reads numba's cache, about a second
    on this kind of machine: done while the workers start, not by the first episode's
    result while every worker waits for its next individual."""
    rows = np.zeros((2, len(EPISODE_STATE_COLUMNS)))
    rows[:, 0] = [0, spec.scenario.period_ns]
    stamps, positions, efforts, _ = _columns(rows.ravel())
    episode_from_states(spec, stamps, positions, efforts, diverged=True)


class RosEpisodeRunner:
    """Runs episodes on the worker in `namespace`, driven by the caller's executor.

    `start(spec)` sends the EpisodeSpec and, once accepted, the reset; the executor's
    callbacks then record the states; `poll()` detects a worker that stopped answering.
    Several runners (one per worker) can be in flight at once on one single-threaded
    executor. `scenario` and `reference` complete a bare ControllerConfig given to `start`
    into a spec (callers that have only the gains).
    """

    def __init__(self, node, namespace, scenario=None, reference=None, stall_timeout=5.0):
        self.node = node
        self.namespace = namespace.rstrip('/')
        self.scenario = scenario
        self.reference = PAPER_REFERENCE if reference is None else tuple(reference)
        self.stall_timeout = stall_timeout
        ns = self.namespace
        self.parameter_client = node.create_client(
            SetParametersAtomically, f'{ns}/{SMC_NODE}/set_parameters_atomically')
        self.sim_parameter_client = node.create_client(
            SetParametersAtomically, f'{ns}/{SIM_NODE}/set_parameters_atomically')
        self._sim_values = {}  # what the sim last accepted from this runner
        self.reset_client = node.create_client(Trigger, f'{ns}/{SIM_RESET}')
        self.states_subscription = node.create_subscription(
            Float64MultiArray, f'{ns}/{SIM_EPISODE_STATES}', self._states_callback,
            EPISODE_STATES_QOS)
        self._states = (-1, None)  # (episode, message) of the newest sim/episode_states
        self.status_subscription = node.create_subscription(
            DiagnosticStatus, f'{ns}/{SIM_STATUS}', self._status_callback, STATUS_READER_QOS)
        self._statuses = {}    # episode number -> its latest sim/status values
        self._last_status = None  # (monotonic s, values) of the newest sim/status
        # Whether the worker's sim and smc are matched with each other, each side's half
        # from its own status: sim/status through a reader that gets the newest on matching
        # (the one above is volatile: an old episode's status must not announce a reset).
        self._matched = {}  # status key -> count, the newest of both nodes
        self.connection_subscriptions = [node.create_subscription(
            DiagnosticStatus, f'{ns}/{topic}', self._connection_callback, STATUS_QOS)
            for topic in (SIM_STATUS, SMC_STATUS)]
        self._announced = -1   # the newest episode a reset's status announced
        self._call = None      # (client, request, answered, sent at) of the pending call
        self._call_number = 0  # answers to an earlier call than this one are stale
        self.resent_calls = 0
        self._idle()

    def _idle(self):
        self.phase = 'idle'
        self._episode = None
        self._reset_sent_ns = None
        self._seen_step = None
        self._reset_answered = False
        self._error = None
        self._last_progress = time.monotonic()

    def close(self):
        for subscription in self.connection_subscriptions:
            self.node.destroy_subscription(subscription)
        self.node.destroy_subscription(self.status_subscription)
        self.node.destroy_subscription(self.states_subscription)
        self.node.destroy_client(self.parameter_client)
        self.node.destroy_client(self.sim_parameter_client)
        self.node.destroy_client(self.reset_client)

    def services_ready(self):
        return all(client.service_is_ready() for client in (
            self.parameter_client, self.sim_parameter_client, self.reset_client))

    def controller_connected(self):
        """Whether the sim and the smc each said they are matched with the other's writer
        and reader (DDS lets neither side see the other's half): before that, a first
        episode would wait on the worker's own discovery, which can take a DDS announcement
        period (3 s in Fast DDS)."""
        return loop_wired(self._matched)

    def _connection_callback(self, msg):
        self._matched.update(match_counts(msg))

    def spec_of(self, what, plant=None):
        """`what` as an EpisodeSpec: itself, or a ControllerConfig (None: the smc's own
        gains) in this runner's scenario and reference, on `plant` (None: the scenario's)."""
        if isinstance(what, EpisodeSpec):
            return what if plant is None else what.with_plant(plant)
        if self.scenario is None:
            raise ValueError('a runner without a scenario needs an EpisodeSpec')
        config = what if what is not None else ControllerConfig(genes=(1.0,) * 9)
        return EpisodeSpec(self.scenario, config, reference=self.reference, plant=plant)

    # -- one episode as a chain of callbacks ------------------------------------------------
    def start(self, spec, publish_diagnostics=False, plant=None):
        """Begin the episode of `spec` (an EpisodeSpec, or see spec_of: a ControllerConfig,
        or None to keep the gains the smc already has)."""
        self._idle()
        self._started = time.perf_counter()
        self._keep_gains = spec is None
        self.spec = self.spec_of(spec, plant)
        self._publish_diagnostics = publish_diagnostics
        values = sim_values(self.spec)
        changed = {k: v for k, v in values.items() if self._sim_values.get(k) != v}
        if not changed:
            self._send_controller()
            return
        self.phase = 'plant'
        self._sending = values
        request = SetParametersAtomically.Request(
            parameters=[parameter(k, v) for k, v in changed.items()])
        self._call_service(self.sim_parameter_client, request, self._plant_done)

    def _call_service(self, client, request, answered):
        self._call_number += 1
        self._call = (client, request, answered, None)
        self._send_call()

    def _send_call(self):
        client, request, answered, _ = self._call
        number = self._call_number
        self._call = (client, request, answered, time.monotonic())
        client.call_async(request).add_done_callback(
            lambda future: answered(future) if number == self._call_number else None)

    def _resend_overdue_call(self):
        waiting = self.phase in ('plant', 'parameters') or (
            self.phase == 'reset' and not self._reset_answered)
        if waiting and time.monotonic() - self._call[3] > RESEND_AFTER:
            self.resent_calls += 1
            self._send_call()

    def _plant_done(self, future):
        if self.phase != 'plant':
            return
        result = future.result().result
        if not result.successful:
            self._sim_values = {}  # what the sim holds now is not known: send all next time
            self._fail(ValueError(f'{self.namespace}/sim refused the episode\'s plant and '
                                  f'scenario: {result.reason}'))
            return
        self._sim_values = self._sending
        self._send_controller()

    def _send_controller(self):
        self.phase = 'parameters'
        request = SetParametersAtomically.Request(parameters=controller_parameters(
            self.spec, self._publish_diagnostics, gains=not self._keep_gains))
        self._call_service(self.parameter_client, request, self._parameters_done)

    def _parameters_done(self, future):
        if self.phase != 'parameters':
            return
        result = future.result().result
        if not result.successful:
            self._fail(ValueError(f'{self.namespace}/smc refused the gains: {result.reason}'))
            return
        self._request_reset()

    def _request_reset(self):
        self.phase = 'reset'
        self._reset_sent_ns = time.time_ns()
        self._before_reset = self._announced  # the reset announces a newer episode
        self._progress()
        self._call_service(self.reset_client, Trigger.Request(), self._reset_done)

    def _reset_done(self, future):
        if self.phase != 'reset':
            return
        response = future.result()
        if not response.success:
            self._fail(WorkerFailure(f'{self.namespace}/sim refused the reset: '
                                     f'{response.message}'))
            return
        self._reset_answered = True
        self._progress()
        self._check_running()

    def _check_running(self):
        """Running once sim/status announced the reset's episode (its answer may be lost)."""
        if self.phase == 'reset' and self._announced > self._before_reset:
            self._episode = self._announced
            self.phase = 'running'
            self._check_finished()

    def _states_callback(self, msg):
        episode = episode_of_states(msg)
        if episode is not None and episode >= self._states[0]:
            self._states = (episode, msg)
            self._progress()
            self._check_finished()

    def _status_callback(self, msg):
        values = {kv.key: kv.value for kv in msg.values}
        episode = int(values.get(EPISODE_KEY, -1))
        self._statuses[episode] = values
        self._last_status = (time.monotonic(), values)
        # A reset publishes the status of its new episode at step 0: that is its number.
        if values.get(STEP_KEY) == '0' and values.get(STATUS_KEY) == READY:
            self._announced = max(self._announced, episode)
        seen = (episode, values.get(STEP_KEY), values.get(STATUS_KEY))
        if seen != self._seen_step:  # the sim repeats a stalled episode's status
            self._seen_step = seen
            self._progress()
        self._check_running()
        if self.phase == 'running':
            self._episode = self._announced
            self._check_finished()

    def _progress(self):
        self._last_progress = time.monotonic()

    def _check_finished(self):
        """Finished once the episode's states and its final status are both in (two
        topics: either can come first)."""
        if self.phase != 'running':
            return
        status = self._statuses.get(self._episode, {})
        if self._states[0] == self._episode and status.get(STATUS_KEY) in (DONE, DIVERGED):
            self.phase = 'finished'

    def _fail(self, error):
        self._error = error
        self.phase = 'failed'

    def poll(self):
        """Mark the episode failed when the worker made no progress for stall_timeout (the
        callbacks mark it finished); resend an overdue call."""
        self._resend_overdue_call()
        if self.phase in ('plant', 'parameters', 'reset', 'running'):
            if time.monotonic() - self._last_progress > self.stall_timeout:
                self._fail(WorkerFailure(
                    f'{self.namespace}: no progress for {self.stall_timeout:g} s in phase '
                    f'{self.phase} (at step {self._step()} of {self.spec.scenario.steps}; '
                    f'{self._last_status_text()}; calls resent by this runner: '
                    f'{self.resent_calls})'))
        return self.phase in ('finished', 'failed')

    def _last_status_text(self):
        if self._last_status is None:
            return f'no {SIM_STATUS} heard'
        at, values = self._last_status
        return (f'last {SIM_STATUS} {time.monotonic() - at:.1f} s ago: episode '
                f'{values.get(EPISODE_KEY)} {values.get(STATUS_KEY)} at step '
                f'{values.get(STEP_KEY)}; matched: '
                + ', '.join(f'{key} {self._matched.get(key, "?")}' for key in LOOP_MATCH_KEYS))

    def result(self):
        """The finished Episode; raises the failure (WorkerFailure, ValueError) otherwise."""
        if self.phase == 'failed':
            raise self._error
        status = self._statuses.get(self._episode, {})
        diverged = status.get(STATUS_KEY) == DIVERGED
        stamps, positions, efforts, _ = decode_states(self._states[1])
        problem = states_problem(self.spec, stamps, diverged)
        if problem:
            raise WorkerFailure(f'{self.namespace}: {problem}')
        return episode_from_states(
            self.spec, stamps, positions, efforts, diverged, status.get(REASON_KEY, ''),
            float(status.get(TIME_KEY, 'nan')), start_time_ns=self._reset_sent_ns,
            wall_time_s=time.perf_counter() - self._started)

    def _step(self):
        return self._statuses.get(self._episode, {}).get(STEP_KEY, 0)

    def run(self, spec, executor, publish_diagnostics=False, plant=None):
        """One episode, spinning `executor` until it is done (single worker use)."""
        self.start(spec, publish_diagnostics, plant)
        while not self.poll():
            executor.spin_once(timeout_sec=0.05)
        return self.result()
