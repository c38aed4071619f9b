"""The `smc` node's parameters for a real arm, against the real node over DDS: `joints` read
by name from a JointState with other names, an extra joint and system-clock stamps; the
reference's t = 0 at the first state; the watchdog's zero effort after `state_timeout`; the
ranges `ros2 param describe` shows and rclpy enforces; `smc_managed`'s configure, which
validates."""

import math
import os
import subprocess
import time

from ament_index_python.packages import get_package_prefix
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from lifecycle_msgs.srv import GetState
import numpy as np
import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_interface.topics import stop_label
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import TAU
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import paper_reference


START_TIMEOUT = 60.0
REPLY_TIMEOUT = 20.0
ARM_JOINTS = ['base_yaw', 'lift', 'reach']  # the command's order
# joint_state_broadcaster's QoS: reliable, volatile
BROADCASTER_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LOG_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
SYSTEM_CLOCK_NS = 1_766_300_000_000_000_000
STATE_TIMEOUT = 0.3  # s


def smc_command(namespace, *parameters, executable='smc'):
    args = [os.path.join(get_package_prefix('cyl_arm_smc'), 'lib', 'cyl_arm_smc', executable),
            '--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        args += ['-p', parameter]
    return args


def arm_state(stamp_ns, positions, velocities):
    """A driver's JointState: a gripper first, the arm's joints in another order."""
    state = JointState(name=['gripper', 'reach', 'base_yaw', 'lift'],
                       position=[0.04, positions[2], positions[0], positions[1]],
                       velocity=[0.0, velocities[2], velocities[0], velocities[1]],
                       effort=[0.0] * 4)
    state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    return state


class Arm:
    """A node in the test: joint states out, the smc's commands and warnings in."""

    def __init__(self, context, namespace):
        self.node = rclpy.create_node('arm', namespace=namespace, context=context)
        self.commands, self.warnings = [], []
        self.states = self.node.create_publisher(JointState, 'joint_states', BROADCASTER_QOS)
        self.subscription = self.node.create_subscription(
            Float64MultiArray, 'effort_controller/commands', self.commands.append,
            BROADCASTER_QOS)
        self.node.create_subscription(
            Log, '/rosout', lambda log: self.warnings.append(log.msg)
            if log.name.endswith('smc') and log.level >= Log.WARN else None, LOG_QOS)
        self.parameters = AsyncParameterClient(self.node, 'smc')
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout, what, process):
        def spun():
            assert process.poll() is None, 'the smc exited'
            self.executor.spin_once(timeout_sec=0.02)
            return predicate()
        value = _poll(spun, timeout)
        assert value, f'{what} did not arrive'
        return value

    def answer(self, stamp):
        """The smc's command that says it answers the state stamped `stamp` (or None)."""
        wanted = f"{','.join(ARM_JOINTS)}@{stamp}"
        return next((c for c in self.commands if label(c) == wanted), None)

    def send_until_answered(self, state, process):
        """Publish `state` until its answer comes (the first can be lost while the writers
        are still matching); the answer."""
        stamp = state.header.stamp.sec * 10**9 + state.header.stamp.nanosec
        return self.spin_until(lambda: self.answer(stamp) or self.states.publish(state),
                               REPLY_TIMEOUT, f'the answer to the state stamped {stamp}',
                               process)

    def call(self, future, process):
        self.spin_until(future.done, REPLY_TIMEOUT, 'the reply of the smc', process)
        return future.result()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def _poll(predicate, timeout):
    """`predicate()` until it is true or `timeout` s pass (it paces itself: spin_once)."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value


def label(command):
    return command.layout.dim[0].label if command.layout.dim else None


@pytest.fixture
def arm(processes, ros_context):
    namespace = '/smc_test_arm'
    smc = processes.start(smc_command(namespace, f'joints:={ARM_JOINTS}',
                                      f'state_timeout:={STATE_TIMEOUT}'),
                          stdin=subprocess.DEVNULL)
    arm = Arm(ros_context, namespace)
    arm.spin_until(lambda: arm.subscription.get_publisher_count() >= 1
                   and arm.states.get_subscription_count() >= 1
                   and arm.parameters.services_are_ready(), START_TIMEOUT,
                   'the smc (its command writer, state reader and parameter services)', smc)
    yield arm, smc
    arm.close()


def test_an_arm_s_states_are_answered_by_joint_name_from_t_zero(arm):
    arm, smc = arm
    conventional = load_preset('conventional_smc')
    positions, velocities = [0.3, -0.2, 0.1], [1.0, 2.0, -3.0]
    stamps = [SYSTEM_CLOCK_NS + k * 1_000_000 for k in range(3)]
    answers = [arm.send_until_answered(arm_state(stamp, positions, velocities), smc)
               for stamp in stamps]
    memory = new_state()
    for k in range(len(stamps)):
        out = np.zeros((5, 3))
        control(k * 1e-3, np.array(positions + velocities), conventional.gene_array(),
                conventional.settings_array(), paper_reference(), PlantParams().as_array(),
                memory, out)
        np.testing.assert_array_equal(answers[k].data, out[TAU])


def test_the_watchdog_publishes_zero_effort_once_and_resumes(arm):
    arm, smc = arm
    arm.send_until_answered(arm_state(SYSTEM_CLOCK_NS, [0.0] * 3, [0.0] * 3), smc)

    def stops():
        return [c for c in arm.commands if label(c) == stop_label(ARM_JOINTS)]
    arm.spin_until(lambda: stops(), REPLY_TIMEOUT, 'the zero effort after state_timeout', smc)
    assert list(stops()[0].data) == [0.0, 0.0, 0.0]
    arm.spin_until(lambda: any('no joint state for' in w for w in arm.warnings),
                   REPLY_TIMEOUT, "the smc's warning about the stale state", smc)
    # the next state is answered again; the smc's commands come in the order it sent them,
    # so a second stop of the same silence would have come before that answer
    arm.send_until_answered(arm_state(SYSTEM_CLOCK_NS + 5 * 10**9, [0.0] * 3, [0.0] * 3), smc)
    assert len(stops()) == 1
    arm.spin_until(lambda: len(stops()) == 2, REPLY_TIMEOUT,
                   'the zero effort after the next silence', smc)


def test_describe_shows_the_ranges_rclpy_enforces(arm):
    arm, smc = arm
    names = ['c1', 'c2', 'lambda3', 'boundary_layer', 'state_timeout']
    described = arm.call(arm.parameters.describe_parameters(names), smc).descriptors
    ranges = {d.name: (d.floating_point_range[0].from_value,
                       d.floating_point_range[0].to_value) for d in described}
    assert ranges == {'c1': (0.0, 1e6), 'c2': (0.0, 1e6), 'lambda3': (0.0, 1e6),
                      'boundary_layer': (0.0, 1e6), 'state_timeout': (0.0, 3600.0)}
    (joints,) = arm.call(arm.parameters.describe_parameters(['joints']), smc).descriptors
    assert joints.read_only
    for name, value in (('c1', -1.0), ('lambda2', 2e6), ('state_timeout', -0.5),
                        ('c3', math.nan)):
        (result,) = arm.call(arm.parameters.set_parameters([Parameter(name, value=value)]),
                             smc).results
        assert result.successful is False
        assert result.reason.startswith(f'Parameter {name} out of range'), result.reason
    (result,) = arm.call(arm.parameters.set_parameters(
        [Parameter('joints', value=['a', 'b', 'c'])]), smc).results
    assert result.successful is False and 'read-only' in result.reason
    values = arm.call(arm.parameters.get_parameters(['c1', 'state_timeout', 'joints']),
                      smc).values
    assert (values[0].double_value, values[1].double_value, list(values[2].string_array_value)
            ) == (20.0, STATE_TIMEOUT, ARM_JOINTS)


def test_invalid_joints_exit_with_the_reason(processes):
    process = processes.start(smc_command('/smc_test_bad_joints', 'joints:=[a, b, a]'),
                              stdin=subprocess.DEVNULL)
    output, _ = process.communicate(timeout=START_TIMEOUT)
    assert process.returncode == 1, output
    assert 'smc: invalid parameters: joints needs 3 distinct joint names' in output, output


def test_the_managed_smc_configures_only_with_valid_parameters(processes, ros_context):
    """configure validates: refused with the reason logged (the node stays unconfigured),
    then accepted once the parameter is set right."""
    namespace = '/smc_test_managed'
    smc = processes.start(smc_command(namespace, 'c2:=0.0', executable='smc_managed'),
                          stdin=subprocess.DEVNULL)
    arm = Arm(ros_context, namespace)
    change = arm.node.create_client(ChangeState, 'smc/change_state')
    get = arm.node.create_client(GetState, 'smc/get_state')
    try:
        arm.spin_until(lambda: change.service_is_ready() and get.service_is_ready()
                       and arm.parameters.services_are_ready(), START_TIMEOUT,
                       'the lifecycle and parameter services of smc_managed', smc)

        def state():
            return arm.call(get.call_async(GetState.Request()), smc).current_state.label

        def configure():
            return arm.call(change.call_async(ChangeState.Request(
                transition=Transition(id=Transition.TRANSITION_CONFIGURE))), smc).success
        assert state() == 'unconfigured'
        assert configure() is False
        assert state() == 'unconfigured'
        arm.spin_until(lambda: any('configure failed: invalid parameters: c2 (b1, the ė '
                                   'weight) must be > 0' in w for w in arm.warnings),
                       REPLY_TIMEOUT, "the smc's reason for refusing configure", smc)
        (result,) = arm.call(arm.parameters.set_parameters([Parameter('c2', value=1.0)]),
                             smc).results
        assert result.successful
        assert configure() is True
        assert state() == 'inactive'
    finally:
        arm.close()
