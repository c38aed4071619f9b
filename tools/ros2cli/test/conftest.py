"""Fixtures of the `ros2` command tests: the command as a subprocess, and live test nodes.

The test nodes (graph_nodes.py) run in the test's own rclpy context, spun in a thread, or
as a subprocess; the `ros2` command always runs as its own process over DDS on localhost.
Each module that reaches ROS (a test that takes `ros2`, `ros2_many`, `graph`, `ros_context`
or `processes`) runs on a ROS domain of its own, whose `ros2` daemon is started before its
first such test and stopped after the module; a graph of test nodes is handed to a test once
the daemon's graph holds all of it, so that a command answered by the daemon sees what the
test started.
"""

import os
import pathlib
import sys
import threading
import time
import xmlrpc.client

import pytest
from rclpy.expand_topic_name import expand_topic_name

from cyl_arm_ros2.api import daemon


HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cli_runner import COMMAND_TIMEOUT  # noqa: E402
from cli_runner import finish  # noqa: E402
from cli_runner import start_ros2  # noqa: E402


DAEMON_GRAPH_TIMEOUT = 30.0  # seconds for the daemon to discover a test's nodes


@pytest.fixture(scope='module')
def ros2_daemon(spare_domains):
    """A ROS domain of the module's own and its daemon, stopped at the end of the module:
    the graph its tests list exactly holds what they started (a node that another test file
    on this worker ended without a clean shutdown stays in that domain's graph until its
    lease ends, or for good if it was left running)."""
    session_domain = os.environ['ROS_DOMAIN_ID']
    (os.environ['ROS_DOMAIN_ID'],) = (str(domain) for domain in spare_domains(1))
    try:
        started = finish(start_ros2('daemon', 'start'))
        assert started.stdout in ('The daemon has been started\n',
                                  'The daemon is already running\n'), started
        yield
        stopped = finish(start_ros2('daemon', 'stop'))  # unless a test stopped it already
        assert stopped.stdout in ('The daemon has been stopped\n',
                                  'The daemon is not running\n'), stopped
    finally:
        os.environ['ROS_DOMAIN_ID'] = session_domain


def endpoints_missing_in_daemon(nodes, absent=()):
    """What of `nodes` (names, publishers, subscriptions, services) the daemon lacks, and
    which of the node names `absent` it still lists."""
    missing = []
    with daemon.DaemonNode() as graph:
        names = {ns.rstrip('/') + '/' + name
                 for name, ns in graph.get_node_names_and_namespaces()}
        missing += [name for name in absent if name in names]
        for node in nodes:
            full_name = node.get_fully_qualified_name()
            if full_name not in names:
                missing.append(full_name)
                continue
            by_node = (node.get_name(), node.get_namespace())
            try:
                known = {n for n, _ in graph.get_publisher_names_and_types_by_node(*by_node)}
                known |= {n for n, _ in graph.get_subscriber_names_and_types_by_node(*by_node)}
                known |= {n for n, _ in graph.get_service_names_and_types_by_node(*by_node)}
            except xmlrpc.client.Fault:  # the node went between the two questions
                known = set()
            wanted = ([p.topic_name for p in node.publishers]
                      + [s.topic_name for s in node.subscriptions]
                      + [expand_topic_name(s.srv_name, *by_node) for s in node.services])
            missing += [f'{full_name} {name}' for name in wanted if name not in known]
    return missing


LEASE_TIMEOUT = 60.0  # seconds for a node ended without a clean shutdown to leave the graph


def wait_for_daemon_to_forget_others(nodes):
    """Until the daemon lists no visible node but `nodes`: a node an earlier test ended
    without a clean shutdown (a killed recorder) stays in the graph until its lease ends."""
    own = {node.get_fully_qualified_name() for node in nodes}
    deadline = time.monotonic() + LEASE_TIMEOUT
    while True:
        with daemon.DaemonNode() as graph:
            others = sorted(ns.rstrip('/') + '/' + name
                            for name, ns in graph.get_node_names_and_namespaces()
                            if not name.startswith('_')
                            and ns.rstrip('/') + '/' + name not in own)
        if not others:
            return
        assert time.monotonic() < deadline, (
            f'nodes of earlier tests still in the daemon\'s graph after {LEASE_TIMEOUT:g} s: '
            f'{others}')
        time.sleep(0.1)


def wait_for_daemon(nodes, absent=()):
    deadline = time.monotonic() + DAEMON_GRAPH_TIMEOUT
    while missing := endpoints_missing_in_daemon(nodes, absent):
        assert time.monotonic() < deadline, (
            f'the ros2 daemon did not see in {DAEMON_GRAPH_TIMEOUT:g} s: {missing}')
        time.sleep(0.05)


@pytest.fixture
def ros_context(ros2_daemon, ros_context):
    """The test's rclpy context (conftest.py), on the module's domain."""
    return ros_context


@pytest.fixture
def processes(ros2_daemon, processes):
    """The test's processes (conftest.py), on the module's domain."""
    return processes


@pytest.fixture
def ros2(ros2_daemon):
    """`ros2(*args)` runs the command to its end (bounded) and returns a Result."""
    def run(*args, env=None, timeout=COMMAND_TIMEOUT):
        return finish(start_ros2(*args, env=env), timeout)
    return run


@pytest.fixture
def ros2_many(ros2_daemon):
    """`ros2_many([args, ...])` runs several commands at once: the discovery waits overlap."""
    def run(commands, env=None, timeout=COMMAND_TIMEOUT):
        processes = [start_ros2(*args, env=env) for args in commands]
        return [finish(p, timeout) for p in processes]
    return run


class Graph:
    """The test nodes `gains`, `joints` and `resetter`, spun by one executor in a thread."""

    def __init__(self, context):
        import graph_nodes
        from rclpy.executors import SingleThreadedExecutor

        self._context = context
        self._classes = graph_nodes.NODES
        self._nodes = []
        self._thread = None
        self.executor = SingleThreadedExecutor(context=context)
        self.gains = self.add('gains')
        self.joints = self.add('joints')
        self.resetter = self.add('resetter')
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()
        wait_for_daemon(self._nodes)
        wait_for_daemon_to_forget_others(self._nodes)

    def add(self, name, **kwargs):
        """One more test node (e.g. in a namespace), spun with the others."""
        node = self._classes[name](context=self._context, **kwargs)
        self._nodes.append(node)
        self.executor.add_node(node)
        if self._thread is not None:
            wait_for_daemon([node])
        return node

    def remove(self, node):
        name = node.get_fully_qualified_name()
        self.executor.remove_node(node)
        self._nodes.remove(node)
        node.destroy_node()
        wait_for_daemon([], absent=[name])

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self._thread.join(timeout=5.0)
        for node in self._nodes:
            node.destroy_node()


@pytest.fixture
def graph(ros_context):
    """The test nodes in the test's own rclpy context (see Graph)."""
    nodes = Graph(ros_context)
    yield nodes
    nodes.close()
