"""What the `smc` and `smc_managed` nodes share: the control step that answers each joint
state with a command, on the parameters and controller of cyl_arm_smc.smc_parameters.

Subscribes `joint_states` (sensor_msgs/JointState) and answers each state with one command on
`effort_controller/commands` (std_msgs/Float64MultiArray: the topic and type of ros2_control's
JointGroupEffortController, one effort per name of `joints`, in that order). It also
publishes what it is doing, stamped with the state's stamp, as JointState messages with the
joint names in `position`: `smc/reference` (q_d), `smc/tracking_error` (e = q_d − q) and
`smc/sliding_surface` (s), so that a plot shows them side by side.

A state is read by joint name: any order, extra joints ignored. The reference's time is the
stamp counted from the first state answered (cyl_arm_smc.reference_clock); a stamp that goes
back (an episode reset) starts the reference over and clears the controller's memory (the ṡ
estimate). With `state_timeout` > 0, a watchdog publishes zero effort once when no state has
come for that long, warns, and clears the memory; the next state is answered as usual.
Gains are parameters; a set of them changed in one atomic call is applied whole, between two
control steps, and an invalid value is refused with the reason, keeping the last valid gains.

The states, the commands and the diagnostics travel as the CDR bytes cyl_arm_interface.wire packs
and reads (rclpy's message objects cost a lockstep step more than the rest of its work); a
state in another layout (another joint order, a frame_id, extra joints, ...) is read by
rclpy's deserializer.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_interface.topics import command_label
from cyl_arm_interface.topics import COMMAND_READERS_KEY
from cyl_arm_interface.topics import COMMANDS
from cyl_arm_interface.topics import CONTROLLER_STATE_QOS
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import MATCH_CHECK_PERIOD
from cyl_arm_interface.topics import REFERENCE_READERS_KEY
from cyl_arm_interface.topics import SLIDING_SURFACE_READERS_KEY
from cyl_arm_interface.topics import SMC_COMMAND_QOS as COMMAND_QOS
from cyl_arm_interface.topics import SMC_REFERENCE
from cyl_arm_interface.topics import SMC_SLIDING_SURFACE
from cyl_arm_interface.topics import SMC_STATUS
from cyl_arm_interface.topics import SMC_TRACKING_ERROR
from cyl_arm_interface.topics import STATE_WRITERS_KEY
from cyl_arm_interface.topics import STATUS_QOS
from cyl_arm_interface.topics import stop_label
from cyl_arm_interface.topics import TRACKING_ERROR_READERS_KEY
from cyl_arm_interface.wire import JointStateWire
from cyl_arm_interface.wire import pack_float64_array
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ERROR
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import REFERENCE
from cyl_arm_smc.laws import SURFACE
from cyl_arm_smc.laws import TAU
from cyl_arm_smc.reference_clock import ReferenceClock
from cyl_arm_smc.smc_parameters import Controller
from cyl_arm_smc.smc_parameters import declare_smc_parameters


DIAGNOSTICS_DEPTH = 100  # recorders are slower than the loop; a writer resends only what it keeps
# The watchdog looks this many times per state_timeout: a stop comes at most a quarter of
# the timeout late.
WATCHDOG_CHECKS_PER_TIMEOUT = 4
MIN_WATCHDOG_PERIOD = 1e-3  # s


class SmcControl:
    """The controller's behaviour on a Node (mixed into SmcNode and ManagedSmcNode).

    `self.commanding` says whether states are answered; `self.controller` is None until the
    parameters have been validated (the managed node's configure).
    """

    def init_control(self):
        """Declare the parameters and their callbacks; nothing is created on the graph."""
        self.controller = None
        self.commanding = False
        self.command_publisher = None
        self.state_subscription = None
        self.watchdog_timer = None
        self._declaring = True
        self.add_on_set_parameters_callback(self.validate_parameters_callback)
        self.add_post_set_parameters_callback(self.apply_parameters_callback)
        declare_smc_parameters(self)
        self._declaring = False
        self._answered = None  # ((stamp ns, state), command) of the last state answered
        self.memory = new_state()
        self.clock = ReferenceClock()
        self._output = np.zeros((5, 3))
        self._state = np.zeros(6)
        self._last_warning = 0.0
        self._state_seen_at = None  # monotonic s of the last state received
        self._stopped = False       # the watchdog stopped since that state
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

    def build_controller(self):
        """Validate the parameters as they are and swap in their controller (ValueError)."""
        self.controller = Controller(self._values())
        self.clock = ReferenceClock(self.controller.time_origin)
        self._wires(self.controller.joints)

    def load_law(self):
        # Load the compiled law now (its first call takes about 0.4 s, several seconds on
        # busy cores), not at the first state: a lockstep sim would wait that long, and a
        # realtime one would run without torque meanwhile. Scratch memory: nothing carries.
        c = self.controller
        control(0.0, self._state, c.genes, c.settings, c.reference, c.nominal, new_state(),
                np.zeros((5, 3)))

    def _wires(self, joints):
        self.joints = joints
        self._state_wire = JointStateWire(joints)  # the sim's layout, with these names
        self._diagnostics_wire = JointStateWire(joints, fields=('position',))
        self._stop = pack_float64_array([0.0, 0.0, 0.0], stop_label(joints))

    def log_controller(self):
        self.get_logger().info(
            f'{self.controller.config.law} controller of {", ".join(self.joints)}, gains '
            + ', '.join(f'{n}={v:g}' for n, v in zip(GENE_NAMES, self.controller.config.genes)))

    # -- the graph -------------------------------------------------------------------------
    def create_control_interfaces(self):
        self.command_publisher = self.create_publisher(
            Float64MultiArray, COMMANDS, COMMAND_QOS)
        self.reference_publisher = self.create_publisher(JointState, SMC_REFERENCE,
                                                       DIAGNOSTICS_DEPTH)
        self.error_publisher = self.create_publisher(JointState, SMC_TRACKING_ERROR,
                                                     DIAGNOSTICS_DEPTH)
        self.surface_publisher = self.create_publisher(JointState, SMC_SLIDING_SURFACE,
                                                       DIAGNOSTICS_DEPTH)
        self._subscribe_states(DurabilityPolicy.TRANSIENT_LOCAL)
        self.status_publisher = self.create_publisher(DiagnosticStatus, SMC_STATUS, STATUS_QOS)
        self._matched_in_status = None
        self.match_timer = self.create_timer(MATCH_CHECK_PERIOD, self.match_callback)
        self._start_watchdog()

    def destroy_control_interfaces(self):
        for timer in (self.match_timer, self.watchdog_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self.watchdog_timer = None
        self.destroy_subscription(self.state_subscription)
        self.state_subscription = None
        for publisher in (self.command_publisher, self.reference_publisher,
                          self.error_publisher, self.surface_publisher, self.status_publisher):
            self.destroy_publisher(publisher)
        self.command_publisher = None

    def _subscribe_states(self, durability):
        """joint_states, transient local as a lockstep sim offers it, volatile as a realtime one.

        Transient local first: a lockstep sim's current state reaches a controller that
        starts after it. A realtime sim's writer (and joint_state_broadcaster's) is volatile,
        which a transient-local reader cannot match: the middleware reports it, and the
        reader is made volatile.
        """
        if self.state_subscription is not None:
            self.destroy_subscription(self.state_subscription)
        self.state_subscription = self.create_subscription(
            JointState, JOINT_STATES, self.joint_state_callback,
            CONTROLLER_STATE_QOS[durability], event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=self.state_qos_incompatible_callback), raw=True)

    def state_qos_incompatible_callback(self, _event):
        if self.state_subscription.qos_profile.durability != DurabilityPolicy.VOLATILE:
            self._subscribe_states(DurabilityPolicy.VOLATILE)

    # -- parameters ------------------------------------------------------------------------
    def _values(self, changes=()):
        values = {name: self.get_parameter(name).value for name in self._parameters}
        values.update({p.name: p.value for p in changes})
        return values

    def validate_parameters_callback(self, parameters):
        if self._declaring or self.controller is None:
            # Initial values (--params-file, -p) are checked once all are declared (the
            # managed node's: at configure).
            return SetParametersResult(successful=True)
        try:
            Controller(self._values(parameters))
        except (ValueError, TypeError, KeyError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def apply_parameters_callback(self, parameters):
        if self._declaring or self.controller is None:
            return
        # Built whole, then swapped in: the next control step sees all of it or none of it.
        self.controller = Controller(self._values())
        self._answered = None  # the new controller answers a repeated state anew
        if any(p.name == 'time_origin' for p in parameters):
            self.clock = ReferenceClock(self.controller.time_origin)
        if any(p.name == 'state_timeout' for p in parameters) and self.command_publisher:
            self._start_watchdog()

    # -- control ---------------------------------------------------------------------------
    def start_commanding(self):
        """Answer states from the next one on, which is the reference's t = 0."""
        self.clock.restart()
        self.memory = new_state()
        self._answered = None
        self._state_seen_at = None
        self._stopped = False
        self.commanding = True

    def stop_commanding(self):
        """Publish zero effort once and answer no more states."""
        self.commanding = False
        self.command_publisher.publish(self._stop)

    def joint_state_callback(self, data):
        if not self.commanding:
            return
        x = self._state
        read = self._state_wire.unpack(data)
        if read is not None:  # the sim's own layout
            stamp_ns, (x[:3], x[3:], _) = read
            frame_id = ''
        else:
            read = self._read_foreign_state(data, x)
            if read is None:
                return
            stamp_ns, frame_id = read
        if not all(math.isfinite(v) for v in x):
            self._warn_throttled(f'ignored a non-finite joint state {list(x)}')
            return
        self._state_seen_at = time.monotonic()
        self._stopped = False
        key = (stamp_ns, tuple(x))
        if self._answered is not None and self._answered[0] == key:
            # a lockstep sim resent a state whose command did not reach it: the same answer,
            # without a second step of the controller's memory
            self.command_publisher.publish(self._answered[1])
            return
        t, started = self.clock.time_of(stamp_ns)
        if started:
            self.memory = new_state()
        c = self.controller
        out = self._output
        control(t, x, c.genes, c.settings, c.reference, c.nominal, self.memory, out)
        # The layout says which state this answers (ros2_control ignores the layout); the sim
        # applies a lockstep command only to that state.
        command = pack_float64_array(out[TAU].tolist(), command_label(stamp_ns, self.joints))
        self.command_publisher.publish(command)
        self._answered = (key, command)
        if c.publish_diagnostics:
            self._publish_diagnostics(stamp_ns, frame_id, out)

    def _read_foreign_state(self, data, x):
        """(stamp ns, frame_id) of a JointState in a layout of another writer's, its
        positions and velocities put into `x` in `joints` order; None if unusable."""
        try:
            msg = deserialize_message(data, JointState)
        except Exception:  # rclpy raises its own types for bytes it cannot read
            self._warn_throttled(f'ignored {len(data)} bytes on joint_states that are no '
                                 'sensor_msgs/JointState')
            return None
        try:
            order = [msg.name.index(name) for name in self.joints]
        except ValueError:
            self._warn_throttled(f'joint_states lacks one of {self.joints} (parameter '
                                 f'joints): {list(msg.name)}')
            return None
        try:
            for i, j in enumerate(order):
                x[i] = msg.position[j]
                x[3 + i] = msg.velocity[j]
        except IndexError:
            self._warn_throttled('joint_states needs position and velocity for every joint')
            return None
        stamp = msg.header.stamp
        return stamp.sec * 1_000_000_000 + stamp.nanosec, msg.header.frame_id

    # -- the watchdog ----------------------------------------------------------------------
    def _start_watchdog(self):
        if self.watchdog_timer is not None:
            self.destroy_timer(self.watchdog_timer)
            self.watchdog_timer = None
        timeout = self.controller.state_timeout
        if timeout > 0.0:
            period = max(timeout / WATCHDOG_CHECKS_PER_TIMEOUT, MIN_WATCHDOG_PERIOD)
            # the steady clock, as the timeout counts: a step of the wall clock is no stall
            self.watchdog_timer = self.create_timer(period, self.watchdog_callback,
                                                    clock=self._steady)

    def watchdog_callback(self):
        if not self.commanding or self._state_seen_at is None or self._stopped:
            return
        silent = time.monotonic() - self._state_seen_at
        if silent < self.controller.state_timeout:
            return
        self.command_publisher.publish(self._stop)
        self._stopped = True
        self.memory = new_state()
        self.get_logger().warning(
            f'no joint state for {silent:.3f} s (state_timeout '
            f'{self.controller.state_timeout:g} s): published zero effort; the next state '
            'is answered again')

    # -- status and diagnostics ------------------------------------------------------------
    def match_callback(self):
        """smc/status when the readers or writers this node is matched with change
        (interface.py): a worker's episode runner waits for the loop's half, a recorder for
        the diagnostics' readers."""
        matched = {STATE_WRITERS_KEY: self.state_subscription.get_publisher_count(),
                   COMMAND_READERS_KEY: self.command_publisher.get_subscription_count(),
                   REFERENCE_READERS_KEY: self.reference_publisher.get_subscription_count(),
                   TRACKING_ERROR_READERS_KEY: self.error_publisher.get_subscription_count(),
                   SLIDING_SURFACE_READERS_KEY:
                       self.surface_publisher.get_subscription_count()}
        if matched == self._matched_in_status:
            return
        self._matched_in_status = matched
        self.status_publisher.publish(DiagnosticStatus(
            level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
            message=(f'matched with {matched[STATE_WRITERS_KEY]} state writer(s), '
                     f'{matched[COMMAND_READERS_KEY]} command reader(s)'),
            hardware_id='cyl_arm_smc',
            values=[KeyValue(key=key, value=str(count)) for key, count in matched.items()]))

    def _publish_diagnostics(self, stamp_ns, frame_id, out):
        """The state's stamp and frame_id, the joint names, the values as positions."""
        wire = (self._diagnostics_wire if frame_id == ''
                else JointStateWire(self.joints, fields=('position',), frame_id=frame_id))
        self.reference_publisher.publish(wire.pack(stamp_ns, out[REFERENCE].tolist()))
        self.error_publisher.publish(wire.pack(stamp_ns, out[ERROR].tolist()))
        self.surface_publisher.publish(wire.pack(stamp_ns, out[SURFACE].tolist()))

    def _warn_throttled(self, text):
        now = time.monotonic()
        if now - self._last_warning >= 1.0:
            self._last_warning = now
            self.get_logger().warning(text)
