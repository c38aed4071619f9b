"""The `smc` on an arm that is not the sim: a driver's joint_states, its clock, its stop.

A node in this test plays a ros2_control arm: its `joint_states` (reliable, volatile, as
joint_state_broadcaster's) carries a gripper joint first and the arm's three joints under
names of its own, in another order, stamped with the system clock; it applies the commands
it receives in the smc's `joints` order to the arm's model (cyl_arm_sim's Simulator with the
1khz_deploy scenario: one period of actuation delay, the actuator limits). The arm steps when
the command that answers its state has come, as a hardware loop that waits for its controller
would, so the run is the one the twin predicts however loaded this machine is. The smc runs
the gains of a deployment tuning (`make run`'s objective, small settings here) from the run's
best_gains.yaml.

Shown: the tracking ISE is the twin's (to 1e-9, as a ROS episode's; the realtime check
allows 30 % for a loop that keeps the wall clock); when the arm stops publishing, the smc
publishes zero effort once `state_timeout` has passed; the managed smc commands only between
activate and deactivate, starts its reference at activation, and publishes zero effort at
deactivation. The tuned gains file carries the scenario's actuator limits as torque_limit.
"""

import dataclasses
import json
import os
import subprocess
import threading
import time

from ament_index_python.packages import get_package_prefix
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from lifecycle_msgs.srv import GetState
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_ga.commands.realtime_check import analyse
from cyl_arm_ga.commands.realtime_check import twin_prediction
from cyl_arm_ga.workers.processes import executable
from cyl_arm_interface.topics import ARM_MARKERS
from cyl_arm_interface.topics import is_stop_label
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import SMC_REFERENCE
from cyl_arm_interface.topics import SMC_TRACKING_ERROR
from cyl_arm_interface.topics import stamp_in_label
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.simulator import SimConfig
from cyl_arm_sim.simulator import Simulator
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.presets import parameters_from_file


START_TIMEOUT = 60.0   # s: the first start of a node compiles its numba kernels
RUN_TIMEOUT = 300.0    # s: a small tuning run takes about 25 s alone
EPISODE_TIMEOUT = 120.0  # s: 2000 command round trips, a few seconds on a quiet machine
REPLY_TIMEOUT = 20.0
SMALL_TUNING = ('objective:=pareto', 'plants:=2', 'population_size:=8', 'max_generations:=4',
                'seed:=3', 'verify:=none')
SCENARIO = get_scenario('1khz_deploy')
# The arm waits for each command, so its run is the twin's episode: equal to 1e-9 as every
# ROS episode is (far inside the realtime check's 30 %).
RELATIVE_TOLERANCE = 1e-9
# The arm's joints as its driver names them, in the order of the smc's command array ...
ARM_JOINTS = ['arm_base_yaw', 'arm_lift', 'arm_reach']
# ... and as its joint_states lists them: a gripper first, the three in another order.
PUBLISHED_JOINTS = ['gripper_finger', 'arm_reach', 'arm_base_yaw', 'arm_lift']
ORDER = [PUBLISHED_JOINTS.index(name) for name in ARM_JOINTS]
STATE_TIMEOUT = 0.2  # s
BROADCASTER_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def smc_command(executable_name, namespace, params_file):
    return [os.path.join(get_package_prefix('cyl_arm_smc'), 'lib', 'cyl_arm_smc',
                         executable_name), '--ros-args', '-r', f'__ns:={namespace}',
            '--params-file', str(params_file), '-p', f'joints:={ARM_JOINTS}',
            '-p', f'state_timeout:={STATE_TIMEOUT}']


@pytest.fixture(scope='module')
def tuned_gains(tmp_path_factory):
    """best_gains.yaml of a small deployment tuning run."""
    output = tmp_path_factory.mktemp('real_arm') / 'run'
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args',
               '-p', f'output_dir:={output}']
    for parameter in SMALL_TUNING:
        command += ['-p', parameter]
    completed = subprocess.run(command, capture_output=True, text=True, timeout=RUN_TIMEOUT,
                               stdin=subprocess.DEVNULL)
    assert completed.returncode == 0, completed.stdout + completed.stderr
    return output / 'best_gains.yaml'


def sim_config(scenario):
    return SimConfig(plant=scenario.plant_params(), period_ns=scenario.period_ns,
                     substeps=scenario.substeps, steps=scenario.steps,
                     initial_state=scenario.initial_state,
                     disturbances=scenario.disturbance_array(),
                     actuation_delay=scenario.actuation_delay,
                     actuator_limit=scenario.actuator_limit)


