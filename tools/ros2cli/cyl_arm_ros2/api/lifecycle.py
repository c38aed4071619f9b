"""Managed (lifecycle) nodes through their lifecycle services, as ros2lifecycle shows them.

A node is managed when it serves `<node>/get_state` of type lifecycle_msgs/srv/GetState.
The calls wait a bounded time: for the services to be discovered, then for the answer.
"""

import time

from lifecycle_msgs.srv import ChangeState
from lifecycle_msgs.srv import GetAvailableTransitions
from lifecycle_msgs.srv import GetState
import rclpy

from cyl_arm_ros2.api import node as graph


GET_STATE_TYPE = 'lifecycle_msgs/srv/GetState'
SERVICE_WAIT = 10.0  # s for the command's own node to discover a node's lifecycle services
CALL_TIMEOUT = 10.0  # s for an answer once they are there
# A request sent right after the service matched can go unanswered (the server's response
# writer not yet matched with this client's reader): a question is asked again after this
# long. A change of state is not: a second `configure` would fail once the first succeeded.
RESEND_AFTER = 2.0


def lifecycle_node_names(node, include_hidden=False):
    """Full names of the managed nodes in the graph, sorted."""
    services = {name: types for name, types in node.get_service_names_and_types()}
    return sorted(name for name in graph.node_names(node, include_hidden)
                  if GET_STATE_TYPE in services.get(f'{name}/get_state', ()))


def find_lifecycle_node(args, direct, node_name):
    """`node_name` (absolute) once the graph lists it as a managed node, else None."""
    name = graph.absolute_node_name(node_name)
    found = graph.ask_daemon_first(
        args, direct,
        lambda n: name in lifecycle_node_names(n, args.include_hidden_nodes),
        graph.lookup_timeout(args))
    return name if found else None


class LifecycleClient:
    """The lifecycle services of one node, called from a DirectNode."""

    def __init__(self, direct, node_name):
        self.direct = direct
        self.node_name = node_name
        self._clients = {}

    def _client(self, service_type, service):
        key = (service_type, service)
        if key not in self._clients:
            client = self.direct.create_client(service_type, f'{self.node_name}/{service}')
            if not self.direct.wait_for(client.service_is_ready, SERVICE_WAIT):
                raise RuntimeError(f"Exception while calling service of node "
                                   f"'{self.node_name}': {service} is not available")
            self._clients[key] = client
        return self._clients[key]

    def _call(self, service_type, service, request, resend=True):
        client = self._client(service_type, service)
        futures = [client.call_async(request)]
        deadline = time.monotonic() + CALL_TIMEOUT
        sent_at = time.monotonic()
        while time.monotonic() < deadline and rclpy.ok():
            for future in futures:
                if future.done():
                    if future.result() is None:
                        raise RuntimeError(f"Exception while calling service of node "
                                           f"'{self.node_name}': {future.exception()}")
                    return future.result()
            if resend and time.monotonic() - sent_at >= RESEND_AFTER:
                futures.append(client.call_async(request))
                sent_at = time.monotonic()
            rclpy.spin_once(self.direct.node, timeout_sec=0.05)
        raise RuntimeError(f"Exception while calling service of node '{self.node_name}': "
                           f'no answer from {service} in {CALL_TIMEOUT:g} s')

    def state(self):
        return self._call(GetState, 'get_state', GetState.Request()).current_state

    def transitions(self, graph_of_all=False):
        """The transitions available from the current state (or, `graph_of_all`, all)."""
        service = 'get_transition_graph' if graph_of_all else 'get_available_transitions'
        return self._call(GetAvailableTransitions, service,
                          GetAvailableTransitions.Request()).available_transitions

    def change(self, transition):
        """Whether the node made `transition` (lifecycle_msgs/msg/Transition)."""
        return self._call(ChangeState, 'change_state',
                          ChangeState.Request(transition=transition), resend=False).success


def add_node_arguments(parser, *, node_optional=False):
    graph.add_arguments(parser)
    parser.add_argument('node_name', nargs='?' if node_optional else None,
                        help='Name of the ROS node')
    parser.add_argument('--include-hidden-nodes', action='store_true',
                        help='Consider hidden nodes as well')
