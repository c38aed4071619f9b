"""The `smc` node alone over real DDS on localhost, this process standing in for its arm (no
mocks: the executable runs as `ros2 run` starts it).

Shown: invalid start arguments exit non-zero with the reason; smc/status counts the
writers and readers the smc is matched with, at every change; a JointState in another
writer's layout is read by joint name, and one that lacks a joint is refused. The smc with
the real `sim` node is tests/test_smc_with_the_sim.py.
"""

import math
import os
import re
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rcl_interfaces.msg import Log
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_model.dynamics import PlantParams
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import REFERENCE
from cyl_arm_smc.laws import TAU
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import paper_reference


# The first start after a build compiles the numba kernels; later starts take a second or two.
START_TIMEOUT = 60.0
STATE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
# smc/* diagnostics: only what is published from now on.
LIVE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
JOINT_NAMES = ['theta1', 'q2', 'q3']
CONVENTIONAL = load_preset('conventional_smc')


def executable(package, name):
    return os.path.join(get_package_prefix(package), 'lib', package, name)


def preset_file(name):
    return os.path.join(get_package_share_directory('cyl_arm_smc'), 'config', f'{name}.yaml')


def smc_command(namespace, preset):
    return [executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', f'__ns:={namespace}',
            '--params-file', preset_file(preset)]


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def assert_bitwise_equal(actual, expected):
    np.testing.assert_array_equal(actual, expected)
    assert np.array_equal(np.asarray(actual, float).view(np.int64),
                          np.asarray(expected, float).view(np.int64))


class Offline:
    """The controller the node should be, run here on the states the node received."""

    def __init__(self, config, origin_ns=0):
        self.config = config
        self.reference = paper_reference()
        self.nominal = PlantParams().as_array()
        self.memory = new_state()
        self.origin_ns = origin_ns  # the stamp of the first state the node answered

    def step(self, state):
        """One control step on a JointState: [τ, s, e, q_d, v] (5, 3)."""
        x = np.array([*state.position, *state.velocity])
        out = np.zeros((5, 3))
        control((stamp_ns(state) - self.origin_ns) / 1e9, x, self.config.gene_array(),
                self.config.settings_array(), self.reference, self.nominal, self.memory, out)
        return out


def answered_stamp(command):
    """The state stamp a command says it answers (layout label `...@<stamp ns>`), or None."""
    if command.layout.dim:
        _, at, stamp = command.layout.dim[0].label.rpartition('@')
        if at and stamp.isdigit():
            return int(stamp)
    return None


def test_an_invalid_start_parameter_or_file_exits_non_zero_with_the_reason(
        processes, tmp_path):
    bad = tmp_path / 'gains.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    c4: 0.0\n')
    cases = {
        'c2': ['-p', 'c2:=0.0'],
        'law': ['-p', 'law:=bogus'],
        'c1': ['-p', 'c1:=20'],  # an integer for a double
        'torque_limit needs 3 finite values >= 0 (0: none), got [1.0, -1.0, 0.0]': [
            '-p', 'torque_limit:=[1.0, -1.0, 0.0]'],
        'c4 (b2, the ė weight) must be > 0, got 0.0': ['--params-file', str(bad)],
        str(tmp_path / 'missing.yaml'): ['--params-file', str(tmp_path / 'missing.yaml')],
    }
    started = {name: processes.start([executable('cyl_arm_smc', 'smc'), '--ros-args', *args],
                                     stdin=subprocess.DEVNULL)
               for name, args in cases.items()}
    for name, process in started.items():
        output, _ = process.communicate(timeout=START_TIMEOUT)
        assert process.returncode == 1, output
        assert 'Traceback' not in output, output
        assert 'smc: invalid' in output, output
        assert name in output[output.index('smc: invalid'):], output
        assert re.search(r'smc: invalid (parameters|arguments)', output)


