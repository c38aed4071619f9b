"""A lockstep episode's states, kept as the sim publishes them, as one sim/episode_states
message (cyl_arm_interface.topics: one row per state, the stamp and what the state carried)."""

from array import array
import itertools

from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension

from cyl_arm_interface.topics import EPISODE_STATE_COLUMNS
from cyl_arm_interface.topics import episode_states_label


class EpisodeStates:
    def __init__(self):
        self.rows = []

    def __len__(self):
        return len(self.rows)

    def keep(self, stamp_ns, position, velocity, effort):
        """Keep a published state; its episode starts over at stamp 0."""
        rows = self.rows
        if rows and rows[-1][0] == stamp_ns:
            return  # the same state published again
        if stamp_ns == 0:
            rows.clear()
        rows.append((float(stamp_ns), *position, *velocity, *effort))

    def message(self, episode):
        width = len(EPISODE_STATE_COLUMNS)
        message = Float64MultiArray(data=array('d', itertools.chain.from_iterable(self.rows)))
        message.layout.dim = [
            MultiArrayDimension(label=episode_states_label(episode), size=len(self.rows),
                                stride=len(self.rows) * width),
            MultiArrayDimension(label=','.join(EPISODE_STATE_COLUMNS), size=width,
                                stride=width)]
        return message
