"""`ros2 lifecycle nodes [-a] [-c]`: the managed nodes' full names, sorted."""

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.lifecycle import lifecycle_node_names


DESCRIPTION = 'Output a list of nodes with lifecycle'


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        '-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    parser.add_argument(
        '-c', '--count-nodes', action='store_true',
        help='Only display the number of nodes discovered')


def main(args):
    with graph.graph_node(args) as node:
        names = lifecycle_node_names(node, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*names, sep='\n')
    return 0
