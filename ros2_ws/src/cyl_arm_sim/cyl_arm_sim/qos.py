"""The QoS of `joint_states`, by the sim's mode: what its writer offers and a controller asks.

- `realtime`: what ros2_control's joint_state_broadcaster offers and a ROS user expects —
  reliable, volatile, keep-last 10. A reader that joins gets the next state (a millisecond
  later), not a burst of old ones: `ros2 topic echo /joint_states --once` prints one.
- `lockstep`: the sim publishes a state and waits for its command, so a controller that
  starts late must still get the current state (transient local), and a reliable writer
  can only resend what it still holds, so a reader slower than the loop (a recorder, the
  optimizer on a loaded machine) needs a deep history to lose nothing (depth 1000).
A controller subscribes transient-local (compatible with the lockstep writer only) and
falls back to volatile when the writer it finds offers that (see cyl_arm_smc.smc_node).
"""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy


STATE_QOS = {
    'realtime': QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE),
    'lockstep': QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL),
}
# a controller needs only the newest state; older answers are ignored by stamp
CONTROLLER_STATE_QOS = {
    durability: QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=durability)
    for durability in (DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE)}
