"""`ros2 lifecycle list NODE [-a]`: the transitions available from the node's state (all of
its transition graph with -a), each `- <label> [<id>]` with its start and goal states."""

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.lifecycle import add_node_arguments
from cyl_arm_ros2.api.lifecycle import find_lifecycle_node
from cyl_arm_ros2.api.lifecycle import LifecycleClient


DESCRIPTION = 'Output a list of available transitions'


def add_arguments(parser):
    add_node_arguments(parser)
    parser.add_argument(
        '-a', '--all', action='store_true', help='Display all existing transitions')


def main(args):
    with graph.DirectNode(args, spin_time=0.0) as direct:
        name = find_lifecycle_node(args, direct, args.node_name)
        if name is None:
            return 'Node not found'
        transitions = LifecycleClient(direct, name).transitions(graph_of_all=args.all)
    for t in transitions:
        print(f'- {t.transition.label} [{t.transition.id}]\n'
              f'\tStart: {t.start_state.label}\n'
              f'\tGoal: {t.goal_state.label}')
    return 0