def test_smc_status_says_when_a_sim_connects_and_leaves(processes, ros_context, wait_until):
    """smc/status counts the joint_states writers and command readers the smc is matched
    with (the other half of the sim's counts in sim/status), and the readers of its
    diagnostics (what a recorder waits for), again at every change."""
    namespace = '/smc_test_status'
    smc = processes.start(smc_command(namespace, 'conventional_smc'),
                          stdin=subprocess.DEVNULL)
    node = rclpy.create_node('fake_sim', namespace=namespace, context=ros_context)
    statuses = []
    node.create_subscription(DiagnosticStatus, 'smc/status', statuses.append, STATUS_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)

    def matched():
        if not statuses:
            return None
        values = {kv.key: kv.value for kv in statuses[-1].values}
        return tuple(int(values[key]) for key in (
            'joint_states_writers', 'command_readers', 'reference_readers',
            'tracking_error_readers', 'sliding_surface_readers'))

    def spin_until(expected, what):
        def spun():
            executor.spin_once(timeout_sec=0.05)
            assert smc.poll() is None, 'the smc exited'
            return matched() == expected
        assert wait_until(spun, START_TIMEOUT, interval=0.0), (
            f'smc/status says {matched()} (state writers, command, reference, error and '
            f'surface readers), not {expected}, {what}')
    try:
        spin_until((0, 0, 0, 0, 0), 'before a sim')
        states = node.create_publisher(JointState, 'joint_states', STATUS_QOS)
        commands = node.create_subscription(Float64MultiArray, 'effort_controller/commands',
                                            lambda msg: None, COMMAND_QOS)
        spin_until((1, 1, 0, 0, 0), 'once this node writes states and reads commands')
        diagnostics = [node.create_subscription(JointState, f'smc/{name}', lambda msg: None,
                                                COMMAND_QOS)
                       for name in ('reference', 'tracking_error', 'sliding_surface')]
        spin_until((1, 1, 1, 1, 1), 'once this node reads the diagnostics too')
        node.destroy_publisher(states)
        for subscription in (commands, *diagnostics):
            node.destroy_subscription(subscription)
        spin_until((0, 0, 0, 0, 0), 'after this node left')
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_state_in_another_writer_s_layout_is_read_by_joint_name(processes, ros_context,
                                                                   wait_until):
    """The smc reads the sim's own layout without rclpy's deserializer (cyl_arm_interface.wire);
    a JointState in any other layout (another joint order, a frame_id, no efforts) is read
    by name all the same, its diagnostics keep its frame_id, and one that lacks a joint is
    refused with a warning and not answered."""
    namespace = '/smc_test_foreign'
    smc = processes.start(smc_command(namespace, 'conventional_smc'),
                          stdin=subprocess.DEVNULL)
    node = rclpy.create_node('foreign_sim', namespace=namespace, context=ros_context)
    commands, references, warnings = [], [], []
    states = node.create_publisher(JointState, 'joint_states', STATE_QOS)
    node.create_subscription(Float64MultiArray, 'effort_controller/commands',
                             commands.append, COMMAND_QOS)
    node.create_subscription(JointState, 'smc/reference', references.append, LIVE_QOS)
    node.create_subscription(Log, '/rosout', lambda log: warnings.append(log.msg)
                             if log.name.endswith('smc') and log.level >= Log.WARN else None,
                             STATUS_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)

    def answers(stamp):
        return [c for c in commands if answered_stamp(c) == stamp]

    def send_until(state, arrived, what):
        """Publish `state` (again each second: the first answer can be lost while the
        smc's writer is still matching this node's reader) until `arrived()`."""
        last = -math.inf

        def spun():
            nonlocal last
            assert smc.poll() is None, 'the smc exited'
            if time.monotonic() - last > 1.0:
                states.publish(state)
                last = time.monotonic()
            executor.spin_once(timeout_sec=0.05)
            return arrived()
        assert wait_until(spun, START_TIMEOUT, interval=0.0), f'{what} did not arrive'

    def joint_state(stamp, names, position, velocity, frame_id=''):
        state = JointState(name=names, position=position, velocity=velocity)
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp, 10**9)
        state.header.frame_id = frame_id
        return state

    ordered = joint_state(1_000_000, JOINT_NAMES, [0.3, -0.2, 0.1], [1.0, 2.0, -3.0])
    reordered = joint_state(1_000_000, ['q3', 'theta1', 'q2'], [0.1, 0.3, -0.2],
                            [-3.0, 1.0, 2.0], frame_id='base_link')
    try:
        send_until(reordered, lambda: answers(1_000_000) and references,
                   'the answer to a state with its joints in another order and its diagnostics')
        # the first state answered is the reference's t = 0
        out = Offline(CONVENTIONAL, origin_ns=1_000_000).step(ordered)
        assert_bitwise_equal(answers(1_000_000)[0].data, out[TAU])
        assert references[0].header == reordered.header  # the state's stamp and frame_id
        assert list(references[0].name) == JOINT_NAMES
        assert_bitwise_equal(references[0].position, out[REFERENCE])

        lacking = joint_state(2_000_000, ['theta1', 'q3'], [0.3, 0.1], [1.0, -3.0])
        send_until(lacking, lambda: any('lacks one of' in text for text in warnings),
                   "the smc's warning about a state that lacks a joint")
        # the sim's own layout, from an rclpy publisher: the bytes cyl_arm_interface.wire reads
        in_order = joint_state(3_000_000, JOINT_NAMES, [0.3, -0.2, 0.1], [1.0, 2.0, -3.0])
        in_order.effort = [0.0, 0.0, 0.0]
        send_until(in_order, lambda: answers(3_000_000), 'the answer to the next state')
        assert not answers(2_000_000), 'a state that lacks a joint was answered'
        assert_bitwise_equal(answers(3_000_000)[0].data,
                             Offline(CONVENTIONAL, origin_ns=1_000_000).step(in_order)[TAU])
    finally:
        executor.shutdown()
        node.destroy_node()
