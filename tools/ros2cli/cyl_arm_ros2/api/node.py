"""The nodes a graph command asks: the daemon's, or a short-lived one of its own.

As ros2cli's `NodeStrategy` (here `graph_node`): when the daemon of the domain is running,
a command asks it (api/daemon.py), whose node has been discovering the graph since it
started; when it is not, the command starts it for the next commands (detached) and, like
`--no-daemon`, uses a `DirectNode`: a hidden node `_ros2cli_<pid>` spun for `--spin-time`
seconds (0.5 s by default) so that discovery can happen. Commands that look for something
named (a node, a topic) ask the daemon first and then their own node, polling until it is
there for at most `--spin-time` plus a grace of 2.5 s (when the first announcements are
missed, discovery waits for the next periodic one, every 3 s with Fast DDS), so they
answer as soon as they can and give up after a bounded time.
"""

import os
import time

import rclpy
from rclpy.action.graph import get_action_client_names_and_types_by_node
from rclpy.action.graph import get_action_server_names_and_types_by_node
from rclpy.node import HIDDEN_NODE_PREFIX
from rclpy.parameter import Parameter
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from cyl_arm_ros2.api import daemon


NODE_NAME_PREFIX = HIDDEN_NODE_PREFIX + 'ros2cli'
DEFAULT_SPIN_TIME = 0.5
DISCOVERY_GRACE = 2.5
POLL_PERIOD = 0.05


def add_arguments(parser):
    """The options of ros2cli's node strategy."""
    parser.add_argument(
        '--spin-time', type=float, default=DEFAULT_SPIN_TIME,
        help='Spin time in seconds to wait for discovery (only applies when not using an '
             'already running daemon)')
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true', help='Enable ROS simulation time')
    parser.add_argument(
        '--no-daemon', action='store_true',
        help='Do not spawn nor use an already running daemon')


class DirectNode:
    """A hidden rclpy node for one command; use as a context manager."""

    def __init__(self, args=None, *, node_name=None, spin_time=None):
        rclpy.init(args=[])
        if node_name is None:
            node_name = f'{NODE_NAME_PREFIX}_{os.getpid()}'
        overrides = []
        if getattr(args, 'use_sim_time', False):
            overrides.append(Parameter('use_sim_time', value=True))
        self.node = rclpy.create_node(
            node_name, start_parameter_services=False, parameter_overrides=overrides)
        if spin_time is None:
            spin_time = getattr(args, 'spin_time', DEFAULT_SPIN_TIME)
        self.spin_for(spin_time)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc_value, traceback):
        # only Ctrl-C (rclpy's handler) shuts the context down while a command runs: an
        # error of a call it cut short is the interruption, not a failure
        interrupted = exc_type is not None and not rclpy.ok()
        self.node.destroy_node()
        rclpy.try_shutdown()
        if interrupted and issubclass(exc_type, RuntimeError):
            raise KeyboardInterrupt from exc_value

    def __getattr__(self, name):
        return getattr(self.node, name)

    def spin_for(self, seconds):
        """Spin (serve callbacks) for `seconds`."""
        deadline = time.monotonic() + seconds
        while rclpy.ok():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            rclpy.spin_once(self.node, timeout_sec=min(remaining, POLL_PERIOD))

    def get_action_server_names_and_types_by_node(self, name, namespace):
        return get_action_server_names_and_types_by_node(self.node, name, namespace)

    def get_action_client_names_and_types_by_node(self, name, namespace):
        return get_action_client_names_and_types_by_node(self.node, name, namespace)

    def wait_for(self, predicate, timeout):
        """Spin until `predicate()` is true or `timeout` seconds pass; returns its last value."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline or not rclpy.ok():
                return value
            rclpy.spin_once(self.node, timeout_sec=POLL_PERIOD)


_spawned = []


def running_daemon(args):
    """The daemon's node if it may be used and runs; starts it (for later) if absent."""
    if getattr(args, 'no_daemon', False):
        return None
    state = daemon.daemon_state()
    if state == 'running':
        return daemon.DaemonNode()
    if state == 'absent' and not _spawned:
        daemon.spawn_daemon()
        _spawned.append(True)  # once per command: it takes a moment to take the port
    return None


def graph_node(args, spin_time=None):
    """The daemon's node when it runs, else a DirectNode: ros2cli's `NodeStrategy`."""
    node = running_daemon(args)
    return node if node is not None else DirectNode(args, spin_time=spin_time)


def ask_daemon_first(args, direct, predicate, timeout):
    """`predicate(node)` polled on the daemon's graph, then on `direct`'s own.

    The daemon has the longer view: when it is running, it is given `timeout` and the
    command's own node only one more `--spin-time` (it may see what the daemon cannot,
    e.g. a daemon of a different discovery range).
    """
    node = running_daemon(args)
    if node is not None:
        with node:
            value = node.wait_for(lambda: predicate(node), timeout)
        if value:
            return value
        timeout = getattr(args, 'spin_time', DEFAULT_SPIN_TIME)
    return direct.wait_for(lambda: predicate(direct), timeout)


def lookup_timeout(args):
    """How long a command polls the graph for something named before it gives up."""
    return getattr(args, 'spin_time', DEFAULT_SPIN_TIME) + DISCOVERY_GRACE


def absolute_node_name(node_name):
    if not node_name:
        return None
    return node_name if node_name.startswith('/') else '/' + node_name


def split_node_name(node_name):
    """'/ns/name' -> ('/ns', 'name'); 'name' -> ('/', 'name')."""
    namespace, name = absolute_node_name(node_name).rsplit('/', 1)
    return namespace or '/', name


def node_names(node, include_hidden=False):
    """Full names of the nodes in the graph (hidden ones only when asked)."""
    names = []
    for name, namespace in node.get_node_names_and_namespaces():
        if not include_hidden and (not name or name.startswith(HIDDEN_NODE_PREFIX)):
            continue
        names.append(namespace + ('' if namespace.endswith('/') else '/') + name)
    return names


def wait_for_node(node, node_name, include_hidden=False, timeout=1.0):
    """True once `node_name` (absolute) is in the graph, False after `timeout` seconds."""
    return bool(node.wait_for(
        lambda: node_name in node_names(node, include_hidden), timeout))


def is_hidden_name(name):
    """A topic, service or action name with a hidden part (`_x`), as ros2node judges it."""
    return any(part.startswith(HIDDEN_NODE_PREFIX) for part in name.split('/'))


def topic_names_and_types(node, include_hidden=False):
    return [(n, t) for n, t in node.get_topic_names_and_types()
            if include_hidden or not topic_or_service_is_hidden(n)]


def service_names_and_types(node, include_hidden=False):
    return [(n, t) for n, t in node.get_service_names_and_types()
            if include_hidden or not topic_or_service_is_hidden(n)]
