"""`ros2 param list [NODE]`: parameter names, sorted, indented two spaces."""

import re

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api import params


DESCRIPTION = 'Output a list of available parameters'


def add_arguments(parser):
    params.add_node_arguments(parser, node_optional=True)
    parser.add_argument(
        '--filter', nargs=1,
        help='Only parameters matching the regex expression will be showed. Supports `re` '
             'regex syntax.')
    parser.add_argument(
        '--param-prefixes', nargs='+', default=[],
        help='Only list parameters with the provided prefixes')
    parser.add_argument(
        '--param-type', action='store_true',
        help='Print parameter types with parameter names')


def main(args):
    pattern = re.compile(args.filter[0]) if args.filter else None
    if not args.node_name:
        # as ros2param: the nodes come from the daemon's graph (a command's own node may
        # not have discovered them yet), the parameter calls from the command's own node
        with graph.graph_node(args) as node:
            targets = sorted(graph.node_names(node, args.include_hidden_nodes))
    with graph.DirectNode(args, spin_time=0.0) as node:
        if args.node_name:
            node_name = params.find_node(node, args)
            if node_name is None:
                return 'Node not found'
            targets = [node_name]
        for node_name in targets:
            client = params.ParameterClient(node, node_name)
            names = sorted(client.list(prefixes=args.param_prefixes))
            if pattern is not None:
                names = [name for name in names if pattern.match(name)]
            if not args.node_name and names:
                print(f'{node_name}:')
            types = {}
            if args.param_type:
                types = {d.name: params.TYPE_STRINGS[d.type] for d in client.describe(names)}
            for name in names:
                print(f'  {name} (type: {types[name]})' if args.param_type else f'  {name}')
    return 0