class Arm:
    """The arm's driver: publishes its state, steps its model on the command that follows.

    After start(), state k is published with stamp `origin_ns + k·Δ` (system clock); the
    command that answers it (its layout label names the stamp, as the lockstep sim reads it)
    is applied (in ARM_JOINTS order), the model advances one period, and state k + 1 is
    published, until the episode's last state. `commands` holds every
    command received with the monotonic time it arrived.
    """

    def __init__(self, context, namespace, spin_in_thread):
        self.node = rclpy.create_node('arm_driver', namespace=namespace, context=context)
        self.state_publisher = self.node.create_publisher(JointState, 'joint_states',
                                                          BROADCASTER_QOS)
        self.command_subscription = self.node.create_subscription(
            Float64MultiArray, 'effort_controller/commands', self.command_callback,
            BROADCASTER_QOS)
        self.commands = []       # (monotonic s, data, layout label)
        self.stamps, self.positions = [], []  # of the states published this episode
        self.last_state_at = None  # monotonic s of the last state published
        self.done = threading.Event()
        self.sim = None
        self._lock = threading.Lock()
        self.spun = spin_in_thread(self.node)

    def close(self):
        self.spun.close()

    def connected(self):
        """This node's state writer sees the smc's reader, its command reader the writer."""
        return (self.state_publisher.get_subscription_count() >= 1
                and self.command_subscription.get_publisher_count() >= 1)

    def start(self, scenario):
        with self._lock:
            self.sim = Simulator(sim_config(scenario))
            self.origin_ns = time.time_ns()
            self.stamps, self.positions = [], []
            self.done.clear()
            self._publish()

    def publish_extra_state(self, stamp_ns):
        """One state at the model's current position, outside an episode."""
        with self._lock:
            self._publish_at(stamp_ns, self.sim.x)

    def _publish(self):
        stamp_ns = self.origin_ns + self.sim.stamp_ns
        self.stamps.append(self.sim.stamp_ns)
        self.positions.append(self.sim.x[:3].copy())
        self._publish_at(stamp_ns, self.sim.x)

    def _publish_at(self, stamp_ns, x):
        position, velocity = [0.0] * 4, [0.0] * 4
        for i, j in enumerate(ORDER):
            position[j], velocity[j] = float(x[i]), float(x[3 + i])
        position[0] = 0.02  # the gripper, which the smc must ignore
        state = JointState(name=PUBLISHED_JOINTS, position=position, velocity=velocity,
                           effort=[0.0] * 4)
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        self.state_publisher.publish(state)
        self.last_state_at = time.monotonic()

    def command_callback(self, msg):
        label = msg.layout.dim[0].label if msg.layout.dim else ''
        with self._lock:
            self.commands.append((time.monotonic(), list(msg.data), label))
            if self.sim is None or self.done.is_set():
                return
            if stamp_in_label(label) != self.origin_ns + self.sim.stamp_ns:
                # not the answer to this state: the watchdog's zero command, which a starved
                # machine can let fire before the state arrives; recorded, not stepped on
                return
            status = self.sim.step(list(msg.data))  # ARM_JOINTS order, as the smc's joints
            if status != 'diverged':
                self._publish()
            if not self.sim.advancing:
                self.done.set()  # the episode's end (or a divergence): the arm falls silent


def ise_ratio(arm, gains_file, scenario):
    assert arm.sim.status == 'done', f'the arm episode ended {arm.sim.status}: {arm.sim.reason}'
    ise, missing, _ = analyse(arm.stamps, arm.positions, scenario, window=scenario.duration)
    config = config_from_parameters(parameters_from_file(str(gains_file)))
    twin_ise = twin_prediction(scenario, config)
    assert missing == 0 and twin_ise
    return ise, twin_ise


def zeros_after(arm, at):
    """The zero-effort commands that came after monotonic time `at`."""
    return [(t, data, label) for t, data, label in list(arm.commands)
            if t > at and data == [0.0, 0.0, 0.0]]


def wait_for(predicate, timeout, what, process):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert process.poll() is None, f'the smc exited while waiting for {what}'
        assert time.monotonic() < deadline, f'{what} did not arrive within {timeout} s'
        time.sleep(0.01)


def test_the_gains_file_carries_the_scenario_s_limits(tuned_gains):
    config = config_from_parameters(parameters_from_file(str(tuned_gains)))
    assert config.torque_limit == SCENARIO.actuator_limit


def test_the_smc_tracks_an_arm_of_other_names_and_clock_then_stops_it(
        tuned_gains, processes, ros_context, spin_in_thread):
    namespace = '/real_arm'
    smc = processes.start(smc_command('smc', namespace, tuned_gains), stdin=subprocess.DEVNULL)
    arm = Arm(ros_context, namespace, spin_in_thread)
    try:
        wait_for(arm.connected, START_TIMEOUT, 'the smc (its state reader, command writer)',
                 smc)
        arm.start(SCENARIO)
        assert arm.done.wait(EPISODE_TIMEOUT), (
            f'the episode did not end: {len(arm.stamps)} of {SCENARIO.steps} states answered')
        ise, twin_ise = ise_ratio(arm, tuned_gains, SCENARIO)
        print(f'real-arm ISE {ise!r}, twin {twin_ise!r}, ratio {ise / twin_ise!r}')
        assert abs(ise / twin_ise - 1.0) <= RELATIVE_TOLERANCE, (ise, twin_ise)

        # The arm is silent now: zero effort within the timeout (and a watchdog check).
        silent_from = arm.last_state_at
        wait_for(lambda: zeros_after(arm, silent_from), REPLY_TIMEOUT,
                 'zero effort after the arm fell silent', smc)
        (stopped_at, _, label), *_ = zeros_after(arm, silent_from)
        print(f'zero effort {stopped_at - silent_from:.3f} s after the last state '
              f'(state_timeout {STATE_TIMEOUT} s)')
        assert is_stop_label(label)
    finally:
        arm.close()


