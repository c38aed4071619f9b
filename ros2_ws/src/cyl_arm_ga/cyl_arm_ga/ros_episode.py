"""Episodes over ROS: set a worker's gains, reset its sim, record the lockstep loop.

The worker's `sim` and `smc` run the loop by themselves; this side only sets the gains with
one atomic parameter call (and, when they differ from what the sim last got, the plant and the
scenario's actuator settings with another, so that the sim runs exactly what the twin runs),
calls `sim/reset`, and records the `joint_states` stream (raw CDR
bytes, as they arrived, so that they can also go into a bag untouched). The metrics are then
computed from the recorded stream: e_k = q_d(t_k) − q_k from the stamps and positions, τ_k
from the effort of state k+1 (the τ applied over period k).
"""

from dataclasses import dataclass
import math
import re
import struct
import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rcl_interfaces.msg import Parameter
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from cyl_arm_ga.metrics import DIVERGED_FITNESS
from cyl_arm_ga.metrics import episode_metrics
from cyl_arm_sim.interface import EPISODE_KEY
from cyl_arm_sim.interface import JOINT_STATES
from cyl_arm_sim.interface import REASON_KEY
from cyl_arm_sim.interface import RECORDER_QOS
from cyl_arm_sim.interface import SIM_NODE
from cyl_arm_sim.interface import SIM_RESET
from cyl_arm_sim.interface import SIM_STATUS
from cyl_arm_sim.interface import SMC_NODE
from cyl_arm_sim.interface import STATUS_KEY
from cyl_arm_sim.interface import STATUS_READER_QOS
from cyl_arm_sim.interface import TIME_KEY
from cyl_arm_sim.simulator import DIVERGED
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.reference import paper_reference
from cyl_arm_smc.reference import reference_samples


# Deep reader history: the optimizer must not lose states even if it lags the loop.
RECORD_QOS = RECORDER_QOS


class WorkerFailure(Exception):
    """The worker did not complete the episode (dead, hung, or lost samples)."""


@dataclass
class RosEpisode:
    metrics: dict
    diverged: bool
    reason: str
    diverged_at: float
    steps: int
    samples: list  # [(receive_time_ns, raw JointState bytes)] of the episode
    wall_time_s: float

    @property
    def fitness(self):
        return DIVERGED_FITNESS if self.diverged else self.metrics['ise']


def _stamp_ns(raw):
    """header.stamp of a CDR (little-endian) JointState without deserializing it."""
    sec, nanosec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


def _parameter(name, value):
    if isinstance(value, (list, tuple)):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                           double_array_value=[float(x) for x in value])
    elif isinstance(value, int) and not isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    elif isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    return Parameter(name=name, value=v)


def controller_parameters(config, publish_diagnostics=False):
    """The smc parameters of a ControllerConfig, for one atomic call."""
    values = dict(zip(GENE_NAMES, config.genes))
    values.update({'law': config.law, 'boundary_layer': config.boundary_layer,
                   'fuzzy.phi_s': config.phi_s, 'fuzzy.phi_r': config.phi_r,
                   'torque_limit': _zero_for_none(config.torque_limit),
                   'publish_diagnostics': publish_diagnostics})
    return [_parameter(name, value) for name, value in values.items()]


def _zero_for_none(limits):
    """Limits as the nodes' parameters spell them: 0 for none (inf)."""
    return [v if math.isfinite(v) else 0.0 for v in limits]


def sim_parameters(scenario, plant):
    """The sim parameters of a plant (PlantParams) and of the scenario's actuator (delay,
    limits), for one atomic call: the sim then integrates exactly the twin's plant."""
    values = {'model': plant.model, 'm1': plant.m1, 'm2': plant.m2, 'm3': plant.m3,
              'I1': plant.I1, 'g': plant.g, 'friction': list(plant.friction),
              'plant_seed': -1, 'actuation_delay': int(scenario.actuation_delay),
              'actuator_limit': _zero_for_none(scenario.actuator_limit)}
    return [_parameter(name, value) for name, value in values.items()]


