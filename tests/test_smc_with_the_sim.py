"""The `smc` node with the real `sim` node over real DDS on localhost (SPEC 6). No
mocks: both executables run as `ros2 run` starts them.

Shown: a lockstep episode of a shipped preset (loaded with --params-file) is the core loop's
(Simulator + law in process) bit for bit; a parameter set while running takes effect
at the next control step; an atomic gain set is applied whole; refused parameters give the
reason and keep the gains; the smc/* topics carry the state's stamp and the step's values; a
reset clears the fuzzy ṡ memory. The smc alone, with this process as its arm, is
ros2_ws/src/cyl_arm_smc/test/test_smc_node.py.

Most tests put themselves on the command path (`smc` publishes to a remapped topic that the
test relays to `sim`), so that they can hold the loop between two control steps and know
which state every command answers.
"""

import dataclasses
import math
import os
import signal
import subprocess
import threading
import time

from ament_index_python.packages import get_package_prefix
from ament_index_python.packages import get_package_share_directory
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
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.simulator import SimConfig
from cyl_arm_sim.simulator import Simulator
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ERROR
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import REFERENCE
from cyl_arm_smc.laws import SURFACE
from cyl_arm_smc.laws import TAU
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import paper_reference


# The first start after a build compiles the numba kernels; later starts take a second or two.
START_TIMEOUT = 60.0
REPLY_TIMEOUT = 20.0  # generous: other work shares the two cores
STATE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
# smc/* diagnostics: only what is published from now on.
LIVE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELAYED = 'smc_out'  # where the relayed smc publishes its commands
DIAGNOSTICS = {'smc/reference': REFERENCE, 'smc/tracking_error': ERROR,
               'smc/sliding_surface': SURFACE}
JOINT_NAMES = ['theta1', 'q2', 'q3']
CONVENTIONAL = load_preset('conventional_smc')
CONTROLLER_PARAMETERS = [*GENE_NAMES, 'law', 'boundary_layer', 'fuzzy.phi_s', 'fuzzy.phi_r']


def executable(package, name):
    return os.path.join(get_package_prefix(package), 'lib', package, name)


def preset_file(name):
    return os.path.join(get_package_share_directory('cyl_arm_smc'), 'config', f'{name}.yaml')


