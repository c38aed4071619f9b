"""The `sim` node over real DDS on localhost (SPEC 6): the executable as `ros2 run`
starts it, driven by a node of the test's own context. No mocks.

Shown: a lockstep episode runs exactly K steps and its JointState stream equals the core
Simulator's episode to the last bit (with and without a disturbance, and with the one-period
actuation delay, actuator limits and a plant of a set of 1khz_deploy); a late subscriber gets
the initial state; realtime keeps its rate; sim/reset restores the initial state and t = 0;
refused parameters leave the running values unchanged; refused commands do not move the
plant; a divergence stops the episode (state_bound); a lockstep episode's states come once
more, whole, on sim/episode_states when it ends (done or diverged), and sim/status is
repeated while it waits; invalid start arguments exit non-zero.
"""

import math
import os
import re
import signal
import struct
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_model.dynamics import rigid_body_torque
from cyl_arm_sim.integrator import disturbance_row
from cyl_arm_sim.plant_sets import set_plant
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.simulator import SimConfig
from cyl_arm_sim.simulator import Simulator


# The first start after a build compiles the numba kernels; later starts take about a second.
START_TIMEOUT = 60.0
REPLY_TIMEOUT = 20.0  # generous: other work shares the two cores
# How long "nothing more arrives" is watched for: many lockstep round trips (~1 ms each).
QUIET = 0.5

STATE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
EPISODE_STATES_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
EPISODE_COLUMNS = ('stamp_ns,theta1,q2,q3,theta1_velocity,q2_velocity,q3_velocity,'
                   'theta1_effort,q2_effort,q3_effort')
JOINT_NAMES = ['theta1', 'q2', 'q3']
SIM_PARAMETERS = [
    'model', 'm1', 'm2', 'm3', 'I1', 'g', 'friction', 'control_period', 'substeps', 'duration',
    'mode', 'autostart', 'initial_state', 'disturbance.shape', 'disturbance.joint',
    'disturbance.magnitude', 'disturbance.start', 'disturbance.duration',
    'disturbance.frequency', 'scenario', 'actuation_delay', 'actuator_limit', 'plant_seed',
    'plant_index']


def sim_executable():
    return os.path.join(get_package_prefix('cyl_arm_sim'), 'lib', 'cyl_arm_sim', 'sim')


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def command(k):
    """A deterministic, bounded test input: about gravity compensation on q2, plus wiggles."""
    return [20.0 * math.sin(0.3 * k), 356.0 + 80.0 * math.cos(0.2 * k),
            -30.0 * math.sin(0.1 * k + 1.0)]


def steps_through(k_last):
    """A responder that answers state k with command(k) for k < k_last."""
    def respond(state):
        k = stamp_ns(state) // 1_000_000
        return command(k) if k < k_last else None
    return respond


def rows(states):
    """(stamps (n,), values (n, 9): position, velocity, effort) of JointState messages."""
    stamps = np.array([stamp_ns(m) for m in states], dtype=np.int64)
    values = np.array([[*m.position, *m.velocity, *m.effort] for m in states])
    return stamps, values


def core_episode(scenario, duration, commands, disturbance=None):
    """The core Simulator driven by `commands`: (stamps, values) of k = 0 … len(commands)."""
    disturbances = scenario.disturbance_array()
    if disturbance is not None:
        disturbances = np.array([disturbance_row(**disturbance)])
    sim = Simulator(SimConfig(
        plant=scenario.plant_params(), period_ns=scenario.period_ns,
        substeps=scenario.substeps, steps=int(round(duration / scenario.dt)),
        initial_state=scenario.initial_state, disturbances=disturbances))
    stamps, values = [sim.stamp_ns], [[*sim.x, *sim.tau]]
    for tau in commands:
        sim.step(tau)
        stamps.append(sim.stamp_ns)
        values.append([*sim.x, *sim.tau])
    return np.array(stamps, dtype=np.int64), np.array(values), sim


def assert_bitwise_equal(actual, expected):
    np.testing.assert_array_equal(actual, expected)
    # assert_array_equal takes -0.0 == 0.0: compare the bit patterns as well
    assert np.array_equal(np.asarray(actual, float).view(np.int64),
                          np.asarray(expected, float).view(np.int64))


