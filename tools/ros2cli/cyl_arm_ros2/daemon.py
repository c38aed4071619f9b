"""The `ros2` daemon: one long-lived hidden node per ROS domain that keeps the graph.

Started by `ros2 daemon start` or on first use by the graph verbs (api/daemon.py spawns
`python -m cyl_arm_ros2.daemon`); serves the node's graph getters over XML-RPC on
127.0.0.1, port 11511 + ROS_DOMAIN_ID, and exits after `--timeout` seconds (2 h, as
ros2cli's) without a request, on `system.shutdown` (`ros2 daemon stop`) or on SIGTERM/SIGINT.
The node is never spun: the middleware's discovery keeps the graph without it.
"""

import argparse
import os
import signal
import sys
import uuid
from xmlrpc.server import SimpleXMLRPCRequestHandler
from xmlrpc.server import SimpleXMLRPCServer

import rclpy
from rclpy.action.graph import get_action_client_names_and_types_by_node
from rclpy.action.graph import get_action_server_names_and_types_by_node
from rclpy.node import HIDDEN_NODE_PREFIX
from rclpy.signals import SignalHandlerOptions

from cyl_arm_ros2.api import daemon as client


IDLE_TIMEOUT = 2 * 60 * 60  # seconds without a request, as ros2cli's daemon
GRAPH_GETTERS = (
    'get_name', 'get_namespace', 'get_node_names_and_namespaces',
    'get_node_names_and_namespaces_with_enclaves', 'get_topic_names_and_types',
    'get_service_names_and_types', 'get_publisher_names_and_types_by_node',
    'get_subscriber_names_and_types_by_node', 'get_service_names_and_types_by_node',
    'get_client_names_and_types_by_node', 'count_publishers', 'count_subscribers',
)


class _LocalRequestHandler(SimpleXMLRPCRequestHandler):
    rpc_paths = (client.RPC_PATH,)


class LocalXMLRPCServer(SimpleXMLRPCServer):
    """Bound to 127.0.0.1 and answering only this machine's loopback."""

    def verify_request(self, request, client_address):
        return client_address[0] == '127.0.0.1' and super().verify_request(
            request, client_address)


def register_graph(server, node):
    for name in GRAPH_GETTERS:
        server.register_function(getattr(node, name), name)
    server.register_function(
        lambda topic: [client.endpoint_info_to_dict(i)
                       for i in node.get_publishers_info_by_topic(topic)],
        'get_publishers_info_by_topic')
    server.register_function(
        lambda topic: [client.endpoint_info_to_dict(i)
                       for i in node.get_subscriptions_info_by_topic(topic)],
        'get_subscriptions_info_by_topic')
    server.register_function(
        lambda name, namespace: get_action_server_names_and_types_by_node(
            node, name, namespace), 'get_action_server_names_and_types_by_node')
    server.register_function(
        lambda name, namespace: get_action_client_names_and_types_by_node(
            node, name, namespace), 'get_action_client_names_and_types_by_node')


def parse_arguments(argv):
    parser = argparse.ArgumentParser(prog='cyl_arm_ros2.daemon')
    # as ros2cli's: passed for visibility in the process list, and checked
    parser.add_argument('--rmw-implementation', required=True)
    parser.add_argument('--ros-domain-id', type=int, required=True)
    parser.add_argument('--timeout', type=float, default=IDLE_TIMEOUT,
                        help='Exit after this many seconds without a request')
    return parser.parse_args(argv)


def serve(server, timeout):
    """Answer requests until a shutdown request or `timeout` s without one."""
    stop = []
    server.register_function(lambda: stop.append('shutdown') or True, 'system.shutdown')
    server.register_function(client.daemon_key, 'system.key')
    server.timeout = timeout
    server.handle_timeout = lambda: stop.append('timeout')
    # a signal must interrupt the wait in handle_request(), not just set a flag
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    while not stop:
        server.handle_request()


def main(argv=None):
    args = parse_arguments(argv)
    if args.rmw_implementation != rclpy.get_rmw_implementation_identifier():
        sys.exit(f'--rmw-implementation {args.rmw_implementation} is not this process\'s '
                 f'{rclpy.get_rmw_implementation_identifier()}')
    if args.ros_domain_id != client.domain_id():
        sys.exit(f'--ros-domain-id {args.ros_domain_id} is not ROS_DOMAIN_ID '
                 f'{client.domain_id()}')
    # the port first: a second daemon for the domain ends here, before it joins the graph
    server = LocalXMLRPCServer(('127.0.0.1', client.daemon_port()), logRequests=False,
                               allow_none=True, requestHandler=_LocalRequestHandler)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node_name = f'{HIDDEN_NODE_PREFIX}ros2cli_daemon_{args.ros_domain_id}_{uuid.uuid4().hex}'
    node = rclpy.create_node(node_name, start_parameter_services=False)
    try:
        register_graph(server, node)
        serve(server, args.timeout)
    except KeyboardInterrupt:
        pass
    server.server_close()
    # End without tearing the node down: Fast DDS 2.14 was seen to hang for good in
    # destroy_publisher (a timer's unregister waiting on its event thread), and a hung daemon
    # keeps its shared-memory ports locked, which makes every new DDS participant on the host
    # print "Failed init_port" on stdout. The exit releases them; peers see the node go.
    os._exit(0)


if __name__ == '__main__':
    os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
    sys.exit(main())
