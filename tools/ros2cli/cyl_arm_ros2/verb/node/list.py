"""`ros2 node list [-a] [-c]`: full node names, sorted."""

import sys

from cyl_arm_ros2.api import node as graph


DESCRIPTION = 'Output a list of available nodes'


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        '-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    parser.add_argument(
        '-c', '--count-nodes', '--count', action='store_true',
        help='Only display the number of nodes discovered')


def main(args):
    with graph.graph_node(args) as node:
        names = graph.node_names(node, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        names = sorted(names)
        if len(set(names)) < len(names):
            print('WARNING: Be aware that there are nodes in the graph that share an exact '
                  'name, which can have unintended side effects.', file=sys.stderr)
        print(*names, sep='\n')
    return 0