def sim_command(namespace, *parameters):
    args = [executable('cyl_arm_sim', 'sim'), '--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        args += ['-p', parameter]
    return args


def smc_command(namespace, preset):
    return [executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', f'__ns:={namespace}',
            '--params-file', preset_file(preset), '-r', f'effort_controller/commands:={RELAYED}']


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def assert_bitwise_equal(actual, expected):
    np.testing.assert_array_equal(actual, expected)
    assert np.array_equal(np.asarray(actual, float).view(np.int64),
                          np.asarray(expected, float).view(np.int64))


def status_of(statuses):
    """The `status` value of the last sim/status message ('' before the first)."""
    values = {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}
    return values.get('status', '')


def short(name, duration):
    return dataclasses.replace(get_scenario(name), duration=duration)


class Offline:
    """The controller the node should be, run here on the states the node received."""

    def __init__(self, config, origin_ns=0):
        self.config = config
        self.reference = paper_reference()
        self.nominal = PlantParams().as_array()
        self.memory = new_state()
        self.origin_ns = origin_ns  # the stamp of the first state the node answered

    def step(self, state, config=None):
        """One control step on a JointState: [τ, s, e, q_d, v] (5, 3). `config` changes the
        gains from here on, the memory (ṡ estimate) carries over, as in the node."""
        self.config = config or self.config
        x = np.array([*state.position, *state.velocity])
        out = np.zeros((5, 3))
        control((stamp_ns(state) - self.origin_ns) / 1e9, x, self.config.gene_array(),
                self.config.settings_array(), self.reference, self.nominal, self.memory, out)
        return out


def with_genes(config, **changes):
    genes = dict(zip(GENE_NAMES, config.genes))
    genes.update(changes)
    return dataclasses.replace(config, genes=tuple(genes[name] for name in GENE_NAMES))


def answered_stamp(command):
    """The state stamp a command says it answers (layout label `...@<stamp ns>`), or None."""
    if command.layout.dim:
        _, at, stamp = command.layout.dim[0].label.rpartition('@')
        if at and stamp.isdigit():
            return int(stamp)
    return None


def same_state(a, b):
    return stamp_ns(a) == stamp_ns(b) and [*a.position, *a.velocity, *a.effort] == \
        [*b.position, *b.velocity, *b.effort]


class Loop:
    """sim → smc → this node → sim: the real nodes' lockstep loop with the test on the
    command path, so that the test can hold the loop between two control steps.

    `states` holds each state once from the first reset on (what the sim published before
    is ignored; a repeated state, as a resend, is not recorded again) and
    `commands[k]` is the smc's answer to `states[k]`: the first command that says it answers
    that stamp (or, unlabelled, the first) received after the previous one was passed on.
    Command k is passed on to the sim only when run_to() allows it; the sim publishes state
    k + 1 only then, so no state is missed here however slowly this process runs.
    """

    def __init__(self, context, namespace, spin_in_thread):
        self.node = rclpy.create_node('loop', namespace=namespace, context=context)
        self.states, self.commands, self.statuses = [], [], []
        self.diagnostics = {topic: [] for topic in DIAGNOSTICS}
        self._messages = []  # the command messages as received (with their layout)
        self.received = []   # every command message, in arrival order
        self._answers = []   # commands received since the last one passed on, not yet used
        self._lock = threading.Lock()
        self._limit = self._forwarded = 0
        self._new_episode = False
        self._since = math.inf  # system time (ns) of the first reset
        node = self.node
        self.forward_publisher = node.create_publisher(
            Float64MultiArray, 'effort_controller/commands', COMMAND_QOS)
        self.command_subscription = node.create_subscription(
            Float64MultiArray, RELAYED, self._command_callback, COMMAND_QOS)
        self.state_subscription = node.create_subscription(
            JointState, 'joint_states', self._state_callback, STATE_QOS)
        self.diagnostic_subscriptions = [
            node.create_subscription(JointState, topic, self.diagnostics[topic].append,
                                     LIVE_QOS) for topic in DIAGNOSTICS]
        node.create_subscription(DiagnosticStatus, 'sim/status', self.statuses.append,
                                 STATUS_QOS)
        self.reset_client = node.create_client(Trigger, 'sim/reset')
        self.smc = AsyncParameterClient(node, 'smc')
        self.spun = spin_in_thread(node)

    def close(self):
        self.spun.close()

    def _state_callback(self, msg, info):
        with self._lock:
            if info['source_timestamp'] < self._since:
                return  # published before this node's first reset (the sim's history)
            new_episode = self._new_episode and stamp_ns(msg) == 0
            if self.states and same_state(msg, self.states[-1]) and not new_episode:
                return  # the same state again
            self._new_episode = self._new_episode and not new_episode
            self.states.append(msg)
            self._match()
            self._forward()

    def _command_callback(self, msg):
        with self._lock:
            self.received.append(msg)
            self._answers.append(msg)
            self._match()
            self._forward()

    def _match(self):
        while len(self.commands) < len(self.states):
            wanted = stamp_ns(self.states[len(self.commands)])
            for i, answer in enumerate(self._answers):
                if answered_stamp(answer) in (wanted, None):
                    self._messages.append(answer)
                    self.commands.append(list(answer.data))
                    del self._answers[:i + 1]
                    break
            else:
                return

    def _forward(self):
        while self._forwarded < min(len(self.commands), self._limit):
            self.forward_publisher.publish(self._messages[self._forwarded])
            self._forwarded += 1
            self._answers.clear()  # none of them can answer the state this one leads to

    def wait_ready(self, wait_until, *processes):
        """Both nodes are up and matched with this one."""
        def ready():
            for process in processes:
                assert process.poll() is None, f'{process.args[0]} exited while starting'
            return (self.forward_publisher.get_subscription_count() >= 1
                    and self.command_subscription.get_publisher_count() >= 1
                    and self.state_subscription.get_publisher_count() >= 1
                    and all(s.get_publisher_count() >= 1
                            for s in self.diagnostic_subscriptions)
                    and self.reset_client.service_is_ready()
                    and self.smc.services_are_ready())
        assert wait_until(ready, START_TIMEOUT), 'sim and smc did not come up'

    def call(self, send, wait_until, attempts=1):
        """`send()` a request and wait for its reply. An idempotent request may be sent
        again: one sent right after the service matched can go unanswered when the server's
        reply writer has not yet matched this client's reader."""
        for _ in range(attempts):
            future = send()
            if wait_until(future.done, REPLY_TIMEOUT / attempts):
                return future.result()
        raise AssertionError(f'no reply to {attempts} request(s)')

    def reset(self, wait_until):
        """Reset the sim while the loop is held (the held command is dropped) and wait for the
        state at t = 0 and its answer (should the smc's first answer be lost while its writer
        is still being matched with this node, the lockstep sim publishes the state again and
        the smc answers it again). Returns the index of the state at t = 0."""
        with self._lock:
            assert len(self.commands) >= len(self.states) - 1, 'the loop is not held'
            del self.states[len(self.commands):]  # a state at t = 0 nobody answered
            index = len(self.states)
            self._forwarded = self._limit = index
            self._answers.clear()
            self._new_episode = True
            self._since = min(self._since, time.time_ns())
        assert self.call(lambda: self.reset_client.call_async(Trigger.Request()),
                         wait_until).success
        assert wait_until(lambda: len(self.commands) > index, REPLY_TIMEOUT), \
            'no answer to the state at t = 0 after the reset'
        self.run_to(index, wait_until)
        assert stamp_ns(self.states[index]) == 0
        return index

    def drop_before(self, index):
        """Forget the states and commands before `index` (the loop held at or after it)."""
        with self._lock:
            del self.states[:index], self.commands[:index], self._messages[:index]
            self._forwarded -= index
            self._limit -= index

    def run_to(self, n, wait_until):
        """Let the loop run until command n is computed, and hold it there."""
        with self._lock:
            self._limit = n
            self._forward()
        assert wait_until(lambda: len(self.commands) == n + 1 and len(self.states) == n + 1,
                          REPLY_TIMEOUT), \
            f'{len(self.states)} states, {len(self.commands)} commands; waited for {n + 1}'
        time.sleep(0.02)
        assert len(self.commands) == len(self.states) == n + 1  # no extra state or command

    def set(self, wait_until, name, value):
        """Set one smc parameter (set_parameters); its SetParametersResult."""
        return self.call(lambda: self.smc.set_parameters([Parameter(name, value=value)]),
                         wait_until).results[0]

    def set_atomically(self, wait_until, parameters, attempts=1):
        return self.call(lambda: self.smc.set_parameters_atomically(parameters),
                         wait_until, attempts=attempts).result

    def get(self, wait_until, names=CONTROLLER_PARAMETERS):
        values = self.call(lambda: self.smc.get_parameters(names), wait_until,
                           attempts=3).values
        return {name: parameter_value_to_python(v) for name, v in zip(names, values)}

    def check_commands(self, offline, indices, config=None):
        """Commands[k] for k in indices are offline's, bit for bit (and are what the sim
        applied: the effort of state k + 1)."""
        for number, k in enumerate(indices):
            out = offline.step(self.states[k], config if number == 0 else None)
            assert_bitwise_equal(self.commands[k], out[TAU])
            if k + 1 < len(self.states) and stamp_ns(self.states[k + 1]) > 0:
                assert_bitwise_equal(self.states[k + 1].effort, self.commands[k])


def config_values(config):
    """The smc parameter values of a ControllerConfig (as get_parameters returns them)."""
    values = dict(zip(GENE_NAMES, config.genes))
    values.update({'law': config.law, 'boundary_layer': config.boundary_layer,
                   'fuzzy.phi_s': config.phi_s, 'fuzzy.phi_r': config.phi_r})
    return values


def config_parameters(config):
    return [Parameter(name, value=value) for name, value in config_values(config).items()]


def end_group(process):
    """As the processes fixture ends its children: SIGINT, then SIGKILL."""
    try:
        os.killpg(process.pid, signal.SIGINT)
        process.wait(timeout=5.0)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=5.0)
    except ProcessLookupError:
        pass


