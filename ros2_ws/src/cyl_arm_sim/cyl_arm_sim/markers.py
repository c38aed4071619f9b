"""The arm's parts (cyl_arm_sim.arm_description) as a visualization_msgs/MarkerArray in the
fixed frame `world`: RViz (fixed frame `world`) and Foxglove's 3D panel draw it with no TF,
live and from a bag."""

import math

from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

from cyl_arm_sim.arm_description import FRAME
from cyl_arm_sim.arm_description import part_poses


SHAPES = {'cube': Marker.CUBE, 'sphere': Marker.SPHERE, 'cylinder': Marker.CYLINDER}
NAMESPACE = 'cyl_arm'


def arm_markers(stamp_ns, q):
    """The MarkerArray of the arm at q = [θ1, q2, q3], stamped `stamp_ns`."""
    array = MarkerArray()
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    for index, part in enumerate(part_poses(q)):
        marker = Marker(ns=NAMESPACE, id=index, type=SHAPES[part.shape], action=Marker.ADD)
        marker.header.frame_id = FRAME
        marker.header.stamp.sec, marker.header.stamp.nanosec = sec, nanosec
        marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = part.centre
        marker.pose.orientation.z = math.sin(part.yaw / 2)
        marker.pose.orientation.w = math.cos(part.yaw / 2)
        marker.scale.x, marker.scale.y, marker.scale.z = part.size
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = part.colour
        marker.text = part.name
        array.markers.append(marker)
    return array