class Lifecycle:
    """The lifecycle services of the managed smc, called from this test."""

    def __init__(self, context, namespace):
        self.node = rclpy.create_node('lifecycle_caller', namespace=namespace, context=context)
        self.change = self.node.create_client(ChangeState, 'smc/change_state')
        self.get = self.node.create_client(GetState, 'smc/get_state')
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def ready(self):
        return self.change.service_is_ready() and self.get.service_is_ready()

    def _call(self, client, request):
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=REPLY_TIMEOUT)
        assert future.done(), f'no reply from {client.srv_name}'
        return future.result()

    def state(self):
        return self._call(self.get, GetState.Request()).current_state.label

    def transition(self, transition_id):
        return self._call(self.change, ChangeState.Request(
            transition=Transition(id=transition_id))).success

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def test_the_managed_smc_commands_between_activate_and_deactivate(
        tuned_gains, processes, ros_context, spin_in_thread):
    namespace = '/real_arm_managed'
    smc = processes.start(smc_command('smc_managed', namespace, tuned_gains),
                          stdin=subprocess.DEVNULL)
    lifecycle = Lifecycle(ros_context, namespace)
    arm = Arm(ros_context, namespace, spin_in_thread)
    try:
        wait_for(lifecycle.ready, START_TIMEOUT, 'the lifecycle services of smc_managed', smc)
        assert lifecycle.state() == 'unconfigured'
        assert lifecycle.transition(Transition.TRANSITION_CONFIGURE)
        assert lifecycle.state() == 'inactive'
        wait_for(arm.connected, START_TIMEOUT, 'the configured smc (its reader and writer)',
                 smc)
        # inactive: a state is not answered (an answer would come before activation's)
        arm.sim = Simulator(sim_config(SCENARIO))
        arm.done.set()  # this state is no episode's
        arm.publish_extra_state(time.time_ns())
        assert lifecycle.transition(Transition.TRANSITION_ACTIVATE)
        assert lifecycle.state() == 'active'
        arm.start(dataclasses.replace(SCENARIO, duration=0.5))
        assert arm.done.wait(EPISODE_TIMEOUT), (
            f'the episode did not end: {len(arm.stamps)} states answered')
        # the first answer is the episode's first state's: the inactive one went unanswered
        answers = [label for _, _, label in arm.commands if not is_stop_label(label)]
        assert answers[0] == f"{','.join(ARM_JOINTS)}@{arm.origin_ns}", answers[:2]
        short = dataclasses.replace(SCENARIO, duration=0.5)
        ise, twin_ise = ise_ratio(arm, tuned_gains, short)
        print(f'managed smc: real-arm ISE {ise!r}, twin {twin_ise!r}')
        assert abs(ise / twin_ise - 1.0) <= RELATIVE_TOLERANCE, (ise, twin_ise)

        # the watchdog's stop once the arm is silent, then the deactivation's own
        silent_from = arm.last_state_at
        wait_for(lambda: zeros_after(arm, silent_from), REPLY_TIMEOUT,
                 'zero effort after the arm fell silent', smc)
        before = time.monotonic()
        assert lifecycle.transition(Transition.TRANSITION_DEACTIVATE)
        assert lifecycle.state() == 'inactive'
        wait_for(lambda: zeros_after(arm, before), REPLY_TIMEOUT,
                 'zero effort at deactivation', smc)
        assert lifecycle.transition(Transition.TRANSITION_CLEANUP)
        assert lifecycle.state() == 'unconfigured'
    finally:
        arm.close()
        lifecycle.close()


def test_the_foxglove_layout_shows_topics_the_sim_and_the_smc_publish():
    """docs/tutorials/foxglove-layout.json: its 3D panel draws arm_markers, its plots read
    fields of joint_states and the smc's diagnostics (message paths `/topic.field[i]`)."""
    path = os.path.join(os.path.dirname(__file__), '..', 'docs', 'tutorials',
                        'foxglove-layout.json')
    with open(path) as stream:
        layout = json.load(stream)
    published = {f'/{name}' for name in (ARM_MARKERS, JOINT_STATES, SMC_REFERENCE,
                                          SMC_TRACKING_ERROR)}
    panels = layout['configById']
    assert set(panels['3D!arm']['topics']) == {f'/{ARM_MARKERS}'}
    plotted = {p['value'].split('.')[0] for panel in panels.values()
               for p in panel.get('paths', [])}
    assert plotted <= published and len(plotted) == 3
    fields = {p['value'].split('.', 1)[1].split('[')[0] for panel in panels.values()
              for p in panel.get('paths', [])}
    assert fields <= {'position', 'effort'}

    def panel_ids(node):
        return [node] if isinstance(node, str) else [
            *panel_ids(node['first']), *panel_ids(node['second'])]
    assert sorted(panel_ids(layout['layout'])) == sorted(panels)
