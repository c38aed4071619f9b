"""The `smc` node: a sliding-mode controller over ROS 2.

Subscribes `joint_states` (sensor_msgs/JointState) and answers each state with one command on
`effort_controller/commands` (std_msgs/Float64MultiArray: the topic and type of ros2_control's
JointGroupEffortController, so the node drives a real ros2_control robot unchanged). It also
publishes what it is doing, stamped with the state's stamp, as JointState messages with the
joint names in `position`: `smc/reference` (q_d), `smc/tracking_error` (e = q_d − q) and
`smc/sliding_surface` (s), so that a plot shows them side by side.

Time is the JointState stamp (simulated time), so the node works in lockstep and in realtime;
a stamp that goes back (an episode reset) clears the controller's memory (the ṡ estimate).
Gains are parameters; a set of them changed in one atomic call is applied whole, between two
control steps, and an invalid value is refused with the reason, keeping the last valid gains.

The states, the commands and the diagnostics travel as the CDR bytes cyl_arm_sim.wire packs
and reads (rclpy's message objects cost a lockstep step more than the rest of its work); a
state in another layout (another joint order, a frame_id, ...) is read by rclpy's
deserializer.
"""

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from cyl_arm_sim.interface import command_label
from cyl_arm_sim.interface import COMMAND_READERS_KEY
from cyl_arm_sim.interface import COMMANDS
from cyl_arm_sim.interface import CONTROLLER_STATE_QOS
from cyl_arm_sim.interface import DIAGNOSTICS_WIRE
from cyl_arm_sim.interface import JOINT_NAMES
from cyl_arm_sim.interface import JOINT_STATES
from cyl_arm_sim.interface import MATCH_CHECK_PERIOD
from cyl_arm_sim.interface import REFERENCE_READERS_KEY
from cyl_arm_sim.interface import SLIDING_SURFACE_READERS_KEY
from cyl_arm_sim.interface import SMC_COMMAND_QOS as COMMAND_QOS
from cyl_arm_sim.interface import SMC_NODE
from cyl_arm_sim.interface import SMC_REFERENCE
from cyl_arm_sim.interface import SMC_SLIDING_SURFACE
from cyl_arm_sim.interface import SMC_STATUS
from cyl_arm_sim.interface import SMC_TRACKING_ERROR
from cyl_arm_sim.interface import STATE_WIRE
from cyl_arm_sim.interface import STATE_WRITERS_KEY
from cyl_arm_sim.interface import STATUS_QOS
from cyl_arm_sim.interface import TRACKING_ERROR_READERS_KEY
from cyl_arm_sim.model import MODELS
from cyl_arm_sim.model import PlantParams
from cyl_arm_sim.spin import run_node
from cyl_arm_sim.wire import JointStateWire
from cyl_arm_sim.wire import pack_float64_array
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import ERROR
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.laws import REFERENCE
from cyl_arm_smc.laws import SURFACE
from cyl_arm_smc.laws import TAU
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.reference import reference_table
from cyl_arm_smc.reference import Sine
from cyl_arm_smc.reference import sine_parameters
from cyl_arm_smc.reference import sines_of_parameters


DEFAULT_GENES = (20.0, 1.0, 20.0, 1.0, 20.0, 1.0, 50.0, 50.0, 50.0)  # conventional_smc
DIAGNOSTICS_DEPTH = 100  # recorders are slower than the loop; a writer resends only what it keeps
NOMINAL = ('m1', 'm2', 'm3', 'I1', 'g')


class Controller:
    """Everything one control step needs, built and validated from parameter values."""

    def __init__(self, values):
        self.config = config_from_parameters(values)
        self.reference = reference_table(sines_of_parameters(values))
        model = values['nominal.model']
        if model not in MODELS:
            raise ValueError(f'nominal.model must be one of {MODELS}, got {model!r}')
        nominal = PlantParams(*(float(values[f'nominal.{name}']) for name in NOMINAL),
                              model=model)
        self.nominal = nominal.as_array()
        self.publish_diagnostics = bool(values['publish_diagnostics'])
        self.genes = self.config.gene_array()
        self.settings = self.config.settings_array()


