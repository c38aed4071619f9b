"""The `sim` node: the arm's plant over ROS 2.

Publishes `joint_states` (sensor_msgs/JointState: theta1, q2, q3; effort = the τ applied over
the last period, after the actuator's delay and limits; stamp = simulated time),
`sim/status` (diagnostic_msgs/DiagnosticStatus), `robot_description` (std_msgs/String: the
arm's URDF with the plant's masses, reliable and transient local as robot_state_publisher
offers it) and, in realtime mode, `arm_markers` (visualization_msgs/MarkerArray of the arm in
the frame `world`, `markers_rate` times per second of wall time); subscribes
`effort_controller/commands` (std_msgs/Float64MultiArray, as ros2_control's
JointGroupEffortController), serves `sim/reset` (std_srvs/Trigger), and publishes `/clock`
when `publish_clock` is true. All names are
relative: `-r __ns:=/w1` makes a worker.

Modes: `lockstep` — each command advances exactly one control period, then the next state is
published (`joint_states` is transient local with a history of 1000 states, so a controller
that starts late still receives the current state and a slow recorder loses none; a state
whose command is 0.5 s overdue is published again, the same message, to a controller that
labels its commands); `sim/status` every 0.5 s while an episode runs, and the episode's
states in one message on `sim/episode_states` when it ends;
`realtime` — a wall-clock timer advances the plant with the latest command held
(`joint_states` is reliable and volatile, as ros2_control's joint_state_broadcaster, with
a history of 0.1 s at 1 kHz). In both modes `sim/status` is published again when a reader
or writer of the sim's topics connects or leaves. Names, QoS and status keys:
cyl_arm_interface.topics. `joint_states` and the commands travel as the CDR bytes
cyl_arm_interface.wire packs and reads (rclpy's message objects cost a lockstep step more than
the rest of its work); a command in another layout is read by rclpy's deserializer.
"""

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RclpyClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from cyl_arm_interface.spin import run_node
from cyl_arm_interface.topics import ARM_MARKERS
from cyl_arm_interface.topics import COMMAND_QOS
from cyl_arm_interface.topics import COMMAND_WRITERS_KEY
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import EPISODE_KEY
from cyl_arm_interface.topics import EPISODE_STATES_QOS
from cyl_arm_interface.topics import is_stop_label
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import MATCH_CHECK_PERIOD
from cyl_arm_interface.topics import MODE_KEY
from cyl_arm_interface.topics import REASON_KEY
from cyl_arm_interface.topics import ROBOT_DESCRIPTION
from cyl_arm_interface.topics import ROBOT_DESCRIPTION_QOS
from cyl_arm_interface.topics import SIM_EPISODE_STATES
from cyl_arm_interface.topics import SIM_NODE
from cyl_arm_interface.topics import SIM_RESET
from cyl_arm_interface.topics import SIM_STATUS
from cyl_arm_interface.topics import stamp_in_label
from cyl_arm_interface.topics import STATE_QOS
from cyl_arm_interface.topics import STATE_READERS_KEY
from cyl_arm_interface.topics import STATE_WIRE
from cyl_arm_interface.topics import STATUS_KEY
from cyl_arm_interface.topics import STATUS_QOS
from cyl_arm_interface.topics import STATUS_READERS_KEY
from cyl_arm_interface.topics import STEP_KEY
from cyl_arm_interface.topics import TIME_KEY
from cyl_arm_interface.wire import unpack_float64_array
from cyl_arm_sim.arm_description import arm_urdf
from cyl_arm_sim.episode_states import EpisodeStates
from cyl_arm_sim.markers import arm_markers
from cyl_arm_sim.sim_parameters import config_from_values
from cyl_arm_sim.sim_parameters import declare_sim_parameters
from cyl_arm_sim.simulator import DIVERGED
from cyl_arm_sim.simulator import DONE
from cyl_arm_sim.simulator import Simulator


