"""`ros2 node info NODE`: the topics, services and actions of one node."""

import sys

from cyl_arm_ros2.api import node as graph


DESCRIPTION = 'Output information about a node'
NONUNIQUE_WARNING = ('There are {count} nodes in the graph with the exact name "{name}". '
                     'You are seeing information about only one of them.')


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        'node_name', help='Fully qualified node name to request information')
    parser.add_argument(
        '--include-hidden', action='store_true',
        help='Display hidden topics, services, and actions as well')


def _print_section(title, names_and_types, include_hidden):
    print(f'  {title}:')
    lines = [f"    {name}: {', '.join(types)}" for name, types in names_and_types
             if include_hidden or not graph.is_hidden_name(name)]
    print(*lines, sep='\n')


def main(args):
    with graph.graph_node(args, spin_time=0.0) as node:
        if graph.wait_for_node(node, args.node_name, args.include_hidden,
                               graph.lookup_timeout(args)):
            node.spin_for(args.spin_time / 5)  # its endpoints, just discovered
        count = graph.node_names(node, include_hidden=args.include_hidden).count(
            args.node_name)
        if count > 1:
            print(NONUNIQUE_WARNING.format(count=count, name=args.node_name),
                  file=sys.stderr)
        if count == 0:
            return f"Unable to find node '{args.node_name}'"
        namespace, name = graph.split_node_name(args.node_name)
        sections = [
            ('Subscribers', node.get_subscriber_names_and_types_by_node(name, namespace)),
            ('Publishers', node.get_publisher_names_and_types_by_node(name, namespace)),
            ('Service Servers', node.get_service_names_and_types_by_node(name, namespace)),
            ('Service Clients', node.get_client_names_and_types_by_node(name, namespace)),
            ('Action Servers',
             node.get_action_server_names_and_types_by_node(name, namespace)),
            ('Action Clients',
             node.get_action_client_names_and_types_by_node(name, namespace)),
        ]
        print(args.node_name)
        for title, names_and_types in sections:
            _print_section(title, names_and_types, args.include_hidden)
    return 0
