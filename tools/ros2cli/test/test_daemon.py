"""`ros2 daemon`: ros2cli's texts, one daemon per domain on 127.0.0.1, and what it answers."""

import os
import socket
import time

from cli_runner import finish
from cli_runner import start_ros2

from cyl_arm_ros2.api import daemon


DAEMON_START_TIMEOUT = 20.0  # s for a spawned daemon to take its port on a loaded host


def ros2_in(domain, *args):
    return finish(start_ros2(*args, env=dict(os.environ, ROS_DOMAIN_ID=str(domain))))


def test_start_status_stop_say_what_ros2cli_says_in_a_domain_of_its_own(spare_domains):
    domain, = spare_domains(1)
    try:
        assert ros2_in(domain, 'daemon', 'status').stdout == 'The daemon is not running\n'
        assert ros2_in(domain, 'daemon', 'start').stdout == 'The daemon has been started\n'
        assert ros2_in(domain, 'daemon', 'start').stdout == 'The daemon is already running\n'
        assert ros2_in(domain, 'daemon', 'status').stdout == 'The daemon is running\n'
        # the port of its domain, on the loopback only
        with socket.socket() as probe:
            assert probe.connect_ex(('127.0.0.1', daemon.BASE_PORT + domain)) == 0
    finally:
        stopped = ros2_in(domain, 'daemon', 'stop')
    assert stopped.stdout == 'The daemon has been stopped\n'
    assert ros2_in(domain, 'daemon', 'stop').stdout == 'The daemon is not running\n'
    assert ros2_in(domain, 'daemon', 'status').stdout == 'The daemon is not running\n'


def test_a_graph_command_starts_the_daemon_that_outlives_it(spare_domains):
    domain, = spare_domains(1)
    try:
        listing = ros2_in(domain, 'node', 'list', '--spin-time', '0.1')
        assert listing.returncode == 0, listing
        # started detached (as ros2cli's, without waiting for it to listen): it comes up
        # after the command that started it has ended
        deadline = time.monotonic() + DAEMON_START_TIMEOUT
        while (status := ros2_in(domain, 'daemon', 'status')).stdout != \
                'The daemon is running\n' and time.monotonic() < deadline:
            time.sleep(0.1)
        assert status.stdout == 'The daemon is running\n', \
            f'no daemon listening {DAEMON_START_TIMEOUT:g} s after the command: {status}'
        hidden = ros2_in(domain, 'node', 'list', '--all')
        assert hidden.stdout.startswith(f'/_ros2cli_daemon_{domain}_'), hidden
    finally:
        ros2_in(domain, 'daemon', 'stop')


def test_no_daemon_neither_starts_nor_asks_one(spare_domains):
    domain, = spare_domains(1)
    listing = ros2_in(domain, 'node', 'list', '--all', '--no-daemon', '--spin-time', '0.1')
    assert listing.returncode == 0, listing
    assert listing.stdout.startswith('/_ros2cli_'), listing
    assert ros2_in(domain, 'daemon', 'status').stdout == 'The daemon is not running\n'


def test_the_daemon_answers_with_the_graph_of_the_test_nodes(graph):
    with daemon.DaemonNode() as node:
        names = node.get_node_names_and_namespaces()
        infos = node.get_publishers_info_by_topic('/joint_states')
    assert {('gains', '/'), ('joints', '/'), ('resetter', '/')} <= set(names)
    own_view, = graph.joints.get_publishers_info_by_topic('/joint_states')
    # an endpoint's info survives the trip over XML-RPC whole
    assert [str(info) for info in infos] == [str(own_view)]