class SmcNode(Node):
    def __init__(self, **kwargs):
        super().__init__(SMC_NODE, **kwargs)
        self.controller = None
        self._declaring = True
        self.add_on_set_parameters_callback(self.validate_parameters_callback)
        self.add_post_set_parameters_callback(self.apply_parameters_callback)
        self._declare_parameters()
        self._declaring = False
        self.controller = Controller(self._values())
        self._answered = None  # ((stamp ns, state), command) of the last state answered
        self.memory = new_state()
        self._output = np.zeros((5, 3))
        self._state = np.zeros(6)
        # Load the compiled law now (its first call takes about 0.4 s, several seconds on
        # busy cores), not at the first state: a lockstep sim would wait that long, and a
        # realtime one would run without torque meanwhile. Scratch memory: nothing carries.
        c = self.controller
        control(0.0, self._state, c.genes, c.settings, c.reference, c.nominal, new_state(),
                np.zeros((5, 3)))
        self._last_warning = 0.0

        self.command_publisher = self.create_publisher(
            Float64MultiArray, COMMANDS, COMMAND_QOS)
        self.reference_publisher = self.create_publisher(JointState, SMC_REFERENCE,
                                                       DIAGNOSTICS_DEPTH)
        self.error_publisher = self.create_publisher(JointState, SMC_TRACKING_ERROR,
                                                       DIAGNOSTICS_DEPTH)
        self.surface_publisher = self.create_publisher(JointState, SMC_SLIDING_SURFACE,
                                                       DIAGNOSTICS_DEPTH)
        self.state_subscription = None
        self._subscribe_states(DurabilityPolicy.TRANSIENT_LOCAL)
        self.status_publisher = self.create_publisher(DiagnosticStatus, SMC_STATUS, STATUS_QOS)
        self._matched_in_status = None
        self.match_timer = self.create_timer(MATCH_CHECK_PERIOD, self.match_callback)
        self.get_logger().info(f'{self.controller.config.law} controller, gains '
                               + ', '.join(f'{n}={v:g}' for n, v in
                                           zip(GENE_NAMES, self.controller.config.genes)))

    # -- parameters ------------------------------------------------------------------------
    def _declare_parameters(self):
        declare = self.declare_parameter
        for name, value in zip(GENE_NAMES, DEFAULT_GENES):
            joint = (GENE_NAMES.index(name) // 2 + 1) if name.startswith('c') else int(name[-1])
            role = ('λ, switching gain' if name.startswith('lambda')
                    else ('a, weight of e' if int(name[1]) % 2 else 'b, weight of ė (> 0)'))
            declare(name, value, ParameterDescriptor(
                description=f'Joint {joint} {role}'))
        declare('law', 'smc', ParameterDescriptor(
            description="'smc' (sign, or sat with boundary_layer > 0) or 'fuzzy_smc'"))
        declare('boundary_layer', 0.0, ParameterDescriptor(
            description='Boundary layer φ of smc (0: sign)'))
        declare('fuzzy.phi_s', 0.05, ParameterDescriptor(description='Fuzzy-SMC scale of s'))
        declare('fuzzy.phi_r', 500.0, ParameterDescriptor(description='Fuzzy-SMC scale of ṡ'))
        declare('torque_limit', [0.0, 0.0, 0.0], ParameterDescriptor(
            description='Per-joint |τ| limit [N·m, N, N]; 0 = none'))
        for name, values in sine_parameters([Sine()] * 3).items():
            declare(name, values, ParameterDescriptor(
                description=f"Sine reference {name.removeprefix('reference.')} per joint "
                            '(q_d = A sin(2πft + φ) + offset)'))
        nominal = PlantParams()
        for name in NOMINAL:
            declare(f'nominal.{name}', getattr(nominal, name), ParameterDescriptor(
                description=f'Controller nominal model {name}'))
        declare('nominal.model', nominal.model, ParameterDescriptor(
            description="Controller nominal model: 'lagrange' (SPEC 1.1) or 'paper' (the "
            "printed matrices, SPEC 1.2; the plant's when the sim runs model 'paper')"))
        declare('publish_diagnostics', True, ParameterDescriptor(
            description='Publish smc/reference, smc/tracking_error, smc/sliding_surface'))

    def _values(self, changes=()):
        values = {name: self.get_parameter(name).value for name in self._parameters}
        values.update({p.name: p.value for p in changes})
        return values

    def validate_parameters_callback(self, parameters):
        if self._declaring:
            # Initial values (--params-file, -p) are checked once all are declared.
            return SetParametersResult(successful=True)
        try:
            Controller(self._values(parameters))
        except (ValueError, TypeError, KeyError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def apply_parameters_callback(self, parameters):
        if self._declaring:
            return
        # Built whole, then swapped in: the next control step sees all of it or none of it.
        self.controller = Controller(self._values())
        self._answered = None  # the new controller answers a repeated state anew

    # -- control -------------------------------------------------------------------------------
    def _subscribe_states(self, durability):
        """joint_states, transient local as a lockstep sim offers it, volatile as a realtime one.

        Transient local first: a lockstep sim's current state reaches a controller that
        starts after it. A realtime sim's writer is volatile, which a transient-local reader
        cannot match: the middleware reports it, and the reader is made volatile.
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

    def joint_state_callback(self, data):
        x = self._state
        read = STATE_WIRE.unpack(data)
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
        key = (stamp_ns, tuple(x))
        if self._answered is not None and self._answered[0] == key:
            # a lockstep sim resent a state whose command did not reach it: the same answer,
            # without a second step of the controller's memory
            self.command_publisher.publish(self._answered[1])
            return
        t = stamp_ns / 1e9
        c = self.controller
        out = self._output
        control(t, x, c.genes, c.settings, c.reference, c.nominal, self.memory, out)
        # The layout says which state this answers (ros2_control ignores the layout); the sim
        # applies a lockstep command only to that state.
        command = pack_float64_array(out[TAU].tolist(), command_label(stamp_ns))
        self.command_publisher.publish(command)
        self._answered = (key, command)
        if c.publish_diagnostics:
            self._publish_diagnostics(stamp_ns, frame_id, out)

    def _read_foreign_state(self, data, x):
        """(stamp ns, frame_id) of a JointState in a layout of another writer's, its
        positions and velocities put into `x` in JOINT_NAMES order; None if unusable."""
        try:
            msg = deserialize_message(data, JointState)
        except Exception:  # rclpy raises its own types for bytes it cannot read
            self._warn_throttled(f'ignored {len(data)} bytes on joint_states that are no '
                                 'sensor_msgs/JointState')
            return None
        try:
            order = [msg.name.index(name) for name in JOINT_NAMES]
        except ValueError:
            self._warn_throttled(f'joint_states lacks one of {JOINT_NAMES}: {msg.name}')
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
        wire = (DIAGNOSTICS_WIRE if frame_id == ''
                else JointStateWire(JOINT_NAMES, fields=('position',), frame_id=frame_id))
        self.reference_publisher.publish(wire.pack(stamp_ns, out[REFERENCE].tolist()))
        self.error_publisher.publish(wire.pack(stamp_ns, out[ERROR].tolist()))
        self.surface_publisher.publish(wire.pack(stamp_ns, out[SURFACE].tolist()))

    def _warn_throttled(self, text):
        now = time.monotonic()
        if now - self._last_warning >= 1.0:
            self._last_warning = now
            self.get_logger().warning(text)


def params_files_hint():
    files = [sys.argv[i + 1] for i, arg in enumerate(sys.argv[:-1]) if arg == '--params-file']
    return f" (from {', '.join(files)})" if files else ''


def main(args=None):
    run_node('smc', SmcNode, args, hint=params_files_hint())