class Probe:
    """The test's end of the wire: one node in the test's context, spun in a thread.

    It records joint_states and sim/status, publishes commands (optionally answering each
    new state with `respond(state)`), calls sim/reset and the sim's parameter services.

    A message with the stamp and the values of the last state is that state again (the
    lockstep sim repeats a state whose command is overdue until it knows that its controller
    does not label its commands: this one does not): it is counted, not recorded again, so
    that `states` holds each state once and `respond` answers it once. States published before
    `since` (system time, ns; the sim's transient-local history) are ignored.
    """

    def __init__(self, context, namespace, spin_in_thread):
        self.node = rclpy.create_node('probe', namespace=namespace, context=context)
        self.states = []  # JointState, each state once, in arrival order
        self.resends = 0
        self.statuses = []
        self.respond = None
        self.state_subscription = None
        self.since = 0
        self.command_publisher = self.node.create_publisher(
            Float64MultiArray, 'effort_controller/commands', COMMAND_QOS)
        self.status_subscription = self.node.create_subscription(
            DiagnosticStatus, 'sim/status', self.statuses.append, STATUS_QOS)
        self.episode_states = []  # sim/episode_states messages
        self.episode_states_subscription = self.node.create_subscription(
            Float64MultiArray, 'sim/episode_states', self.episode_states.append,
            EPISODE_STATES_QOS)
        self.reset_client = self.node.create_client(Trigger, 'sim/reset')
        self.parameters = AsyncParameterClient(self.node, 'sim')
        self.spun = spin_in_thread(self.node)

    def close(self):
        self.spun.close()

    def subscribe_states(self, respond=None):
        """joint_states, transient local: with what the sim published before this node."""
        self.respond = respond
        self.state_subscription = self.node.create_subscription(
            JointState, 'joint_states', self._state_callback, STATE_QOS)

    def _state_callback(self, msg, info):
        if info['source_timestamp'] < self.since:
            return  # published before the test's episode (the sim's history)
        last = self.states[-1] if self.states else None
        if (last is not None and stamp_ns(msg) == stamp_ns(last)
                and rows([msg])[1].tobytes() == rows([last])[1].tobytes()):
            self.resends += 1
            return
        self.states.append(msg)
        if self.respond is not None:
            tau = self.respond(msg)
            if tau is not None:
                self.send(tau)

    def send(self, tau):
        self.command_publisher.publish(Float64MultiArray(data=[float(v) for v in tau]))

    def status(self):
        return {kv.key: kv.value for kv in self.statuses[-1].values}

    def wait_ready(self, wait_until, process):
        """The sim is up (its latched status arrived) and hears this node's commands."""
        def ready():
            assert process.poll() is None, 'sim exited while starting'
            return (self.statuses and self.command_publisher.get_subscription_count() >= 1
                    and self.reset_client.service_is_ready()
                    and self.parameters.services_are_ready())
        assert wait_until(ready, START_TIMEOUT), 'sim did not come up'

    def call(self, future, wait_until):
        assert wait_until(future.done, REPLY_TIMEOUT), 'no reply from the sim'
        return future.result()

    def reset(self, wait_until):
        """sim/reset; returns its response once the state at t = 0 is here."""
        count = len(self.states)
        response = self.call(self.reset_client.call_async(Trigger.Request()), wait_until)
        if self.state_subscription is not None:
            # (if the last state was already the initial one, the reset's is the same state)
            assert wait_until(lambda: any(stamp_ns(m) == 0 for m in
                                          self.states[max(count - 1, 0):]),
                              REPLY_TIMEOUT), 'no state after the reset'
        return response

    def whole_episode(self, wait_until):
        """(stamps, values (n, 9)) of the sim/episode_states message of the episode that
        sim/status reports last."""
        label = f'episode {self.status()["episode"]}'

        def message():
            found = [m for m in self.episode_states if m.layout.dim[0].label == label]
            return found[-1] if found else None
        assert wait_until(message, REPLY_TIMEOUT), f'no sim/episode_states of {label}'
        rows_dim, columns_dim = message().layout.dim
        assert columns_dim.label == EPISODE_COLUMNS and columns_dim.size == 10
        table = np.array(message().data).reshape(rows_dim.size, 10)
        return table[:, 0].astype(np.int64), table[:, 1:]

    def get(self, wait_until, names=SIM_PARAMETERS):
        values = self.call(self.parameters.get_parameters(names), wait_until).values
        return {name: parameter_value_to_python(value) for name, value in zip(names, values)}