SHARED_NAMESPACE = '/smc_test_shared'


@pytest.fixture(scope='module')
def shared_pair():
    """One lockstep 1khz sim and one relayed conventional_smc, for the tests that begin with
    the preset's gains and a reset (each a fresh episode)."""
    started = [subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL, start_new_session=True) for command in (
            sim_command(SHARED_NAMESPACE, 'scenario:=1khz', 'mode:=lockstep',
                        'autostart:=false'),
            smc_command(SHARED_NAMESPACE, 'conventional_smc'))]
    yield started
    for process in started:
        end_group(process)


@pytest.fixture
def loop(shared_pair, ros_context, wait_until, spin_in_thread):
    """A relay on the shared pair, at the first state of a fresh episode with the preset's
    gains: loop.states[0] is the state at t = 0 and loop.commands[0] the answer to it."""
    loop = Loop(ros_context, SHARED_NAMESPACE, spin_in_thread)
    try:
        loop.wait_ready(wait_until, *shared_pair)
        # the first call after the services matched: sent again if unanswered (idempotent)
        result = loop.set_atomically(wait_until, config_parameters(CONVENTIONAL), attempts=3)
        assert result.successful, result.reason
        loop.drop_before(loop.reset(wait_until))  # the test's episode only: from t = 0
        yield loop
    finally:
        loop.close()


