"""`ros2 topic echo TOPIC [TYPE]`: each message as YAML followed by `---` (or CSV)."""

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.event_handler import UnsupportedEventTypeError
import yaml

from cyl_arm_ros2.api import node as graph
from cyl_arm_ros2.api.message import get_message
from cyl_arm_ros2.api.message import is_message
from cyl_arm_ros2.api.message import message_to_csv
from cyl_arm_ros2.api.message import message_to_yaml
from cyl_arm_ros2.api.qos import add_qos_arguments
from cyl_arm_ros2.api.qos import subscription_profile
from cyl_arm_ros2.api.topic import message_class
from cyl_arm_ros2.api.topic import positive_float
from cyl_arm_ros2.api.topic import unsigned_int


DESCRIPTION = 'Output messages from a topic'
DEFAULT_TRUNCATE_LENGTH = 128


def add_arguments(parser):
    graph.add_arguments(parser)
    parser.add_argument(
        'topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument(
        'message_type', nargs='?',
        help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    add_qos_arguments(parser, 'subscribe', 'sensor_data')
    parser.add_argument(
        '--csv', action='store_true',
        help='Output all recursive fields separated by commas (e.g. for plotting). If '
             '--include-message-info is also passed, the following fields are prepended: '
             'source_timestamp, received_timestamp, publication_sequence_number, '
             'reception_sequence_number.')
    parser.add_argument(
        '--field', type=str, default=None,
        help="Echo a selected field of a message. Use '.' to select sub-fields. For "
             'example, to echo the position field of a nav_msgs/msg/Odometry message: '
             "'ros2 topic echo /odom --field pose.pose.position'")
    parser.add_argument(
        '--full-length', '-f', action='store_true',
        help='Output all elements for arrays, bytes, and string with a length > '
             "'--truncate-length', by default they are truncated after "
             "'--truncate-length' elements with '...'")
    parser.add_argument(
        '--truncate-length', '-l', type=unsigned_int, default=DEFAULT_TRUNCATE_LENGTH,
        help='The length to truncate arrays, bytes, and string to '
             f'(default: {DEFAULT_TRUNCATE_LENGTH})')
    parser.add_argument(
        '--no-arr', action='store_true', help="Don't print array fields of messages")
    parser.add_argument(
        '--no-str', action='store_true', help="Don't print string fields of messages")
    parser.add_argument(
        '--flow-style', action='store_true',
        help='Print collections in the block style (not available with csv format)')
    parser.add_argument(
        '--no-lost-messages', action='store_true', help="Don't report when a message is lost")
    parser.add_argument(
        '--raw', action='store_true', help='Echo the raw binary representation')
    parser.add_argument(
        '--filter', dest='filter_expr',
        help='Python expression to filter messages that are printed. Expression can use '
             'Python builtins as well as m (the message).')
    parser.add_argument(
        '--once', action='store_true', help='Print the first message received and then exit.')
    parser.add_argument(
        '--timeout', metavar='N', type=positive_float, default=None,
        help='Set a timeout in seconds for waiting')
    parser.add_argument(
        '--include-message-info', '-i', action='store_true',
        help='Shows the associated message info.')


class _Printer:
    """The subscription callback: selects, filters and prints each message."""

    def __init__(self, args):
        self.field = None
        if args.field is not None:
            self.field = [part for part in args.field.split('.') if part]
            if not self.field:
                raise RuntimeError(f"Invalid field value '{args.field}'")
        self.filter_fn = None
        if args.filter_expr:
            code = compile(args.filter_expr, '<filter>', 'eval')
            self.filter_fn = lambda m: eval(code, {}, {'m': m})
        self.args = args
        self.truncate_length = None if args.full_length else args.truncate_length
        self.done = False

    def __call__(self, msg, info):
        submsg = msg
        for part in self.field or []:
            try:
                submsg = getattr(submsg, part)
            except AttributeError as error:
                raise RuntimeError(f"Invalid field '{'.'.join(self.field)}': {error}") from None
        if self.filter_fn is not None and not self.filter_fn(submsg):
            return
        if self.args.once:
            self.done = True
        options = {'truncate_length': self.truncate_length, 'no_arr': self.args.no_arr,
                   'no_str': self.args.no_str}
        if not is_message(submsg):  # raw bytes, or a field that is not a message
            if self.args.include_message_info:
                print('---Got new message, message info:---')
                print(info)
                print('---Message data:---')
            print(submsg, end='\n---\n')
        elif self.args.csv:
            text = message_to_csv(submsg, **options)
            if self.args.include_message_info:
                text = ','.join(str(v) for v in info.values()) + ',' + text
            print(text)
        else:
            if self.args.include_message_info:
                print(yaml.dump(info), end='---\n')
            print(message_to_yaml(submsg, flow_style=self.args.flow_style, **options),
                  end='---\n')


def _message_lost(status):
    print('A message was lost!!!\n\ttotal count change:'
          f'{status.total_count_change}\n\ttotal count: {status.total_count}', end='---\n')


def _profile_once_publishers_seen(args, node):
    """The subscription's QoS, adapted to the publishers, once `node` itself sees them.

    The daemon knows the publishers; the command's own node is given the time to discover
    as many: a subscription created while its participant is still discovering the writer
    is matched late and reports the writer's kept history as lost messages.
    """
    daemon_node = graph.running_daemon(args)
    if daemon_node is None:
        node.wait_for(lambda: node.count_publishers(args.topic_name), args.spin_time)
        return subscription_profile(node, args.topic_name, args)
    with daemon_node:
        profile = subscription_profile(daemon_node, args.topic_name, args)
        publishers = daemon_node.count_publishers(args.topic_name)
    node.wait_for(lambda: node.count_publishers(args.topic_name) >= publishers,
                  graph.lookup_timeout(args))
    return profile


def main(args):
    printer = _Printer(args)
    with graph.DirectNode(args, spin_time=0.0) as node:
        if args.message_type is None:
            message_type = message_class(args, node, args.topic_name,
                                         graph.lookup_timeout(args))
        else:
            try:
                message_type = get_message(args.message_type)
            except (AttributeError, ModuleNotFoundError, ValueError):
                raise RuntimeError('The passed message type is invalid') from None
        if message_type is None:
            raise RuntimeError('Could not determine the type for the passed topic')
        qos_profile = _profile_once_publishers_seen(args, node)
        callbacks = None
        if not args.no_lost_messages:
            callbacks = SubscriptionEventCallbacks(message_lost=_message_lost)
        try:
            node.create_subscription(message_type, args.topic_name, printer, qos_profile,
                                     event_callbacks=callbacks, raw=args.raw)
        except UnsupportedEventTypeError:
            node.create_subscription(message_type, args.topic_name, printer, qos_profile,
                                     raw=args.raw)
        if args.timeout is not None:
            node.create_timer(args.timeout, lambda: setattr(printer, 'done', True))
        while rclpy.ok() and not printer.done:
            rclpy.spin_once(node.node, timeout_sec=0.1)
    return 0
