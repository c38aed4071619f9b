"""`ros2 lifecycle nodes|get|set|list` against live managed (rclpy.lifecycle) nodes over DDS
on localhost, with ros2lifecycle's texts and exit codes."""

import gc
import threading
import time

from cli_runner import LIST_SPIN
from cli_runner import LOOKUP
import pytest
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter

from cyl_arm_ros2.api import daemon
from cyl_arm_ros2.api.lifecycle import lifecycle_node_names


DAEMON_GRAPH_TIMEOUT = 30.0  # s for the daemon to see the test's nodes come and go
MANAGED = ['/arm/driver', '/controller']  # the managed nodes' full names, sorted


class Managed(LifecycleNode):
    """A managed node whose configure fails while its parameter `refuse_configure` is true."""

    def __init__(self, name, context, namespace=''):
        super().__init__(name, context=context, namespace=namespace)
        self.declare_parameter('refuse_configure', False, ParameterDescriptor(
            description='configure fails (the node stays unconfigured)'))

    def on_configure(self, state):
        if self.get_parameter('refuse_configure').value:
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS


def daemon_managed_nodes():
    with daemon.DaemonNode() as graph:
        return lifecycle_node_names(graph)


@pytest.fixture
def managed(ros_context):
    """/controller and /arm/driver (managed) and /plain (not), spun in a thread, once the
    daemon lists exactly the two as managed nodes (an earlier test's, of the same names,
    have left by then)."""
    nodes = {'/controller': Managed('controller', ros_context),
             '/arm/driver': Managed('driver', ros_context, namespace='/arm'),
             '/plain': Node('plain', context=ros_context)}
    executor = SingleThreadedExecutor(context=ros_context)
    for node in nodes.values():
        executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    deadline = time.monotonic() + DAEMON_GRAPH_TIMEOUT
    while (listed := daemon_managed_nodes()) != MANAGED:
        assert time.monotonic() < deadline, \
            f'the ros2 daemon lists {listed} as managed nodes, not {MANAGED}'
        time.sleep(0.05)
    yield nodes
    executor.shutdown(timeout_sec=2.0)
    thread.join(timeout=5.0)
    for node in nodes.values():
        node.destroy_node()
    # rclpy destroys a managed node's rcl node only with its lifecycle state machine, which
    # goes when the node object is collected (its services' callbacks make a cycle)
    nodes.clear()
    gc.collect()


def test_nodes_lists_the_managed_nodes_sorted(managed, ros2_many):
    listing, count = ros2_many([('lifecycle', 'nodes', *LIST_SPIN),
                                ('lifecycle', 'nodes', '-c', *LIST_SPIN)])
    assert (listing.returncode, listing.stdout) == (0, '/arm/driver\n/controller\n')
    assert count.stdout == '2\n'


def test_get_prints_the_label_and_id(managed, ros2_many):
    one, every, relative, missing, plain = ros2_many([
        ('lifecycle', 'get', '/controller', *LOOKUP),
        ('lifecycle', 'get', *LIST_SPIN),
        ('lifecycle', 'get', 'arm/driver', *LOOKUP),
        ('lifecycle', 'get', '/no_such_node', '--spin-time', '0.1'),
        ('lifecycle', 'get', '/plain', '--spin-time', '0.1'),
    ])
    assert (one.returncode, one.stdout) == (0, 'unconfigured [1]\n')
    assert every.stdout == '/arm/driver: unconfigured [1]\n/controller: unconfigured [1]\n'
    assert relative.stdout == 'unconfigured [1]\n'
    assert (missing.returncode, missing.stdout, missing.stderr) == (1, '', 'Node not found\n')
    assert (plain.returncode, plain.stderr) == (1, 'Node not found\n')  # not managed


def state_of(node):
    """The label of a managed node's current state, read in this process (rclpy keeps it
    in the node's state machine, with no public getter)."""
    return node._state_machine.current_state[1]


def test_set_makes_a_transition_by_label_or_id(managed, ros2, ros2_many):
    # /controller by label, /arm/driver by id; each round's commands at once
    by_label, by_id = ros2_many([('lifecycle', 'set', '/controller', 'configure', *LOOKUP),
                                 ('lifecycle', 'set', '/arm/driver', '1', *LOOKUP)])
    assert (by_label.returncode, by_label.stdout, by_label.stderr) == (
        0, 'Transitioning successful\n', '')
    assert (by_id.returncode, by_id.stdout, by_id.stderr) == (
        0, 'Transitioning successful\n', '')
    activated, configured = ros2_many([('lifecycle', 'set', '/controller', '3', *LOOKUP),
                                       ('lifecycle', 'get', '/arm/driver', *LOOKUP)])
    assert activated.stdout == 'Transitioning successful\n'
    assert configured.stdout == 'inactive [2]\n'
    unknown, active = ros2_many([('lifecycle', 'set', '/controller', 'configure', *LOOKUP),
                                 ('lifecycle', 'get', '/controller', *LOOKUP)])
    assert (unknown.returncode, unknown.stdout, unknown.stderr) == (
        1, '', 'Unknown transition requested, available ones are:\n'
               '- deactivate [4]\n- shutdown [7]\n')
    assert active.stdout == 'active [3]\n'
    assert state_of(managed['/controller']) == 'active'  # the unknown one changed nothing
    assert ros2('lifecycle', 'set', '/controller', 'deactivate', *LOOKUP).returncode == 0
    assert state_of(managed['/controller']) == 'inactive'


def test_a_refused_transition_says_so_with_exit_code_zero(managed, ros2_many):
    managed['/arm/driver'].set_parameters([Parameter('refuse_configure', value=True)])
    failed, missing = ros2_many([
        ('lifecycle', 'set', '/arm/driver', 'configure', *LOOKUP),
        ('lifecycle', 'set', '/no_such_node', 'configure', '--spin-time', '0.1')])
    assert (failed.returncode, failed.stdout, failed.stderr) == (
        0, '', 'Transitioning failed\n')
    assert state_of(managed['/arm/driver']) == 'unconfigured'
    assert (missing.returncode, missing.stderr) == (1, 'Node not found\n')


def test_list_prints_the_available_transitions(managed, ros2_many):
    available, every, missing = ros2_many([
        ('lifecycle', 'list', '/controller', *LOOKUP),
        ('lifecycle', 'list', '/controller', '-a', *LOOKUP),
        ('lifecycle', 'list', '/no_such_node', '--spin-time', '0.1'),
    ])
    assert (available.returncode, available.stdout) == (0, (
        '- configure [1]\n\tStart: unconfigured\n\tGoal: configuring\n'
        '- shutdown [5]\n\tStart: unconfigured\n\tGoal: shuttingdown\n'))
    lines = every.stdout.splitlines()
    labels = [line for line in lines if line.startswith('- ')]
    assert len(lines) == 3 * len(labels) and len(labels) > 10  # the whole graph
    assert '- activate [3]' in labels and '- deactivate [4]' in labels
    assert (missing.returncode, missing.stderr) == (1, 'Node not found\n')


def test_help_lists_the_four_verbs(ros2):
    result = ros2('lifecycle', '--help')
    assert result.returncode == 0
    listed = result.stdout.split('Commands:\n', 1)[1].split('\n\n')[0].splitlines()
    assert listed == ['  get    Get lifecycle state for one or more nodes',
                      '  list   Output a list of available transitions',
                      '  nodes  Output a list of nodes with lifecycle',
                      '  set    Trigger lifecycle state transition']
