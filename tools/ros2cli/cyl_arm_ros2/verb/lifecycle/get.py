"""`ros2 lifecycle get [NODE]`: `active [3]`; without a node, `<node>: <label> [<id>]` for
every managed node."""

import sys

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.lifecycle import add_node_arguments
from cyl_arm_ros2.api.lifecycle import find_lifecycle_node
from cyl_arm_ros2.api.lifecycle import lifecycle_node_names
from cyl_arm_ros2.api.lifecycle import LifecycleClient


DESCRIPTION = 'Get lifecycle state for one or more nodes'


def add_arguments(parser):
    add_node_arguments(parser, node_optional=True)


def main(args):
    with graph.DirectNode(args, spin_time=0.0) as direct:
        if args.node_name:
            name = find_lifecycle_node(args, direct, args.node_name)
            if name is None:
                return 'Node not found'
            names = [name]
        else:
            with graph.graph_node(args) as node:
                names = lifecycle_node_names(node, args.include_hidden_nodes)
        states = {}
        for name in names:
            try:
                states[name] = LifecycleClient(direct, name).state()
            except RuntimeError as error:
                print(error, file=sys.stderr)
                if args.node_name:
                    return 1
    for name in sorted(states):
        prefix = '' if args.node_name else f'{name}: '
        print(f'{prefix}{states[name].label} [{states[name].id}]')
    return 0
