"""`ros2 daemon <verb>`: the long-lived node per ROS domain that the graph verbs ask."""

from cyl_arm_ros2.api.verbs import add_verbs
from cyl_arm_ros2.api.verbs import run_verb
from cyl_arm_ros2.verb import daemon as daemon_verbs


DESCRIPTION = 'Various daemon related sub-commands'


def add_arguments(parser):
    add_verbs(parser, 'ros2 daemon', daemon_verbs)


def main(args):
    return run_verb(args)