# -- episodes equal to the twin's ------------------------------------------------------------
def core_episode(scenario, config):
    """The states x_0 … x_{K−1} and commands τ_0 … τ_{K−1} of the core loop run here (the
    Simulator and the law, as Offline steps it): what the two nodes must give bit for bit."""
    sim = Simulator(SimConfig(plant=scenario.plant_params(), period_ns=scenario.period_ns,
                              substeps=scenario.substeps, steps=scenario.steps,
                              initial_state=scenario.initial_state,
                              disturbances=scenario.disturbance_array()))
    offline = Offline(config)
    positions, efforts = [], []
    for _ in range(scenario.steps):
        state = JointState(position=sim.x[:3].tolist(), velocity=sim.x[3:].tolist())
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(sim.stamp_ns, 10**9)
        tau = offline.step(state)[TAU]
        positions.append(sim.x[:3].copy())
        efforts.append(tau.copy())
        sim.step(tau)
    return np.array(positions), np.array(efforts)


def test_the_preset_episode_over_ros_is_the_core_loops(processes, ros_context, wait_until,
                                                       spin_in_thread):
    """smc loaded with --params-file conventional_smc.yaml, sim in lockstep (1khz, 0.2 s):
    the episode is the core loop's (Simulator + law in this process) — trajectory and efforts
    bit for bit (the optimizer's runner and twin: cyl_arm_ga/test/test_ros_episode_runner)."""
    namespace = '/smc_test_twin'
    scenario = short('1khz', 0.2)
    K = scenario.steps
    started = [processes.start(command, stdin=subprocess.DEVNULL) for command in (
        sim_command(namespace, 'scenario:=1khz', 'mode:=lockstep', 'duration:=0.2',
                    'autostart:=false'),
        smc_command(namespace, 'conventional_smc'))]
    loop = Loop(ros_context, namespace, spin_in_thread)
    try:
        loop.wait_ready(wait_until, *started)
        assert loop.get(wait_until) == config_values(CONVENTIONAL)  # from the file
        assert loop.reset(wait_until) == 0
        loop.run_to(K, wait_until)  # the sim ends the episode at K; smc answers state K too
        assert wait_until(lambda: status_of(loop.statuses) == 'done', REPLY_TIMEOUT), \
            'the sim did not end the episode'
        states = loop.states
    finally:
        loop.close()

    stamps = np.array([stamp_ns(m) for m in states])
    np.testing.assert_array_equal(stamps, np.arange(K + 1) * scenario.period_ns)
    positions, efforts = core_episode(scenario, CONVENTIONAL)
    assert_bitwise_equal([m.position for m in states[:K]], positions)
    assert_bitwise_equal([m.effort for m in states[1:]], efforts)


