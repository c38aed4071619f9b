"""`ros2 topic` against live rclpy nodes over DDS on localhost."""

import re
import signal
import time

from cli_runner import COMMAND_TIMEOUT
from cli_runner import finish
from cli_runner import LIST_SPIN
from cli_runner import LOOKUP
from cli_runner import start_ros2
import graph_nodes
import pytest
from rclpy.qos import QoSDurabilityPolicy
from rclpy.qos import QoSProfile
from std_msgs.msg import String
import yaml


def test_echo_once_prints_one_message_as_yaml(graph, ros2):
    result = ros2('topic', 'echo', '/joint_states', '--once', *LOOKUP)
    expected = graph_nodes.JOINT_STATE_YAML + '---\n'
    assert (result.returncode, result.stdout, result.stderr) == (0, expected, '')
    data = yaml.safe_load(result.stdout.split('---\n')[0])
    assert data['name'] == graph_nodes.JOINT_NAMES
    assert data['position'] == graph_nodes.POSITIONS
    assert data['velocity'] == graph_nodes.VELOCITIES


def test_echo_output_options(graph, ros2_many):
    csv, no_arr, flow, field, array_field = ros2_many([
        ('topic', 'echo', '/joint_states', '--once', '--csv', *LOOKUP),
        ('topic', 'echo', '/joint_states', 'sensor_msgs/msg/JointState', '--once', '--no-arr',
         *LOOKUP),
        ('topic', 'echo', '/joint_states', '--once', '--flow-style', *LOOKUP),
        ('topic', 'echo', '/joint_states', '--once', '--field', 'header.stamp', *LOOKUP),
        ('topic', 'echo', '/joint_states', '--once', '--field', 'velocity', *LOOKUP),
    ])
    assert csv.stdout == '12,500,base,theta1,q2,q3,0.5,-0.25,1e-05,1.0,0.0,-2.5,\n'
    assert no_arr.stdout == (
        'header:\n  stamp:\n    sec: 12\n    nanosec: 500\n  frame_id: base\n'
        "name: '<sequence type: string, length: 3>'\n"
        "position: '<sequence type: double, length: 3>'\n"
        "velocity: '<sequence type: double, length: 3>'\n"
        "effort: '<sequence type: double, length: 0>'\n---\n")
    assert flow.stdout == (
        'header:\n  stamp:\n    sec: 12\n    nanosec: 500\n  frame_id: base\n'
        'name: [theta1, q2, q3]\nposition: [0.5, -0.25, 1.0e-05]\n'
        'velocity: [1.0, 0.0, -2.5]\neffort: []\n---\n')
    assert field.stdout == 'sec: 12\nnanosec: 500\n---\n'
    # a field that is not a message is printed as Python prints it, as ros2topic does
    assert array_field.stdout == "array('d', [1.0, 0.0, -2.5])\n---\n"
    assert all(r.returncode == 0 for r in (csv, no_arr, flow, field, array_field))


