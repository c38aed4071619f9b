"""The ROS interface of a worker (one `sim` + one `smc`), in one place: the names of its
topics and services, their QoS, the joint names, the stamp label of a command and the keys of
`sim/status`. Every node, episode, recorder and tool takes them from here (docs/contract/
interface.md describes them), so that no node package learns its interface from another.

Names are relative to the worker's namespace (`f'{ns}/{JOINT_STATES}'`).

The QoS of `joint_states`, by the sim's mode: what its writer offers and a controller asks.

- `realtime`: what ros2_control's joint_state_broadcaster offers and a ROS user expects —
  reliable, volatile, a shallow history. A reader that joins gets the next state (a
  millisecond later), not a burst of old ones: `ros2 topic echo /joint_states --once` prints
  one. The history is 100 states (0.1 s at 1 kHz), not 10: a reliable writer drops what a
  reader has not acknowledged once its history is full, and on a busy host a reader's
  acknowledgements can be held up for more than 10 ms. (On a busy host an `echo --once` can
  still print "A message was lost!!!"; the history's depth is not its only cause.)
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

from cyl_arm_interface.wire import JointStateWire


JOINT_NAMES = ['theta1', 'q2', 'q3']
# joint_states as the sim writes it (position, velocity, effort of each joint, no frame_id),
# and the smc's diagnostics (positions only), as CDR bytes (cyl_arm_interface.wire)
STATE_WIRE = JointStateWire(JOINT_NAMES)
DIAGNOSTICS_WIRE = JointStateWire(JOINT_NAMES, fields=('position',))

# Topics and services of a worker.
JOINT_STATES = 'joint_states'                  # sensor_msgs/JointState, sim -> smc
COMMANDS = 'effort_controller/commands'        # std_msgs/Float64MultiArray, smc -> sim
SIM_STATUS = 'sim/status'                      # diagnostic_msgs/DiagnosticStatus
SIM_RESET = 'sim/reset'                        # std_srvs/Trigger
SIM_EPISODE_STATES = 'sim/episode_states'      # std_msgs/Float64MultiArray, see below
SMC_REFERENCE = 'smc/reference'                # sensor_msgs/JointState, the smc's diagnostics
SMC_TRACKING_ERROR = 'smc/tracking_error'
SMC_SLIDING_SURFACE = 'smc/sliding_surface'
SMC_STATUS = 'smc/status'                      # diagnostic_msgs/DiagnosticStatus (STATUS_QOS)
ROBOT_DESCRIPTION = 'robot_description'        # std_msgs/String, the URDF (latched)
ARM_MARKERS = 'arm_markers'                    # visualization_msgs/MarkerArray (realtime)
SIM_NODE = 'sim'                               # node names (their parameter services)
SMC_NODE = 'smc'

# The keys of sim/status (DiagnosticStatus.values, all strings): the simulator's status
# ('running', 'done', 'diverged') and why, the step k, the time t (repr), the episode number
# (counted by resets) and the mode.
STATUS_KEY = 'status'
REASON_KEY = 'reason'
STEP_KEY = 'step'
TIME_KEY = 'time'
EPISODE_KEY = 'episode'
MODE_KEY = 'mode'
# ... and how many joint_states readers and command writers the sim is matched with: in
# lockstep its controller is connected when both are >= 1 (the sim publishes a status when
# they change, so that a reader of its latest status, STATUS_QOS, sees it connect).
STATE_READERS_KEY = 'joint_states_readers'
COMMAND_WRITERS_KEY = 'command_writers'
# The keys of smc/status: the other half of the match (DDS lets neither side see the other's),
# the joint_states writers and command readers the smc is matched with; published at every
# change. The worker's loop is wired when all four counts are >= 1.
STATE_WRITERS_KEY = 'joint_states_writers'
COMMAND_READERS_KEY = 'command_readers'
# ... and, in both statuses, how many readers every other topic the node writes is matched
# with, so that a recorder can wait until the writers see it (a reader that sees a writer
# says nothing of the writer seeing it: a recording that started on the reader's side alone
# held 3 of an episode's 251 states on a starved machine).
STATUS_READERS_KEY = 'status_readers'
REFERENCE_READERS_KEY = 'reference_readers'
TRACKING_ERROR_READERS_KEY = 'tracking_error_readers'
SLIDING_SURFACE_READERS_KEY = 'sliding_surface_readers'
# Each topic a worker writes: the status that counts its writer's matched readers, and the key.
READERS_IN_STATUS = {
    JOINT_STATES: (SIM_STATUS, STATE_READERS_KEY),
    SIM_STATUS: (SIM_STATUS, STATUS_READERS_KEY),
    COMMANDS: (SMC_STATUS, COMMAND_READERS_KEY),
    SMC_REFERENCE: (SMC_STATUS, REFERENCE_READERS_KEY),
    SMC_TRACKING_ERROR: (SMC_STATUS, TRACKING_ERROR_READERS_KEY),
    SMC_SLIDING_SURFACE: (SMC_STATUS, SLIDING_SURFACE_READERS_KEY),
}
# A worker's loop is wired when each of these is >= 1 (the sim's half and the smc's).
LOOP_MATCH_KEYS = (STATE_READERS_KEY, COMMAND_WRITERS_KEY, STATE_WRITERS_KEY,
                   COMMAND_READERS_KEY)
MATCH_COUNT_KEYS = LOOP_MATCH_KEYS + tuple(key for _, key in READERS_IN_STATUS.values()
                                           if key not in LOOP_MATCH_KEYS)


def match_counts(status):
    """The match counts (status key -> int) a sim/status or smc/status message carries."""
    return {kv.key: int(kv.value) for kv in status.values
            if kv.key in MATCH_COUNT_KEYS and kv.value.isdigit()}


def loop_wired(counts):
    """Whether match counts (as match_counts gives them, both statuses' merged) say that
    the sim and the smc see each other's loop topics."""
    return all(counts.get(key, 0) >= 1 for key in LOOP_MATCH_KEYS)


# How often a node looks at its match counts for those statuses.
MATCH_CHECK_PERIOD = 0.25  # s

# The command's layout label: `theta1,q2,q3@<stamp ns>`, the controller's joints and the
# stamp of the state it answers (ros2_control's effort controllers ignore the layout).
COMMAND_LABEL_PREFIX = ','.join(JOINT_NAMES) + '@'
# The label of the zero command a controller sends when it stops commanding (stale state,
# deactivation): it answers no state, so a lockstep sim does not step on it.
STOP_LABEL_SUFFIX = '@stop'


def command_label(stamp_ns, joints=JOINT_NAMES):
    """The layout label of the command that answers the state stamped `stamp_ns`."""
    return f"{','.join(joints)}@{stamp_ns}"


def stop_label(joints=JOINT_NAMES):
    """The layout label of a controller's zero command when it stops commanding."""
    return ','.join(joints) + STOP_LABEL_SUFFIX


def is_stop_label(label):
    return bool(label) and label.endswith(STOP_LABEL_SUFFIX)


# sim/episode_states: a lockstep episode's states in one message when the episode ends (done
# or diverged), so that who wants the whole episode need not read joint_states at every
# step (a second reader of every state cost the loop 14 %, bench/README.md). One row
# per state, in order: the stamp in ns (a float64 holds it exactly below 2^53 ns) and what
# the state's JointState carried. dim[0]'s label names the episode (`episode <n>`, the
# number sim/status reports); a reader that joins late gets the last episode.
EPISODE_STATE_COLUMNS = ('stamp_ns', *JOINT_NAMES,
                         *(f'{name}_velocity' for name in JOINT_NAMES),
                         *(f'{name}_effort' for name in JOINT_NAMES))
EPISODE_LABEL_PREFIX = 'episode '


def episode_states_label(episode):
    return f'{EPISODE_LABEL_PREFIX}{episode}'


def episode_of_states(message):
    """The episode number a sim/episode_states message carries (None if it names none)."""
    if message.layout.dim:
        label = message.layout.dim[0].label
        number = label.removeprefix(EPISODE_LABEL_PREFIX)
        if number != label and number.isdigit():
            return int(number)
    return None


def answered_stamp(command):
    """The state stamp (ns) a command answers, if its sender says so (`command_label`);
    commands without it are taken as they come (None)."""
    return stamp_in_label(command.layout.dim[0].label if command.layout.dim else None)


def stamp_in_label(label):
    """The stamp (ns) a command's first layout label names (None: it names none)."""
    if label:
        _, at, stamp = label.rpartition('@')
        if at and stamp.isdigit():
            return int(stamp)
    return None



STATE_QOS = {
    'realtime': QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE),
    'lockstep': QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL),
}
# a controller needs only the newest state; older answers are ignored by stamp
CONTROLLER_STATE_QOS = {
    durability: QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=durability)
    for durability in (DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE)}
# sim/status: the newest status reaches a reader that joins late.
STATUS_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The sim's command reader, and the smc's command writer (deeper: it must not drop one).
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
SMC_COMMAND_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# A reader of every status of an episode (the ROS episode, the realtime loop).
STATUS_READER_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
# robot_description: as robot_state_publisher offers it (a viewer that joins late gets it).
ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
# sim/episode_states: the last episode reaches a reader that joins late.
EPISODE_STATES_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A recorder of an episode's streams: deep enough that a slow reader loses nothing.
RECORDER_QOS = QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE)
