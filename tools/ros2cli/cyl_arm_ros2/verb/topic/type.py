"""`ros2 topic type TOPIC`: one line per type; exit code 1 for an unknown topic."""

from cyl_arm_ros2.api import node as graph


DESCRIPTION = "Print a topic's type"


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        'topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")


def main(args):
    with graph.graph_node(args, spin_time=0.0) as node:
        node.wait_for(
            lambda: args.topic_name in dict(graph.topic_names_and_types(node, True)),
            graph.lookup_timeout(args))
        topics = graph.topic_names_and_types(node, include_hidden=args.include_hidden_topics)
    for name, types in topics:
        if name == args.topic_name:
            for topic_type in types:
                print(topic_type)
            return 0
    return 1