def test_echo_adapts_to_a_transient_local_publisher(ros_context, graph, ros2):
    latched = graph.joints.create_publisher(
        String, '/latched_topic',
        QoSProfile(depth=1, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    latched.publish(String(data='kept'))
    result = ros2('topic', 'echo', '/latched_topic', '--once', *LOOKUP)
    assert (result.returncode, result.stdout) == (0, 'data: kept\n---\n')


def test_echo_of_an_unknown_topic(ros2_many):
    result, invalid = ros2_many([('topic', 'echo', '/not_published', '--spin-time', '0.2'),
                                 ('topic', 'echo', '/x', 'no_such_msgs/msg/X')])
    assert result.returncode == 1
    assert result.stdout == 'WARNING: topic [/not_published] does not appear to be published yet\n'
    assert result.stderr == 'Could not determine the type for the passed topic\n'
    assert (invalid.returncode, invalid.stderr) == (1, 'The passed message type is invalid\n')


def test_echo_with_a_type_waits_and_times_out(ros2):
    result = ros2('topic', 'echo', '/not_published', 'std_msgs/msg/String', '--timeout', '0.5')
    assert (result.returncode, result.stdout) == (0, '')


def test_a_command_that_does_not_end_fails_its_test_with_every_thread_stack(ros2):
    # `ros2` puts the test on the module's domain; nobody publishes this topic, so echo waits
    process = start_ros2('topic', 'echo', '/not_published', 'std_msgs/msg/String')
    with pytest.raises(pytest.fail.Exception) as failure:
        finish(process, timeout=3.0)
    assert process.returncode == -signal.SIGABRT
    assert 'did not end in 3 s' in str(failure.value)
    assert '(most recent call first)' in str(failure.value)  # faulthandler's dump


def test_echo_ends_on_sigint_with_ros2cli_exit_code(graph):
    process = start_ros2('topic', 'echo', '/joint_states', '--field', 'header.frame_id', *LOOKUP)
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and process.poll() is None:
        line = process.stdout.readline()  # stdout is line buffered, as ros2cli makes it
        if line == 'base\n':
            break
    process.send_signal(signal.SIGINT)
    result = finish(process)
    assert result.returncode == signal.SIGINT
    assert 'Traceback' not in result.stderr


def test_hz_reports_the_rate_about_once_a_second(graph):
    process = start_ros2('topic', 'hz', '/joint_states', '--window', '20')
    lines = []
    deadline = time.monotonic() + COMMAND_TIMEOUT
    while len(lines) < 4 and time.monotonic() < deadline and process.poll() is None:
        lines.append(process.stdout.readline())  # two reports, two lines each
    process.send_signal(signal.SIGINT)
    result = finish(process)
    output = ''.join(lines) + result.stdout
    reports = re.findall(
        r'^average rate: (\d+\.\d{3})\n'
        r'\tmin: (\d+\.\d{3})s max: (\d+\.\d{3})s std dev: \d+\.\d{5}s window: (\d+)$',
        output, re.MULTILINE)
    assert len(reports) >= 2, output
    assert output.count('\n') == 2 * len(reports)
    # the rate is the receive rate over wall time (the node's timer asks for 50 Hz): the
    # mean interval of a window lies between its shortest and its longest (printed to 1 ms)
    for rate, shortest, longest, _ in reports:
        mean = 1.0 / float(rate)
        assert float(shortest) - 0.0005 <= mean <= float(longest) + 0.0005, reports
    assert int(reports[-1][3]) == 20


def test_pub_once_and_times(ros_context, graph, ros2, ros2_many):
    received = []
    graph.joints.create_subscription(String, '/chatter', received.append, 10)
    # with a message that cannot be built at once: it publishes nothing
    result, unbuilt = ros2_many([
        ('topic', 'pub', '/chatter', 'std_msgs/msg/String', 'data: hello', '--once'),
        ('topic', 'pub', '/chatter', 'std_msgs/msg/String', 'nope: 1', '--once')])
    assert unbuilt.returncode == 1
    assert unbuilt.stderr.startswith('Failed to populate field: ')
    assert result.returncode == 0
    # --once waits for a matching subscription, saying so once a second while it waits
    waiting, loop = result.stdout.split('publisher: beginning loop\n')
    assert set(waiting.splitlines()) <= {'Waiting for at least 1 matching subscription(s)...'}
    assert loop == "publishing #1: std_msgs.msg.String(data='hello')\n\n"
    # --keep-alive (as ros2cli's): the process stays long enough for this reader, which may
    # match the new publisher only after its messages went out, to get them all (the default
    # 0.1 s lost the first of three once on a loaded machine)
    result = ros2('topic', 'pub', '-t', '3', '-r', '20', '--keep-alive', '3', '/chatter',
                  'std_msgs/String', '{}')
    assert result.returncode == 0
    assert result.stdout.endswith(
        "publishing #3: std_msgs.msg.String(data='')\n\n")
    deadline = time.monotonic() + 5
    while len(received) < 4 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [m.data for m in received] == ['hello', '', '', '']


def test_list_info_and_type(graph, ros2_many):
    listing, info, verbose, topic_type, unknown = ros2_many([
        ('topic', 'list', '-t', *LIST_SPIN),
        ('topic', 'info', '/joint_states', *LOOKUP),
        ('topic', 'info', '/joint_states', '--verbose', *LOOKUP),
        ('topic', 'type', '/joint_states', *LOOKUP),
        ('topic', 'type', '/no_such_topic', '--spin-time', '0.1'),
    ])
    # the publisher's own process knows the type hash it announced
    own_view, = graph.joints.get_publishers_info_by_topic('/joint_states')
    lines = listing.stdout.splitlines()
    assert '/joint_states [sensor_msgs/msg/JointState]' in lines
    assert '/parameter_events [rcl_interfaces/msg/ParameterEvent]' in lines
    assert lines == sorted(lines)
    assert info.stdout == (
        'Type: sensor_msgs/msg/JointState\nPublisher count: 1\nSubscription count: 0\n')
    blocks = verbose.stdout.split('\n\n')
    assert blocks[:2] == ['Type: sensor_msgs/msg/JointState', 'Publisher count: 1']
    assert blocks[2].splitlines()[:5] == [
        'Node name: joints', 'Node namespace: /', 'Topic type: sensor_msgs/msg/JointState',
        f'Topic type hash: {own_view.topic_type_hash}',
        'Endpoint type: PUBLISHER']
    assert '  Reliability: RELIABLE\n  History (Depth): ' in blocks[2]
    assert blocks[3] == 'Subscription count: 0'
    assert topic_type.stdout == 'sensor_msgs/msg/JointState\n'
    assert (unknown.returncode, unknown.stdout) == (1, '')