def test_a_gain_set_while_running_applies_at_the_next_step(loop, wait_until):
    loop.run_to(10, wait_until)  # command 10 is computed with the preset, and held
    assert loop.get(wait_until)['lambda1'] == 50.0
    result = loop.set(wait_until, 'lambda1', 80.0)
    assert result.successful, result.reason
    assert loop.get(wait_until)['lambda1'] == 80.0
    loop.run_to(20, wait_until)

    new = with_genes(CONVENTIONAL, lambda1=80.0)
    offline = Offline(CONVENTIONAL)
    loop.check_commands(offline, range(0, 11))
    loop.check_commands(offline, range(11, 21), new)  # the next step on: the new λ1
    # the change is visible: the preset would have answered state 11 otherwise
    assert Offline(CONVENTIONAL).step(loop.states[11])[TAU, 0] != loop.commands[11][0]


def test_an_atomic_gain_set_is_applied_whole(loop, wait_until):
    loop.run_to(5, wait_until)
    new_genes = dict(c1=30.0, c2=2.0, c3=15.0, c4=0.5, c5=25.0, c6=1.5, lambda1=10.0,
                     lambda2=70.0, lambda3=35.0)
    new = with_genes(CONVENTIONAL, **new_genes)
    result = loop.set_atomically(wait_until, config_parameters(new))
    assert result.successful, result.reason
    got = loop.get(wait_until)
    assert {name: got[name] for name in new_genes} == new_genes
    loop.run_to(10, wait_until)
    offline = Offline(CONVENTIONAL)
    loop.check_commands(offline, range(0, 6))
    loop.check_commands(offline, range(6, 11), new)


REFUSED = [
    ('c2', 0.0, 'c2'),
    ('lambda1', -1.0, 'lambda1'),
    ('c1', math.nan, 'c1'),
    ('c1', math.inf, 'c1'),
    ('law', 'bogus', 'law'),
    ('boundary_layer', -0.1, 'boundary_layer'),
    ('nominal.model', 'rrr', 'nominal.model'),
    ('fuzzy.phi_s', 0.0, 'fuzzy.phi_s'),
    # rclpy checks the type against the declared one before the node's callback, and its
    # reason does not name the parameter (set_parameters answers per parameter, in order)
    ('c1', 20, 'Wrong parameter type'),
]


def test_refused_parameters_give_the_reason_and_keep_the_gains(loop, wait_until):
    before = loop.get(wait_until)
    offline = Offline(CONVENTIONAL)
    loop.check_commands(offline, [0])
    k = 0
    for name, value, named in REFUSED:
        result = loop.set(wait_until, name, value)
        assert result.successful is False, (name, value)
        assert named in result.reason, (name, value, result.reason)
        assert loop.get(wait_until) == before, (name, value)
        loop.run_to(k + 2, wait_until)  # the commands still follow the preset's gains
        loop.check_commands(offline, [k + 1, k + 2])
        k += 2

    # an atomic set with one refused value changes nothing, not even the valid ones
    result = loop.set_atomically(wait_until, [Parameter('c1', value=25.0),
                                              Parameter('c2', value=0.0)])
    assert result.successful is False and 'c2' in result.reason, result.reason
    assert loop.get(wait_until) == before
    loop.run_to(k + 2, wait_until)
    loop.check_commands(offline, [k + 1, k + 2])