class RosEpisodeRunner:
    """Runs episodes on the worker in `namespace`, driven by the caller's executor.

    `start(config)` sends the gains and, once accepted, the reset; the executor's callbacks
    then record the states; `poll()` detects a worker that stopped answering. Several runners
    (one per worker) can be in flight at once on one single-threaded executor.
    """

    def __init__(self, node, namespace, scenario, reference=None, stall_timeout=5.0):
        self.node = node
        self.namespace = namespace.rstrip('/')
        self.scenario = scenario
        self.reference = paper_reference() if reference is None else reference
        self.stall_timeout = stall_timeout
        ns = self.namespace
        self.parameter_client = node.create_client(
            SetParametersAtomically, f'{ns}/{SMC_NODE}/set_parameters_atomically')
        self.sim_parameter_client = node.create_client(
            SetParametersAtomically, f'{ns}/{SIM_NODE}/set_parameters_atomically')
        self._sim_plant = None  # the plant the sim last accepted (None: not sent yet)
        self.reset_client = node.create_client(Trigger, f'{ns}/{SIM_RESET}')
        # The states are taken straight from the subscription (see _drain), on a node of
        # their own that no executor spins: no executor round per message in this process.
        self._take_node = rclpy.create_node(
            f'_episode_recorder_{abs(hash((ns, id(self))))}', context=node.context,
            start_parameter_services=False, enable_rosout=False)
        self.state_subscription = self._take_node.create_subscription(
            JointState, f'{ns}/{JOINT_STATES}', lambda _: None, RECORD_QOS, raw=True)
        self.status_subscription = node.create_subscription(
            DiagnosticStatus, f'{ns}/{SIM_STATUS}', self._status_callback, STATUS_READER_QOS)
        self._statuses = {}
        self._idle()

    def _idle(self):
        self.phase = 'idle'
        self._samples = []
        self._collecting = False
        self._episode = None
        self._error = None
        self._last_progress = time.monotonic()

    def close(self):
        self.node.destroy_subscription(self.status_subscription)
        self.node.destroy_client(self.parameter_client)
        self.node.destroy_client(self.sim_parameter_client)
        self.node.destroy_client(self.reset_client)
        self._take_node.destroy_node()

    def services_ready(self):
        return all(client.service_is_ready() for client in (
            self.parameter_client, self.sim_parameter_client, self.reset_client))

    # -- one episode as a chain of callbacks ------------------------------------------------
    def start(self, config, publish_diagnostics=False, plant=None):
        """Begin an episode of `config` (None: with the gains the smc already has) on `plant`
        (PlantParams; None: the scenario's plant)."""
        self._idle()
        self._started = time.perf_counter()
        self._config, self._publish_diagnostics = config, publish_diagnostics
        plant = self.scenario.plant_params() if plant is None else plant
        if plant == self._sim_plant:
            self._send_gains()
            return
        self.phase = 'plant'
        self._plant = plant
        request = SetParametersAtomically.Request(parameters=sim_parameters(self.scenario,
                                                                            plant))
        self.sim_parameter_client.call_async(request).add_done_callback(self._plant_done)

    def _plant_done(self, future):
        if self.phase != 'plant':
            return
        result = future.result().result
        if not result.successful:
            self._fail(ValueError(f'{self.namespace}/sim refused the plant: {result.reason}'))
            return
        self._sim_plant = self._plant
        self._send_gains()

    def _send_gains(self):
        if self._config is None:
            self._request_reset()
            return
        self.phase = 'parameters'
        request = SetParametersAtomically.Request(
            parameters=controller_parameters(self._config, self._publish_diagnostics))
        self.parameter_client.call_async(request).add_done_callback(self._parameters_done)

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
        self._collecting = True
        self._progress()
        self.reset_client.call_async(Trigger.Request()).add_done_callback(self._reset_done)

    def _reset_done(self, future):
        if self.phase != 'reset':
            return
        response = future.result()
        match = re.search(r'episode (\d+)', response.message)
        if not response.success or not match:
            self._fail(WorkerFailure(f'{self.namespace}/sim refused the reset: '
                                     f'{response.message}'))
            return
        self._episode = int(match.group(1))
        self.phase = 'running'
        self._progress()
        self._check_finished()

    def _drain(self):
        """Take every state that arrived (raw CDR bytes), without an executor."""
        handle = self.state_subscription.handle
        taken = 0
        with handle:
            while True:
                message = handle.take_message(JointState, True)
                if message is None:
                    break
                taken += 1
                if not self._collecting:
                    continue
                raw, info = message
                stamp = _stamp_ns(raw)
                if stamp == 0:
                    self._samples = []  # the reset's initial state starts the episode
                elif self._samples and stamp == _stamp_ns(self._samples[-1][1]):
                    continue  # the same state twice (never from our sim; be safe)
                self._samples.append((info.get('received_timestamp') or time.time_ns(), raw))
        if taken:
            self._progress()

    def _status_callback(self, msg):
        values = {kv.key: kv.value for kv in msg.values}
        self._statuses[int(values.get(EPISODE_KEY, 0))] = values
        self._progress()
        self._check_finished()

    def _progress(self):
        self._last_progress = time.monotonic()

    def _check_finished(self):
        if self.phase != 'running':
            return
        self._drain()
        status = self._statuses.get(self._episode, {})
        if len(self._samples) > self.scenario.steps or status.get(STATUS_KEY) == DIVERGED:
            self._collecting = False
            self.phase = 'finished'

    def _fail(self, error):
        self._collecting = False
        self._error = error
        self.phase = 'failed'

    def poll(self):
        """Take the states that arrived; mark the episode finished when they are all in, or
        failed when the worker made no progress for stall_timeout."""
        if self.phase == 'running':
            self._check_finished()
        elif self.phase == 'reset':
            self._drain()
        if self.phase in ('plant', 'parameters', 'reset', 'running'):
            if time.monotonic() - self._last_progress > self.stall_timeout:
                self._fail(WorkerFailure(
                    f'{self.namespace}: no progress for {self.stall_timeout:g} s in phase '
                    f'{self.phase} ({len(self._samples)} of {self.scenario.steps + 1} states)'))
        return self.phase in ('finished', 'failed')

    def result(self):
        """The finished episode; raises the failure (WorkerFailure, ValueError) otherwise."""
        if self.phase == 'failed':
            raise self._error
        status = self._statuses.get(self._episode, {})
        return self._analyse(self._samples, status, time.perf_counter() - self._started)

    def run(self, config, executor, publish_diagnostics=False, plant=None):
        """One episode, spinning `executor` until it is done (single worker use)."""
        self.start(config, publish_diagnostics, plant)
        while not self.poll():
            executor.spin_once(timeout_sec=0.05)
        return self.result()

    def _analyse(self, samples, status, wall):
        scenario = self.scenario
        stamps = np.array([_stamp_ns(raw) for _, raw in samples], dtype=np.int64)
        if not np.array_equal(stamps, np.arange(len(samples)) * scenario.period_ns):
            raise WorkerFailure(f'{self.namespace}: states missing or out of order')
        if status.get(STATUS_KEY) == DIVERGED:
            return RosEpisode(metrics={}, diverged=True, reason=status.get(REASON_KEY, ''),
                              diverged_at=float(status.get(TIME_KEY, 'nan')),
                              steps=len(samples) - 1, samples=samples, wall_time_s=wall)
        messages = [deserialize_message(raw, JointState) for _, raw in samples]
        K = scenario.steps
        positions = np.array([m.position for m in messages])
        efforts = np.array([m.effort for m in messages[1:]])
        t = stamps[:K] / 1e9
        e = reference_samples(t, self.reference) - positions[:K]
        metrics = episode_metrics(t, e, efforts, scenario.dt, scenario.duration,
                                  scenario.error_window_start)
        return RosEpisode(metrics=metrics, diverged=False, reason='', diverged_at=None,
                          steps=K, samples=samples, wall_time_s=wall)
