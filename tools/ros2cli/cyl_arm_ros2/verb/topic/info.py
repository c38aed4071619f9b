"""`ros2 topic info TOPIC [-v]`: type, publisher and subscription counts, endpoint details."""

from cyl_arm_ros2.api import node as graph


DESCRIPTION = 'Print information about a topic'


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        'topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    parser.add_argument(
        '--verbose', '-v', action='store_true',
        help='Prints detailed information like the node name, node namespace, topic type, '
             'topic type hash, GUID, and QoS Profile of the publishers and subscribers to '
             'this topic')


def main(args):
    name = args.topic_name
    with graph.graph_node(args, spin_time=0.0) as node:
        node.wait_for(lambda: name in dict(graph.topic_names_and_types(node, True)),
                      graph.lookup_timeout(args))
        node.spin_for(args.spin_time / 5)  # the other endpoints of a topic just found
        topics = dict(graph.topic_names_and_types(node, include_hidden=True))
        if name not in topics:
            return f"Unknown topic '{name}'"
        types = topics[name]
        line_end = '\n\n' if args.verbose else '\n'
        print(f'Type: {types[0] if len(types) == 1 else types}', end=line_end)
        print(f'Publisher count: {node.count_publishers(name)}', end=line_end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(name):
                print(info, end=line_end)
        print(f'Subscription count: {node.count_subscribers(name)}', end=line_end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(name):
                print(info, end=line_end)
    return 0