def test_the_diagnostic_topics_carry_the_state_stamp_and_the_step_values(loop, wait_until):
    loop.run_to(10, wait_until)
    assert wait_until(lambda: all(len(v) >= 11 for v in loop.diagnostics.values()),
                      REPLY_TIMEOUT)

    def published(topic, state):
        """The latest message on `topic` with the state's stamp."""
        matching = [m for m in loop.diagnostics[topic] if m.header.stamp == state.header.stamp]
        assert matching, (topic, stamp_ns(state))
        return matching[-1]

    offline = Offline(CONVENTIONAL)
    for k in range(11):
        out = offline.step(loop.states[k])
        for topic, row in DIAGNOSTICS.items():
            message = published(topic, loop.states[k])
            assert list(message.name) == JOINT_NAMES
            assert_bitwise_equal(message.position, out[row])
    # e = q_d − q of the state itself
    state = loop.states[3]
    assert_bitwise_equal(np.array(published('smc/tracking_error', state).position),
                         np.array(published('smc/reference', state).position)
                         - np.array(state.position))


# -- fuzzy memory and resets -----------------------------------------------------------------
def test_a_reset_clears_the_fuzzy_memory(processes, ros_context, wait_until, spin_in_thread):
    namespace = '/smc_test_fuzzy'
    started = [processes.start(command, stdin=subprocess.DEVNULL) for command in (
        sim_command(namespace, 'scenario:=1khz', 'mode:=lockstep', 'autostart:=false'),
        smc_command(namespace, 'fuzzy_smc'))]
    loop = Loop(ros_context, namespace, spin_in_thread)
    try:
        loop.wait_ready(wait_until, *started)
        fuzzy = load_preset('fuzzy_smc')
        assert loop.get(wait_until)['law'] == 'fuzzy_smc'  # from the parameter file
        assert loop.reset(wait_until) == 0
        loop.run_to(15, wait_until)
        # held at state 15, the lockstep sim publishes it again; the smc answers each repeat
        # with the command it sent (a second step would have found ṡ = 0: another command)
        stamp = stamp_ns(loop.states[15])

        def answers():
            return [m for m in loop.received if answered_stamp(m) == stamp]
        assert wait_until(lambda: len(answers()) >= 3, REPLY_TIMEOUT), \
            f'the held state was not answered again ({len(answers())} answer(s))'
        for answer in answers():
            assert_bitwise_equal(answer.data, loop.commands[15])
        offline = Offline(fuzzy)
        loop.check_commands(offline, range(0, 16))
        # ṡ does matter: without the memory of state 4, command 5 would differ
        assert not np.array_equal(Offline(fuzzy).step(loop.states[5])[TAU], loop.commands[5])

        first = loop.reset(wait_until)  # with the memory of step 15
        assert first == 16
        # the first command after the reset is a fresh controller's
        assert_bitwise_equal(loop.commands[first], Offline(fuzzy).step(loop.states[first])[TAU])
        loop.run_to(first + 15, wait_until)
        loop.check_commands(offline, range(first, first + 16))  # carried over, as the node
        # and the episode is the first one again
        assert_bitwise_equal(np.array(loop.commands[first:]), np.array(loop.commands[:16]))
        assert [stamp_ns(m) for m in loop.states[first:]] == \
            [stamp_ns(m) for m in loop.states[:16]]
    finally:
        loop.close()
