"""`ros2 service list [-t] [-c]`."""

from cyl_arm_ros2.api import node as graph


DESCRIPTION = 'Output a list of available services'


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the service type')
    parser.add_argument(
        '-c', '--count-services', '--count', action='store_true',
        help='Only display the number of services discovered')
    # duplicated from the command for visibility, as ros2service does
    parser.add_argument(
        '--include-hidden-services', '-a', '--all', action='store_true',
        help='Consider hidden services as well')


def main(args):
    with graph.graph_node(args) as node:
        services = graph.service_names_and_types(
            node, include_hidden=args.include_hidden_services)
    if args.count_services:
        print(len(services))
    else:
        for name, types in services:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0