def sim_command(namespace, *parameters):
    args = [sim_executable(), '--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        args += ['-p', parameter]
    return args


@pytest.fixture
def probe(ros_context, request, spin_in_thread):
    """A probe in a namespace of the test's own, where the test starts its sim."""
    namespace = '/sim_test_' + re.sub(r'\W', '_', request.node.name)[:60]
    probe = Probe(ros_context, namespace, spin_in_thread)
    yield probe
    probe.close()


def start_sim(processes, probe, tmp_path, *parameters):
    """The sim executable in the probe's namespace, its output in tmp_path/sim.log."""
    log_path = tmp_path / 'sim.log'
    with open(log_path, 'w') as log:
        process = processes.start(sim_command(probe.node.get_namespace(), *parameters),
                                  stdout=log, stdin=subprocess.DEVNULL)
    return process, log_path


def lockstep(processes, probe, tmp_path, wait_until, *parameters, respond=None):
    process, log = start_sim(processes, probe, tmp_path, 'mode:=lockstep', *parameters)
    probe.wait_ready(wait_until, process)
    probe.subscribe_states(respond)
    return process, log


SHARED_NAMESPACE = '/sim_test_shared'
SHARED_DURATION = 0.05  # s: K = 50 at 1khz; every test on the shared sim fits in it


@pytest.fixture(scope='module')
def shared_sim(tmp_path_factory):
    """One lockstep 1khz sim for the tests that start from a reset (each a fresh episode)."""
    log_path = tmp_path_factory.mktemp('shared_sim') / 'sim.log'
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            sim_command(SHARED_NAMESPACE, 'mode:=lockstep', 'scenario:=1khz',
                        f'duration:={SHARED_DURATION}'), stdout=log,
            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True)
    yield process, log_path
    try:  # as the processes fixture ends its children: SIGINT, then SIGKILL
        os.killpg(process.pid, signal.SIGINT)
        process.wait(timeout=5.0)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=5.0)
    except ProcessLookupError:
        pass


@pytest.fixture
def episode(shared_sim, ros_context, wait_until, spin_in_thread):
    """A probe on the shared sim at the start of a fresh episode: the sim was reset, and
    probe.states[0] is its state at t = 0. probe.log() is the sim's output since then."""
    process, log_path = shared_sim
    probe = Probe(ros_context, SHARED_NAMESPACE, spin_in_thread)
    try:
        probe.wait_ready(wait_until, process)
        probe.since = time.time_ns()  # nothing the previous tests left in the history
        probe.subscribe_states()
        offset = len(log_path.read_text())
        assert probe.reset(wait_until).success
        assert [stamp_ns(m) for m in probe.states] == [0]
        probe.log = lambda: log_path.read_text()[offset:]
        yield probe
    finally:
        probe.close()


