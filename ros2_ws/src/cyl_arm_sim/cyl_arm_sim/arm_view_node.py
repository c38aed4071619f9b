"""The `arm_view` node: the arm's `arm_markers` drawn from any `joint_states`.

The sim draws the arm itself in realtime mode. `arm_view` draws it from whatever publishes
`joint_states`: `ros2 bag play` of a recorded episode, or a real arm (its three joints named
by the `joints` parameter, read by name, other joints ignored). It publishes the newest
state's MarkerArray (cyl_arm_sim.markers) `markers_rate` times per second of wall time, and
nothing while no state has come.

    ros2 run cyl_arm_sim arm_view --ros-args -r joint_states:=/cyl_arm_realtime_check/joint_states
    ros2 bag play <realtime_check output>/bag
"""

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from cyl_arm_interface.spin import run_node
from cyl_arm_interface.topics import ARM_MARKERS
from cyl_arm_interface.topics import JOINT_NAMES
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_sim.markers import arm_markers


# Reliable and volatile: matches the sim in both modes, joint_state_broadcaster and a bag
# player; depth 1, as only the newest state is drawn.
STATE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


class ArmViewNode(Node):
    def __init__(self, **kwargs):
        super().__init__('arm_view', **kwargs)
        self.declare_parameter('joints', list(JOINT_NAMES), ParameterDescriptor(
            description='The names of the base, vertical and radial joints in joint_states',
            read_only=True))
        self.declare_parameter('markers_rate', 30.0, ParameterDescriptor(
            description='arm_markers per second of wall time', read_only=True,
            floating_point_range=[FloatingPointRange(from_value=1.0, to_value=1000.0)]))
        self.joints = list(self.get_parameter('joints').value)
        if len(self.joints) != 3 or len(set(self.joints)) != 3:
            raise ValueError(f'joints needs 3 distinct joint names, got {self.joints}')
        self.latest = None  # (stamp ns, q) of the newest state
        self.markers_publisher = self.create_publisher(MarkerArray, ARM_MARKERS, 1)
        self.create_subscription(JointState, JOINT_STATES, self.joint_state_callback,
                                 STATE_QOS)
        self.create_timer(1.0 / self.get_parameter('markers_rate').value,
                          self.markers_callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def joint_state_callback(self, msg):
        try:
            q = [msg.position[msg.name.index(name)] for name in self.joints]
        except (ValueError, IndexError):
            return  # a state without the arm's joints: nothing to draw
        self.latest = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, q)

    def markers_callback(self):
        if self.latest is not None:
            self.markers_publisher.publish(arm_markers(*self.latest))


def main(args=None):
    run_node('arm_view', ArmViewNode, args)
