"""The client side of the `ros2` daemon: find it, start it, stop it, ask it about the graph.

As ros2cli's: one daemon per ROS domain, an XML-RPC server on 127.0.0.1, port
11511 + ROS_DOMAIN_ID, whose hidden node has been discovering the graph since it started, so
that a command's answer does not depend on what its own node discovers in half a second.
The port says the domain; the daemon's `system.key` says the rest of what decides which
graph it sees (RMW implementation, discovery range, static peers): a daemon whose key
differs is not used.
"""

import os
import subprocess
import sys
import time
import xmlrpc.client

import rclpy
from rclpy.duration import Duration
from rclpy.topic_endpoint_info import TopicEndpointInfo


BASE_PORT = 11511  # ros2cli's
RPC_PATH = '/ros2cli/'
CONNECT_TIMEOUT = 2.0  # seconds for one request to a daemon on this machine
START_TIMEOUT = 10.0  # seconds for a spawned daemon to answer
STOP_TIMEOUT = 10.0  # seconds for a stopped daemon to free its port
POLL_PERIOD = 0.05
# xmlrpc integers are 32 bits: durations travel as decimal strings of nanoseconds
DURATION_FIELDS = ('lifespan', 'deadline', 'liveliness_lease_duration')


def domain_id():
    return int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)


def daemon_port():
    return BASE_PORT + domain_id()


def daemon_key():
    """What, besides the domain, decides which graph a node sees."""
    return ';'.join([
        rclpy.get_rmw_implementation_identifier(),
        f'domain={domain_id()}',
        'range=' + os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', ''),
        'peers=' + os.environ.get('ROS_STATIC_PEERS', ''),
        'localhost_only=' + os.environ.get('ROS_LOCALHOST_ONLY', ''),
    ])


class _Transport(xmlrpc.client.Transport):
    """The stdlib transport with a timeout, so a hung daemon cannot hang a command."""

    def make_connection(self, host):
        connection = super().make_connection(host)
        connection.timeout = CONNECT_TIMEOUT
        return connection


def _proxy():
    return xmlrpc.client.ServerProxy(
        f'http://127.0.0.1:{daemon_port()}{RPC_PATH}', transport=_Transport(),
        allow_none=True)


def daemon_state():
    """'running' (ours, same key), 'absent' (port free) or 'foreign' (port held otherwise)."""
    try:
        with _proxy() as proxy:
            key = proxy.system.key()
    except ConnectionRefusedError:
        return 'absent'
    except (OSError, xmlrpc.client.Error):
        return 'foreign'
    return 'running' if key == daemon_key() else 'foreign'


def is_daemon_running():
    return daemon_state() == 'running'


def _wait(predicate, timeout):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_PERIOD)
    return True


def spawn_daemon(wait=False):
    """Start a daemon for this domain, detached; with `wait`, True once it answers."""
    command = [sys.executable, '-m', 'cyl_arm_ros2.daemon',
               '--rmw-implementation', rclpy.get_rmw_implementation_identifier(),
               '--ros-domain-id', str(domain_id())]
    # its own session, no terminal and no inherited pipes: it outlives the command
    subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True,
                     cwd='/')
    return _wait(is_daemon_running, START_TIMEOUT) if wait else True


def shutdown_daemon():
    """Ask the daemon to stop; True once its port is free."""
    try:
        with _proxy() as proxy:
            proxy.system.shutdown()
    except (OSError, xmlrpc.client.Error):
        pass
    return _wait(lambda: daemon_state() == 'absent', STOP_TIMEOUT)


def endpoint_info_to_dict(info):
    """A TopicEndpointInfo as XML-RPC can carry it (see endpoint_info_from_dict)."""
    qos = info.qos_profile
    profile = {'history': int(qos.history), 'depth': qos.depth,
               'reliability': int(qos.reliability), 'durability': int(qos.durability),
               'liveliness': int(qos.liveliness),
               'avoid_ros_namespace_conventions': qos.avoid_ros_namespace_conventions}
    profile.update({field: str(getattr(qos, field).nanoseconds) for field in DURATION_FIELDS})
    return {'node_name': info.node_name, 'node_namespace': info.node_namespace,
            'topic_type': info.topic_type,
            'topic_type_hash': {'version': info.topic_type_hash.version,
                                'value': xmlrpc.client.Binary(info.topic_type_hash.value)},
            'endpoint_type': int(info.endpoint_type), 'endpoint_gid': list(info.endpoint_gid),
            'qos_profile': profile}


def endpoint_info_from_dict(fields):
    fields = dict(fields)
    profile = dict(fields['qos_profile'])
    for field in DURATION_FIELDS:
        profile[field] = Duration(nanoseconds=int(profile[field]))
    fields['qos_profile'] = profile
    type_hash = dict(fields['topic_type_hash'])
    type_hash['value'] = bytes(type_hash['value'].data)
    fields['topic_type_hash'] = type_hash
    return TopicEndpointInfo(**fields)


class DaemonNode:
    """The daemon's node, as a command sees it: the graph getters of an rclpy node."""

    def __init__(self):
        self._proxy = _proxy()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc_value, traceback):
        self._proxy('close')()

    def __getattr__(self, name):
        remote = getattr(self._proxy, name)
        return lambda *args: _from_wire(remote(*args))

    def get_publishers_info_by_topic(self, topic_name):
        return [endpoint_info_from_dict(i)
                for i in self._proxy.get_publishers_info_by_topic(topic_name)]

    def get_subscriptions_info_by_topic(self, topic_name):
        return [endpoint_info_from_dict(i)
                for i in self._proxy.get_subscriptions_info_by_topic(topic_name)]

    def spin_for(self, seconds):
        """Nothing to serve here: the daemon's node discovers on its own; just wait."""
        time.sleep(max(0.0, seconds))

    def wait_for(self, predicate, timeout):
        """Ask until `predicate()` is true or `timeout` seconds pass; returns its last value."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline:
                return value
            time.sleep(POLL_PERIOD)


def _from_wire(value):
    """XML-RPC turns tuples into lists; the graph getters return lists of tuples."""
    if isinstance(value, list):
        return [tuple(item) if isinstance(item, list) else item for item in value]
    return value