# -- lockstep: exactly K steps, bit-identical to the core ------------------------------------
def drive(probe, k_last):
    """Answer state k with command(k) up to k_last, starting with the current state."""
    probe.respond = steps_through(k_last)
    probe.send(command(stamp_ns(probe.states[-1]) // 1_000_000))


def run_episode_like_the_core(probe, wait_until, scenario, duration, disturbance=None):
    """Drive a lockstep episode from its first state: exactly K steps, then no more, and the
    stream (stamps, positions, velocities, efforts) is the core Simulator's, bit for bit."""
    K = int(round(duration / scenario.dt))
    drive(probe, K)
    assert wait_until(lambda: len(probe.states) >= K + 1, REPLY_TIMEOUT), \
        f'{len(probe.states)} of {K + 1} states'
    assert wait_until(lambda: probe.status()['status'] == 'done', REPLY_TIMEOUT)
    assert probe.status()['step'] == str(K)
    probe.send(command(K))  # one command too many: the episode is over
    time.sleep(QUIET)
    assert len(probe.states) == K + 1

    commands = [command(k) for k in range(K)]
    expected_stamps, expected, _ = core_episode(scenario, duration, commands, disturbance)
    stamps, values = rows(probe.states)
    assert all(list(m.name) == JOINT_NAMES for m in probe.states)
    np.testing.assert_array_equal(stamps, np.arange(K + 1) * scenario.period_ns)
    np.testing.assert_array_equal(stamps, expected_stamps)
    assert_bitwise_equal(values, expected)
    # effort of state k + 1 is the command applied over period k
    assert_bitwise_equal(values[1:, 6:], commands)
    whole_stamps, whole_values = probe.whole_episode(wait_until)
    np.testing.assert_array_equal(whole_stamps, stamps)
    assert_bitwise_equal(whole_values, values)
    return values


def test_lockstep_episode_runs_k_steps_equal_to_the_core_bit_for_bit(episode, wait_until):
    # the shared sim: scenario 1khz, duration 0.05 s, so K = 50
    run_episode_like_the_core(episode, wait_until, get_scenario('1khz'), SHARED_DURATION)


def test_lockstep_delays_saturates_and_runs_the_chosen_plant_of_a_set(
        processes, probe, tmp_path, wait_until):
    """scenario 1khz_deploy with plant 3 of the set of seed 2 and tight actuator limits:
    the stream is the core's with that plant, the command of state k applied over period
    k + 1 (0 over the first), clipped; the effort published is that applied τ."""
    limit = (10.0, 400.0, 20.0)
    process, _ = lockstep(processes, probe, tmp_path, wait_until, 'scenario:=1khz_deploy',
                          'duration:=0.05', 'plant_seed:=2', 'plant_index:=3',
                          f'actuator_limit:={list(limit)}')
    assert wait_until(lambda: probe.states, REPLY_TIMEOUT), 'the initial state never came'
    K = 50
    drive(probe, K)
    assert wait_until(lambda: len(probe.states) >= K + 1, REPLY_TIMEOUT), \
        f'{len(probe.states)} of {K + 1} states'
    commands = [command(k) for k in range(K)]
    scenario = get_scenario('1khz_deploy')
    sim = Simulator(SimConfig(
        plant=set_plant(2, 3), period_ns=scenario.period_ns, substeps=scenario.substeps,
        steps=K, initial_state=scenario.initial_state, actuation_delay=1,
        actuator_limit=limit))
    expected = [[*sim.x, *sim.tau]]
    for tau in commands:
        sim.step(tau)
        expected.append([*sim.x, *sim.tau])
    _, values = rows(probe.states)
    assert_bitwise_equal(values, expected)
    applied = np.clip([[0.0, 0.0, 0.0]] + commands[:-1], -np.array(limit), limit)
    assert_bitwise_equal(values[1:, 6:], applied)
    assert np.abs(values[1:, 6:]).max(axis=0).tolist() == list(limit)  # the limits bite


def test_a_late_subscriber_gets_the_initial_state_and_a_disturbed_episode_is_the_cores(
        processes, probe, tmp_path, wait_until):
    scenario = get_scenario('1khz_disturbed')
    # The scenario's 4500 N pulse on q3, moved into a short episode and starting between two
    # samples (f_ext is evaluated at the RK4 stage times).
    disturbance = dict(scenario.disturbances[0], start=0.0205)
    process, _ = start_sim(processes, probe, tmp_path, 'mode:=lockstep',
                           'scenario:=1khz_disturbed', 'duration:=0.05',
                           f'disturbance.start:={disturbance["start"]}')
    probe.wait_ready(wait_until, process)  # its status comes after the initial state
    assert probe.status()['step'] == '0'

    probe.subscribe_states()  # a controller starting late
    assert wait_until(lambda: probe.states, REPLY_TIMEOUT), 'the initial state never came'
    time.sleep(QUIET)
    assert len(probe.states) == 1  # once
    first = probe.states[0]
    assert stamp_ns(first) == 0
    assert list(first.position) == list(scenario.initial_state[:3])
    assert list(first.velocity) == [0.0, 0.0, 0.0]
    assert list(first.effort) == [0.0, 0.0, 0.0]

    values = run_episode_like_the_core(probe, wait_until, scenario, 0.05, disturbance)
    # the pulse did act: without it the episode ends elsewhere
    _, undisturbed, _ = core_episode(scenario, 0.05, [command(k) for k in range(50)],
                                     dict(disturbance, magnitude=0.0))
    assert abs(values[-1, 2] - undisturbed[-1, 2]) > 1e-3


# -- realtime ----------------------------------------------------------------------------------
# The sim's realtime timer (rclpy: a callback never runs before its period, and runs late under
# load) advances the plant to the wall clock at every tick, publishing each period it caught
# up. So simulated time never runs ahead of the wall clock and lags it only while the machine
# stalls: the offset (receive time − stamp) of the least-lagged state of a second is the
# transport's latency, the same at the start and the end of a long window if simulated time
# keeps the wall clock's pace. Stated tolerance: over 3 s, those offsets move by less than
# 5 % of the time between them (a stall that covers one whole second of the window would).
CLOCK_TOLERANCE = 0.05
WINDOW = 3.0  # seconds
REALTIME_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)


def take_states(subscription):
    """[(DDS receive time ns, stamp ns)] of every state waiting in `subscription` (raw)."""
    taken = []
    with subscription.handle:
        while (message := subscription.handle.take_message(JointState, True)) is not None:
            raw, info = message
            sec, nanosec = struct.unpack_from('<iI', raw, 4)  # header.stamp in the CDR
            taken.append((info['received_timestamp'], sec * 1_000_000_000 + nanosec))
    return taken


def test_realtime_keeps_the_requested_rate_and_runs_past_the_episode_length(
        processes, probe, tmp_path, wait_until, ros_context):
    # duration 0.2 s: realtime runs until stopped, a lockstep episode would end there; no
    # gravity: with no controller the arm would fall to its bounds (the sim then stops)
    process, _ = start_sim(processes, probe, tmp_path, 'scenario:=1khz', 'duration:=0.2',
                           'g:=0.0')
    probe.wait_ready(wait_until, process)
    # The receive times are those of the middleware (taken from the subscription with their
    # message info, no executor): what is measured is the sim and the transport, not how fast
    # this process gets round to its callbacks.
    listener = rclpy.create_node('rate_listener', namespace=probe.node.get_namespace(),
                                 context=ros_context)
    # joint_states in realtime: reliable and volatile, as ros2_control's broadcaster offers
    subscription = listener.create_subscription(
        JointState, 'joint_states', lambda _: None, REALTIME_QOS, raw=True)
    try:
        samples = []
        deadline = time.monotonic() + START_TIMEOUT
        while not samples or samples[-1][1] < 0.3e9:  # warm-up: 0.3 s of simulated time
            assert time.monotonic() < deadline, 'no realtime states'
            time.sleep(0.02)
            samples += take_states(subscription)
        start = len(samples)
        end = time.monotonic() + WINDOW
        while time.monotonic() < end:
            time.sleep(0.02)
            samples += take_states(subscription)
    finally:
        listener.destroy_node()
    received, stamps = np.array(samples[start:], dtype=np.int64).T
    period = 1_000_000  # Δ = 1 ms in ns
    assert np.all(np.diff(stamps) > 0) and np.all(stamps % period == 0)  # whole periods
    offsets = received - stamps
    seconds = (received - received[0]) / 1e9
    first, last = seconds <= 1.0, seconds >= seconds[-1] - 1.0
    assert first.sum() > 10 and last.sum() > 10, 'too few states to measure'
    spacing = np.median(seconds[last]) - np.median(seconds[first])
    drift = (offsets[last].min() - offsets[first].min()) / 1e9
    superseded = int(np.sum(np.diff(stamps) // period - 1))
    print(f'realtime 1khz: {len(stamps)} states over {seconds[-1]:.2f} s ({superseded} '
          f'superseded); the least lag moved {drift * 1e3:+.1f} ms in {spacing:.2f} s')
    assert abs(drift) <= CLOCK_TOLERANCE * spacing
    assert stamps[-1] > 1.0e9  # well past duration = 0.2 s
    assert probe.status()['status'] == 'running'


# -- reset (on the shared sim: each test starts from a reset) -----------------------------------
def test_reset_restores_the_initial_state_and_t_zero(episode, wait_until):
    probe = episode
    first = probe.states[0]
    drive(probe, 20)
    assert wait_until(lambda: len(probe.states) == 21, REPLY_TIMEOUT)
    assert probe.states[-1].position[2] != 0.01  # it moved

    response = probe.reset(wait_until)
    assert response.success, response.message
    episode_number = int(re.search(r'episode (\d+)', response.message).group(1))
    assert wait_until(lambda: len(probe.states) >= 22, REPLY_TIMEOUT)
    initial = probe.states[21]
    assert stamp_ns(initial) == 0
    assert list(initial.position) == [0.01, 0.01, 0.01]
    assert list(initial.velocity) == [0.0, 0.0, 0.0]
    assert list(initial.effort) == [0.0, 0.0, 0.0]
    assert_bitwise_equal(rows([initial])[1], rows([first])[1])
    assert wait_until(lambda: probe.status()['episode'] == str(episode_number), REPLY_TIMEOUT)
    assert probe.status()['step'] == '0' and probe.status()['status'] == 'running'
    # the episode after the reset is the first episode again, bit for bit
    assert wait_until(lambda: len(probe.states) == 42, REPLY_TIMEOUT)
    np.testing.assert_array_equal(rows(probe.states[21:])[0], rows(probe.states[:21])[0])
    assert_bitwise_equal(rows(probe.states[21:])[1], rows(probe.states[:21])[1])


def test_a_new_initial_state_takes_effect_at_the_next_reset(episode, wait_until):
    probe = episode
    new_initial = [0.2, -0.1, 0.3, 0.5, 0.0, -0.25]
    try:
        result = probe.call(probe.parameters.set_parameters(
            [Parameter('initial_state', value=new_initial)]), wait_until).results[0]
        assert result.successful, result.reason
        assert len(probe.states) == 1  # the running episode is not disturbed
        probe.reset(wait_until)
        assert wait_until(lambda: len(probe.states) == 2, REPLY_TIMEOUT)
        assert stamp_ns(probe.states[-1]) == 0
        assert [*probe.states[-1].position, *probe.states[-1].velocity] == new_initial
    finally:  # the shared sim's other tests start from the scenario's initial state
        probe.call(probe.parameters.set_parameters(
            [Parameter('initial_state', value=list(get_scenario('1khz').initial_state))]),
            wait_until)


# -- refused parameters ------------------------------------------------------------------------
def one_step_is_the_cores(probe, wait_until):
    """The next step from the initial state is the core's with the scenario's values."""
    count = len(probe.states)
    probe.send(command(0))
    assert wait_until(lambda: len(probe.states) == count + 1, REPLY_TIMEOUT)
    _, expected, _ = core_episode(get_scenario('1khz'), 2.0, [command(0)])
    assert_bitwise_equal(rows(probe.states[-1:])[1], expected[1:])


@pytest.mark.parametrize('name, value', [
    ('model', 'rrr'),
    ('substeps', 0),
    ('control_period', math.nan),
    ('disturbance.shape', 'bogus'),
    ('initial_state', [0.0] * 5),
    ('friction', [0.0, 0.0]),
    ('mode', 'fast'),
    ('m3', -1.0),
    ('disturbance.joint', 4),
    ('scenario', '1khz_disturbed'),  # read-only
])
def test_a_refused_parameter_names_itself_and_changes_nothing(episode, wait_until, name, value):
    probe = episode
    before = probe.get(wait_until)
    result = probe.call(probe.parameters.set_parameters([Parameter(name, value=value)]),
                        wait_until).results[0]
    assert result.successful is False
    assert name in result.reason, result.reason
    assert probe.get(wait_until) == before
    one_step_is_the_cores(probe, wait_until)  # the running plant is the one it was


def test_an_atomic_set_with_one_refused_value_changes_nothing(episode, wait_until):
    probe = episode
    before = probe.get(wait_until)
    assert before['substeps'] == 4
    result = probe.call(probe.parameters.set_parameters_atomically([
        Parameter('substeps', value=2), Parameter('friction', value=[1.0, 2.0])]),
        wait_until).result
    assert result.successful is False
    assert 'friction' in result.reason, result.reason
    assert probe.get(wait_until) == before
    one_step_is_the_cores(probe, wait_until)


# -- refused commands --------------------------------------------------------------------------
def test_a_refused_command_does_not_move_the_plant_and_is_logged(episode, wait_until):
    probe = episode
    # the warning is throttled to one a second: one bad command of each kind per second
    for bad, text in (([1.0, 2.0], 'refused command [1.0, 2.0]'),
                      ([math.nan, 0.0, 0.0], 'refused command [nan, 0.0, 0.0]')):
        probe.send(bad)
        assert wait_until(lambda text=text: text in probe.log(), REPLY_TIMEOUT), probe.log()
        time.sleep(1.05)
    for bad in ([0.0, 0.0, 0.0, 0.0], [0.0, math.inf, 0.0], []):
        probe.send(bad)
    time.sleep(QUIET)
    assert len(probe.states) == 1  # no new state for any of them
    assert probe.status()['step'] == '0'
    assert re.search(r'WARN.*refused command .*need 3 finite efforts', probe.log())
    one_step_is_the_cores(probe, wait_until)  # the state did not change


# -- an overdue command -------------------------------------------------------------------------
def test_a_lockstep_state_whose_command_is_overdue_is_published_again(
        processes, probe, tmp_path, wait_until):
    """Nobody answers the initial state: the sim publishes the same message again, every
    LOCKSTEP_RESEND_AFTER (a first command lost to a match still being made is not waited
    for for ever), without advancing. Once a command without a stamp label came, it stops:
    such a controller could answer a repeat too, and that answer would drive the next state."""
    lockstep(processes, probe, tmp_path, wait_until, 'scenario:=1khz')
    statuses = len(probe.statuses)
    assert wait_until(lambda: probe.resends >= 2, REPLY_TIMEOUT), \
        'the state waiting for its command was not published again'
    assert len(probe.states) == 1 and probe.status()['step'] == '0'
    # sim/status is repeated too (every LOCKSTEP_STATUS_EVERY): the episode, not advancing
    assert wait_until(lambda: len(probe.statuses) >= statuses + 2, REPLY_TIMEOUT), \
        'sim/status was not published again while the episode waited'
    assert all({kv.key: kv.value for kv in m.values}['step'] == '0'
               for m in probe.statuses[statuses:])
    one_step_is_the_cores(probe, wait_until)  # an unlabelled command: one step
    resends, statuses = probe.resends, len(probe.statuses)
    # watched by the sim's own timer, not a sleep: the timer that would resend the state
    # publishes a status every LOCKSTEP_STATUS_EVERY (0.5 s); three of them span more than
    # two resend periods (LOCKSTEP_RESEND_AFTER, 0.5 s) however slowly the sim runs
    assert wait_until(lambda: len(probe.statuses) >= statuses + 3, REPLY_TIMEOUT), \
        'sim/status was not published again after the step'
    assert (probe.resends, len(probe.states)) == (resends, 2)


def test_lockstep_sim_status_says_when_its_controller_connects_and_leaves(
        processes, probe, tmp_path, wait_until):
    """sim/status counts the joint_states readers and command writers the sim is matched
    with, and comes again when they change, before any episode: the episode runner waits on
    it for a worker whose sim and smc are still discovering each other. It counts its own
    readers too (the probe's), which a recorder waits for."""
    process, _ = start_sim(processes, probe, tmp_path, 'mode:=lockstep', 'autostart:=false',
                           'scenario:=1khz_quick')
    probe.wait_ready(wait_until, process)  # the probe's command writer is matched

    def matched():
        values = probe.status()
        return int(values['joint_states_readers']), int(values['command_writers'])
    assert wait_until(lambda: matched() == (0, 1), REPLY_TIMEOUT), \
        f'sim/status says {matched()} (readers, writers), not the probe\'s writer alone'
    # the count is the sim's matched-event count: a status sent as the DDS match was made
    # can precede the event, and the sim says it again once the event is taken
    assert wait_until(lambda: int(probe.status()['status_readers']) >= 1, REPLY_TIMEOUT), \
        f'sim/status does not count the probe as its reader: {probe.status()}'
    probe.subscribe_states()
    assert wait_until(lambda: matched() == (1, 1), REPLY_TIMEOUT), \
        f'sim/status says {matched()} (readers, writers) after the probe subscribed'
    probe.node.destroy_subscription(probe.state_subscription)
    assert wait_until(lambda: matched() == (0, 1), REPLY_TIMEOUT), \
        f'sim/status says {matched()} (readers, writers) after the probe left'
    assert all({kv.key: kv.value for kv in m.values}['step'] == '0'
               for m in probe.statuses), 'the sim advanced without a reset or a command'


# -- divergence --------------------------------------------------------------------------------
def test_divergence_stops_the_episode_with_state_bound_until_a_reset(episode, wait_until):
    probe = episode
    drive(probe, 5)
    assert wait_until(lambda: len(probe.states) == 6, REPLY_TIMEOUT)
    probe.send([0.0, 0.0, 1e9])  # q̇3 jumps by ~4e4 m/s in one period: |q̇| >= 1e4
    assert wait_until(lambda: probe.status()['status'] == 'diverged', REPLY_TIMEOUT)
    status = probe.status()
    assert status['reason'] == 'state_bound'
    assert status['step'] == '5' and float(status['time']) == 0.005
    assert probe.statuses[-1].level == DiagnosticStatus.ERROR
    assert 'state_bound' in probe.statuses[-1].message
    assert wait_until(lambda: 'diverged (state_bound)' in probe.log(), REPLY_TIMEOUT)
    # the episode's states up to the one the failing period started from, whole
    whole_stamps, whole_values = probe.whole_episode(wait_until)
    stamps, values = rows(probe.states)
    np.testing.assert_array_equal(whole_stamps, stamps)
    assert_bitwise_equal(whole_values, values)

    probe.respond = None
    for k in range(3):  # it no longer advances, whatever it is sent
        probe.send(command(k))
    time.sleep(QUIET)
    assert len(probe.states) == 6
    assert probe.status()['status'] == 'diverged'

    assert probe.reset(wait_until).success
    assert wait_until(lambda: len(probe.states) == 7, REPLY_TIMEOUT)
    assert stamp_ns(probe.states[-1]) == 0
    assert wait_until(lambda: probe.status()['status'] == 'running', REPLY_TIMEOUT)
    one_step_is_the_cores(probe, wait_until)


def test_on_the_paper_model_sim_status_says_diverged_singular_inertia_at_t(
        processes, probe, tmp_path, wait_until):
    """`model:=paper` (SPEC 1.2), answered with the computed torque of q̈3 = 20 m/s² on the
    printed model: the episode stops at the period that meets det M = 0, where the core
    Simulator does, and sim/status says so."""
    paper = PlantParams(model='paper')
    p = paper.as_array()

    def computed_torque(state):
        x = np.array([*state.position, *state.velocity])
        return list(rigid_body_torque(x, np.array([0.0, 0.0, 20.0]), p))
    lockstep(processes, probe, tmp_path, wait_until, 'scenario:=1khz', 'duration:=0.2',
             'model:=paper', respond=computed_torque)
    assert wait_until(lambda: probe.status()['status'] == 'diverged', REPLY_TIMEOUT), \
        probe.status()
    scenario = get_scenario('1khz')
    core = Simulator(SimConfig(plant=paper, period_ns=scenario.period_ns,
                               substeps=scenario.substeps, steps=200))
    while core.step(rigid_body_torque(core.x, np.array([0.0, 0.0, 20.0]), p)) != 'diverged':
        pass
    status = probe.status()
    assert (status['reason'], status['time'], status['step']) == (
        'singular_inertia', repr(core.t), str(core.k))
    assert probe.statuses[-1].message == f'diverged: singular_inertia at t = {core.t:g} s'
    assert probe.statuses[-1].level == DiagnosticStatus.ERROR
    assert len(probe.states) == core.k + 1
    assert_bitwise_equal([*probe.states[-1].position, *probe.states[-1].velocity], core.x)


# -- invalid start arguments -------------------------------------------------------------------
def test_invalid_start_parameters_exit_non_zero_with_a_clear_message(processes, tmp_path):
    bad_file = tmp_path / 'bad.yaml'
    bad_file.write_text('/**:\n  ros__parameters:\n    disturbance:\n      shape: bogus\n')
    broken_file = tmp_path / 'broken.yaml'
    broken_file.write_text('/**: [ros__parameters: {\n')
    cases = {
        'model': ['-p', 'model:=rrr'],
        'substeps': ['-p', 'substeps:=0'],
        'control_period': ['-p', 'control_period:=.nan'],
        'initial_state': ['-p', 'initial_state:=[1.0,2.0]'],
        'disturbance shape': ['--params-file', str(bad_file)],
        str(broken_file): ['--params-file', str(broken_file)],
        str(tmp_path / 'missing.yaml'): ['--params-file', str(tmp_path / 'missing.yaml')],
    }
    started = {name: processes.start([sim_executable(), '--ros-args', *args],
                                     stdin=subprocess.DEVNULL)
               for name, args in cases.items()}  # at once: each needs about a second
    for name, process in started.items():
        output, _ = process.communicate(timeout=START_TIMEOUT)
        assert process.returncode == 1, output
        assert 'Traceback' not in output, output
        assert 'sim: invalid' in output, output
        assert name in output[output.index('sim: invalid'):], output  # the reason names it


def test_the_core_simulator_delays_then_clips_and_a_failed_period_keeps_the_pending_command():
    sim = Simulator(SimConfig(period_ns=1_000_000, substeps=4, steps=3, actuation_delay=1,
                              actuator_limit=(1.0, 500.0, 2.0)))
    sim.step([5.0, 300.0, -7.0])
    assert sim.tau.tolist() == [0.0, 0.0, 0.0]  # over [0, Δ): nothing yet
    sim.step([0.5, 1000.0, 1.0])
    assert sim.tau.tolist() == [1.0, 300.0, -2.0]  # the first command, clipped
    sim.step([0.0, 0.0, 0.0])
    assert sim.tau.tolist() == [0.5, 500.0, 1.0]
    with pytest.raises(ValueError, match='actuation_delay must be 0 or 1'):
        SimConfig(actuation_delay=2)
    with pytest.raises(ValueError, match='actuator_limit needs 3 values > 0'):
        SimConfig(actuator_limit=(1.0, 0.0, 1.0))