# The fastest a Python timer usually keeps; shorter control periods are caught up per tick.
MIN_TIMER_PERIOD = 1e-3
# Lockstep: a state whose command has not come after this long is published again, the same
# message. A controller's answer can be lost while its writer is still being matched with
# this node's reader (DDS lets neither side see the other's half of the match), and the loop
# would then wait for it for ever; the controller answers a repeated state with the command
# it already sent, and a late first answer is ignored by its stamp (command_callback). Not
# to a controller that does not say which state it answers (no stamp label): it could answer
# a repeat too, and its second answer would be taken for the next state's.
LOCKSTEP_RESEND_AFTER = 0.5  # s
# Lockstep: sim/status is published this often while an episode runs, so that a reader of
# the episode's end (sim/episode_states) sees it advance, or not.
LOCKSTEP_STATUS_EVERY = 0.5  # s



class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__(SIM_NODE, **kwargs)
        self.add_on_set_parameters_callback(self.validate_parameters_callback)
        self.add_post_set_parameters_callback(self.apply_parameters_callback)
        self.sim = None
        self.timer = None
        self.markers_timer = None
        self._published_at = None  # monotonic s of the last state published
        self._controller_labels = None  # whether its commands say what they answer (None: ?)
        self._last_warning = 0.0
        declare_sim_parameters(self)
        self.sim = Simulator(self._config_from_parameters())
        # Load the compiled integrator now (its first call takes about a second), not in the
        # first period: a realtime clock already running would then race to catch up.
        Simulator(self.sim.config).step([0.0, 0.0, 0.0])
        self.mode = self.get_parameter('mode').value

        self.state_publisher = None
        self.episode_states_publisher = None
        self._state_publisher_for_mode()
        self.status_publisher = self.create_publisher(DiagnosticStatus, SIM_STATUS,
                                                       STATUS_QOS)
        self._episode_states = EpisodeStates()  # lockstep: for sim/episode_states
        self._status_at = 0.0
        self._matched_in_status = None  # what the last status said of _matched()
        self.clock_publisher = None
        if self.get_parameter('publish_clock').value:
            self.clock_publisher = self.create_publisher(Clock, '/clock', 10)
        self.command_subscription = self.create_subscription(
            Float64MultiArray, COMMANDS, self.command_callback, COMMAND_QOS, raw=True)
        self.reset_service = self.create_service(Trigger, SIM_RESET, self.reset_callback)
        self.latest_command = [0.0, 0.0, 0.0]
        self.description_publisher = self.create_publisher(String, ROBOT_DESCRIPTION,
                                                           ROBOT_DESCRIPTION_QOS)
        self.description_publisher.publish(String(data=arm_urdf(self.sim.config.plant)))
        self.markers_publisher = self.create_publisher(MarkerArray, ARM_MARKERS, 1)
        # The timers run on the steady clock, as the periods they count (time.monotonic):
        # on the node's clock (system time) a step back of the wall clock would stall them.
        self._steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self.resend_timer = self.create_timer(LOCKSTEP_RESEND_AFTER / 2, self.resend_callback,
                                              clock=self._steady)
        self.match_timer = self.create_timer(MATCH_CHECK_PERIOD, self.match_callback,
                                             clock=self._steady)

        self._start_mode()
        length = (f'episode {self.get_parameter("duration").value:g} s' if self.sim.config.steps
                  else 'until stopped')
        config = self.sim.config
        self.get_logger().info(
            f'{self.mode} simulation, Δ = {config.dt:g} s, {config.substeps} RK4 substep(s), '
            f'{length}, actuation delay {config.actuation_delay} period(s), actuator limits '
            f'{list(config.actuator_limit)}')

    # -- parameters ------------------------------------------------------------------------
    def _candidate(self, changes):
        values = {name: self.get_parameter(name).value
                  for name in self._parameters if not name.startswith('qos_overrides')}
        values.update({p.name: p.value for p in changes})
        return values

    def _config_from_parameters(self):
        return config_from_values(self._candidate([]))

    def validate_parameters_callback(self, parameters):
        if self.sim is None and not self._has_all_parameters():
            return SetParametersResult(successful=True)  # still declaring
        try:
            config_from_values(self._candidate(parameters))
        except (ValueError, TypeError) as error:
            names = ', '.join(p.name for p in parameters)
            return SetParametersResult(successful=False, reason=f'{names}: {error}')
        return SetParametersResult(successful=True)

    def _has_all_parameters(self):
        return self.has_parameter('disturbance.frequency')

    def apply_parameters_callback(self, parameters):
        if self.sim is None:
            return
        plant = self.sim.config.plant
        self.sim.configure(self._config_from_parameters())
        if self.sim.config.plant != plant:
            self.description_publisher.publish(String(data=arm_urdf(self.sim.config.plant)))
        if any(p.name in ('mode', 'control_period', 'markers_rate') for p in parameters):
            self.mode = self.get_parameter('mode').value
            self._state_publisher_for_mode()
            self._start_mode()

    def _state_publisher_for_mode(self):
        """joint_states with the QoS of the mode (interface.py): a new writer on a change;
        sim/episode_states in lockstep only."""
        lockstep = self.mode == 'lockstep'
        if lockstep and self.episode_states_publisher is None:
            self.episode_states_publisher = self.create_publisher(
                Float64MultiArray, SIM_EPISODE_STATES, EPISODE_STATES_QOS)
        elif not lockstep and self.episode_states_publisher is not None:
            self.destroy_publisher(self.episode_states_publisher)
            self.episode_states_publisher = None
        qos = STATE_QOS[self.mode]
        if self.state_publisher is not None:
            if self.state_publisher.qos_profile == qos:
                return
            self.destroy_publisher(self.state_publisher)
        self.state_publisher = self.create_publisher(JointState, JOINT_STATES, qos)

    # -- stepping ----------------------------------------------------------------------------
    def _start_mode(self):
        for timer in (self.timer, self.markers_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self.timer = self.markers_timer = None
        rate = self.get_parameter('markers_rate').value
        if self.mode == 'realtime' and rate > 0.0:
            # wall time, for a viewer; never in lockstep, where it would share the loop
            self.markers_timer = self.create_timer(1.0 / rate, self.markers_callback,
                                                   clock=self._steady)
        if self.mode == 'realtime':
            self._wall_start = time.monotonic() - self.sim.t
            period = max(self.sim.config.dt, MIN_TIMER_PERIOD)
            self.timer = self.create_timer(period, self.realtime_callback, clock=self._steady)
            self.publish_state()
        elif self.get_parameter('autostart').value or self.sim.k > 0:
            self.publish_state()
        self.publish_status()

    def command_callback(self, data):
        read = read_command(data)
        if read is None:
            self._warn_throttled(f'refused a command of {len(data)} bytes that is no '
                                 'std_msgs/Float64MultiArray; the plant does not move')
            return
        command, label = read
        if len(command) != 3 or not all(math.isfinite(v) for v in command):
            self._warn_throttled(f'refused command {command}: need 3 finite efforts '
                                 f'(theta1 N·m, q2 N, q3 N); the plant does not move')
            return
        self.latest_command = command
        if self.mode != 'lockstep' or not self.sim.advancing or is_stop_label(label):
            return  # a controller's stop answers no state: held, as in realtime, never stepped
        answered = stamp_in_label(label)
        self._controller_labels = answered is not None
        if answered is not None and answered != self.sim.stamp_ns:
            return  # the answer to an older state (e.g. a late controller's first answers)
        status = self.sim.step(command)
        if status == DIVERGED:
            self._report_divergence()
            return
        self.publish_state()
        if status == DONE:
            self.publish_status()
            self.publish_episode_states()

    def realtime_callback(self):
        due = int((time.monotonic() - self._wall_start) / self.sim.config.dt)
        while self.sim.advancing and self.sim.k < due:
            if self.sim.step(self.latest_command) == DIVERGED:
                self._report_divergence()
                return
            self.publish_state()

    def markers_callback(self):
        self.markers_publisher.publish(arm_markers(self.sim.stamp_ns, self.sim.x))

    def resend_callback(self):
        """Lockstep: publish the state that waits for its command again once it is overdue,
        and the status of a running episode every LOCKSTEP_STATUS_EVERY."""
        if self.mode != 'lockstep' or not self.sim.advancing:
            return
        now = time.monotonic()
        if (self._published_at is not None and self._controller_labels is not False
                and now - self._published_at >= LOCKSTEP_RESEND_AFTER):
            self.publish_state()
        if now - self._status_at >= LOCKSTEP_STATUS_EVERY:
            self.publish_status()

    def reset_callback(self, request, response):
        self.sim.reset()
        self._wall_start = time.monotonic()
        self.publish_state()
        self.publish_status()
        response.success = True
        response.message = f'reset to the initial state, t = 0 (episode {self.sim.episode})'
        return response

    # -- publishing -------------------------------------------------------------------------
    def publish_state(self):
        stamp_ns = self.sim.stamp_ns
        x = self.sim.x.tolist()
        position, velocity, effort = x[:3], x[3:], self.sim.tau.tolist()
        self.state_publisher.publish(STATE_WIRE.pack(stamp_ns, position, velocity, effort))
        self._published_at = time.monotonic()
        if self.mode == 'lockstep' and self.sim.config.steps:  # not an endless episode
            self._episode_states.keep(stamp_ns, position, velocity, effort)
        if self.clock_publisher is not None:
            sec, nanosec = divmod(stamp_ns, 1_000_000_000)
            self.clock_publisher.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))

    def publish_episode_states(self):
        """Lockstep: the episode's states, one message (interface.py), at its end."""
        if self.mode == 'lockstep' and self._episode_states:
            self.episode_states_publisher.publish(
                self._episode_states.message(self.sim.episode))

    def match_callback(self):
        if self._matched() != self._matched_in_status:
            self.publish_status()  # a controller or recorder connected, or left

    def _matched(self):
        """The status keys of the readers and writers this node is matched with."""
        return {STATE_READERS_KEY: self.state_publisher.get_subscription_count(),
                STATUS_READERS_KEY: self.status_publisher.get_subscription_count(),
                COMMAND_WRITERS_KEY: self.command_subscription.get_publisher_count()}

    def publish_status(self):
        self._status_at = time.monotonic()
        self._matched_in_status = matched = self._matched()
        sim = self.sim
        level = {DIVERGED: DiagnosticStatus.ERROR}.get(sim.status, DiagnosticStatus.OK)
        message = sim.status
        if sim.reason:
            message = f'{sim.status}: {sim.reason} at t = {sim.t:g} s'
        values = {STATUS_KEY: sim.status, REASON_KEY: sim.reason, STEP_KEY: str(sim.k),
                  TIME_KEY: repr(sim.t), EPISODE_KEY: str(sim.episode), MODE_KEY: self.mode,
                  **{key: str(count) for key, count in matched.items()}}
        self.status_publisher.publish(DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message,
            hardware_id='cyl_arm_sim',
            values=[KeyValue(key=k, value=v) for k, v in values.items()]))

    def _report_divergence(self):
        self.get_logger().warning(
            f'episode diverged ({self.sim.reason}) at t = {self.sim.t:g} s; '
            f'waiting for a reset on {self.reset_service.srv_name}')
        self.publish_status()
        self.publish_episode_states()

    def _warn_throttled(self, text):
        now = time.monotonic()
        if now - self._last_warning >= 1.0:
            self._last_warning = now
            self.get_logger().warning(text)


def read_command(data):
    """(efforts, label of the layout's first dimension or None) of a command's CDR, or
    None if it is not a Float64MultiArray."""
    read = unpack_float64_array(data)
    if read is not None:
        return list(read[0]), read[1]
    try:  # another encoding (big endian, XCDR2, ...): rclpy's deserializer reads it
        msg = deserialize_message(data, Float64MultiArray)
    except Exception:  # rclpy raises its own types for bytes it cannot read
        return None
    return list(msg.data), (msg.layout.dim[0].label if msg.layout.dim else None)


def main(args=None):
    run_node('sim', SimNode, args)
