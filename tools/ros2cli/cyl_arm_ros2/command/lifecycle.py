"""`ros2 lifecycle <verb>`: managed nodes' states and transitions, as ros2lifecycle shows them."""

from cyl_arm_ros2.api.verbs import add_verbs
from cyl_arm_ros2.api.verbs import run_verb
from cyl_arm_ros2.verb import lifecycle as lifecycle_verbs


DESCRIPTION = 'Various lifecycle related sub-commands'


def add_arguments(parser):
    add_verbs(parser, 'ros2 lifecycle', lifecycle_verbs)


def main(args):
    return run_verb(args)
