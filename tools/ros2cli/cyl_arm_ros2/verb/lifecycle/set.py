"""`ros2 lifecycle set NODE TRANSITION`: `Transitioning successful`, or `Transitioning failed`
(stderr, exit code 0); TRANSITION is a label (`configure`) or an id (`1`)."""

import sys

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.lifecycle import add_node_arguments
from cyl_arm_ros2.api.lifecycle import find_lifecycle_node
from cyl_arm_ros2.api.lifecycle import LifecycleClient


DESCRIPTION = 'Trigger lifecycle state transition'


def add_arguments(parser):
    add_node_arguments(parser)
    parser.add_argument('transition', help='The lifecycle transition')


def requested(transitions, text):
    """The transition whose label is `text`, else the one whose id it is, else None."""
    for description in transitions:
        if description.transition.label == text:
            return description.transition
    for description in transitions:
        if str(description.transition.id) == text:
            return description.transition
    return None


def main(args):
    with graph.DirectNode(args, spin_time=0.0) as direct:
        name = find_lifecycle_node(args, direct, args.node_name)
        if name is None:
            return 'Node not found'
        client = LifecycleClient(direct, name)
        transitions = client.transitions()
        transition = requested(transitions, args.transition)
        if transition is None:
            return 'Unknown transition requested, available ones are:' + ''.join(
                f'\n- {t.transition.label} [{t.transition.id}]' for t in transitions)
        if client.change(transition):
            print('Transitioning successful')
        else:
            print('Transitioning failed', file=sys.stderr)
    return 0
