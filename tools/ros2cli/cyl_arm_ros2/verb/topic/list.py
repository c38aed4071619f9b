"""`ros2 topic list [-t] [-c] [-v]`."""

from cyl_arm_ros2.api import node as graph


DESCRIPTION = 'Output a list of available topics'


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type')
    parser.add_argument(
        '-c', '--count-topics', action='store_true',
        help='Only display the number of topics discovered')
    # duplicated from the command for visibility, as ros2topic does
    parser.add_argument(
        '--include-hidden-topics', action='store_true', help='Consider hidden topics as well')
    parser.add_argument(
        '-v', '--verbose', action='store_true', help='List full details about each topic')


def _print_verbose(topics, publishers):
    print('\n' + ('Published' if publishers else 'Subscribed') + ' topics:')
    for name, types, pub_count, sub_count in topics:
        count = pub_count if publishers else sub_count
        if count:
            noun = ('publisher' if publishers else 'subscriber') + ('s' if count > 1 else '')
            print(f" * {name} [{', '.join(types)}] {count} {noun}")


def main(args):
    with graph.graph_node(args) as node:
        topics = [(name, types, node.count_publishers(name), node.count_subscribers(name))
                  for name, types in graph.topic_names_and_types(
                      node, include_hidden=args.include_hidden_topics)]
    if args.count_topics:
        print(len(topics))
    elif topics:
        if args.verbose:
            _print_verbose(topics, publishers=True)
            _print_verbose(topics, publishers=False)
        else:
            for name, types, _, _ in topics:
                print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0
