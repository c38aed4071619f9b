"""Parameters of remote nodes through their parameter services, as ros2param shows them."""

import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
import rclpy
from rclpy.parameter import get_parameter_value
from rclpy.parameter import PARAMETER_SEPARATOR_STRING
from rclpy.parameter_client import AsyncParameterClient
import yaml

from cyl_arm_ros2.api import node as graph


# seconds for the command's own node to discover the parameter services of a node the
# graph has: Fast DDS may wait for the next periodic announcement, 3 s later
SERVICE_WAIT = 10.0
CALL_TIMEOUT = 10.0  # seconds for an answer once they are there
# A server whose response writer has not yet matched the client's reader drops the response
# ("failed to send response (timeout)" on its side; seen with Fast DDS on a loaded host), so
# a request without an answer after this long is sent again (every parameter call is
# idempotent: a repeated set sets the same values).
RESEND_AFTER = 2.0

TYPE_STRINGS = {
    ParameterType.PARAMETER_BOOL: 'boolean',
    ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double',
    ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
    ParameterType.PARAMETER_BOOL_ARRAY: 'boolean array',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
    ParameterType.PARAMETER_STRING_ARRAY: 'string array',
    ParameterType.PARAMETER_NOT_SET: 'not set',
}


def add_node_arguments(parser, *, node_optional=False):
    """NODE, --include-hidden-nodes and --timeout, as every ros2param verb has them.

    The verbs poll for the node for `--spin-time` + `--timeout` seconds (ros2param spins
    `--spin-time` for discovery, then waits `--timeout` for the node).
    """
    graph.add_arguments(parser)
    parser.add_argument(
        'node_name', nargs='?' if node_optional else None, help='Name of the ROS node')
    parser.add_argument(
        '--include-hidden-nodes', action='store_true', help='Consider hidden nodes as well')
    parser.add_argument(
        '--timeout', metavar='N', type=int, default=1,
        help='Wait for N seconds until node becomes available (default %(default)s sec)')


def find_node(node, args):
    """The absolute name of `args.node_name` once it is in the graph, None if it is not.

    Asked of the daemon first, then of the command's own `node`. ros2param waits
    `--timeout` seconds on a daemon that already knows the graph; with no daemon, discovery
    itself can take longer, so the wait is at least the discovery grace.
    """
    name = graph.absolute_node_name(args.node_name)
    timeout = args.spin_time + max(args.timeout, graph.DISCOVERY_GRACE)
    if graph.ask_daemon_first(
            args, node, lambda n: name in graph.node_names(n, args.include_hidden_nodes),
            timeout):
        return name
    return None


class ParameterClient:
    """rclpy's AsyncParameterClient with bounded waits and ros2param's error texts."""

    def __init__(self, node, node_name):
        self.node = node
        self.node_name = node_name
        self.client = AsyncParameterClient(node.node, node_name)
        if not node.wait_for(self.client.services_are_ready, SERVICE_WAIT):
            raise RuntimeError('Could not reach parameter services')

    def _result(self, send):
        """The response to the request that `send()` makes (it returns the future), sent
        again every RESEND_AFTER seconds while none answered, for CALL_TIMEOUT at most."""
        futures = []
        deadline = time.monotonic() + CALL_TIMEOUT
        error = 'timed out'
        while time.monotonic() < deadline and error == 'timed out':
            futures.append(send())
            resend_at = min(deadline, time.monotonic() + RESEND_AFTER)
            while time.monotonic() < resend_at:
                done = [future for future in futures if future.done()]
                if done:
                    response = done[0].result()
                    if response is not None:
                        return response
                    error = done[0].exception()
                    break
                rclpy.spin_once(self.node.node, timeout_sec=0.05)
        raise RuntimeError(
            f"Exception while calling service of node '{self.node_name}': {error}")

    def list(self, prefixes=None):
        return self._result(lambda: self.client.list_parameters(prefixes=prefixes)).result.names

    def get(self, names):
        return self._result(lambda: self.client.get_parameters(names)).values

    def set(self, parameters):
        return self._result(lambda: self.client.set_parameters(parameters)).results

    def describe(self, names):
        return self._result(lambda: self.client.describe_parameters(names)).descriptors


def value_and_label(pvalue):
    """What `ros2 param get` prints for a ParameterValue: (label, value or None)."""
    kind = pvalue.type
    if kind == ParameterType.PARAMETER_BOOL:
        return 'Boolean value is:', pvalue.bool_value
    if kind == ParameterType.PARAMETER_INTEGER:
        return 'Integer value is:', pvalue.integer_value
    if kind == ParameterType.PARAMETER_DOUBLE:
        return 'Double value is:', pvalue.double_value
    if kind == ParameterType.PARAMETER_STRING:
        return 'String value is:', pvalue.string_value
    if kind == ParameterType.PARAMETER_BYTE_ARRAY:
        return 'Byte values are:', list(pvalue.byte_array_value)
    if kind == ParameterType.PARAMETER_BOOL_ARRAY:
        return 'Boolean values are:', list(pvalue.bool_array_value)
    if kind == ParameterType.PARAMETER_INTEGER_ARRAY:
        return 'Integer values are:', pvalue.integer_array_value.tolist()
    if kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return 'Double values are:', pvalue.double_array_value.tolist()
    if kind == ParameterType.PARAMETER_STRING_ARRAY:
        return 'String values are:', list(pvalue.string_array_value)
    if kind == ParameterType.PARAMETER_NOT_SET:
        return 'Parameter not set.', None
    raise RuntimeError(f"Unknown parameter type '{kind}'")


def parameter_msg(name, value_text):
    """A Parameter from the command line: the value is typed by YAML, as ros2param does."""
    return ParameterMsg(name=name, value=get_parameter_value(value_text))


def value_from_yaml(value):
    """A ParameterValue from a value parsed out of a parameter file, keeping its YAML type."""
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    if isinstance(value, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    if isinstance(value, list):
        for kind, field, element in (
                (ParameterType.PARAMETER_BOOL_ARRAY, 'bool_array_value', bool),
                (ParameterType.PARAMETER_INTEGER_ARRAY, 'integer_array_value', int),
                (ParameterType.PARAMETER_DOUBLE_ARRAY, 'double_array_value', float),
                (ParameterType.PARAMETER_STRING_ARRAY, 'string_array_value', str)):
            # bool is an int in Python: integer arrays must not hold booleans
            if all(isinstance(v, element) and (element is bool or not isinstance(v, bool))
                   for v in value):
                return ParameterValue(type=kind, **{field: value})
    return get_parameter_value(str(value))


def flatten(parameters, prefix=''):
    """Nested maps of a parameter file -> {dotted name: value}."""
    flat = {}
    for key, value in parameters.items():
        name = prefix + str(key)
        if isinstance(value, dict):
            flat.update(flatten(value, name + PARAMETER_SEPARATOR_STRING))
        else:
            flat[name] = value
    return flat


def parameters_from_file(path, node_name, use_wildcard):
    """The Parameters a file gives `node_name`: `/**` first (if used), then its own key."""
    with open(path, 'r', encoding='utf-8') as stream:
        content = yaml.safe_load(stream)
    if not isinstance(content, dict):
        raise RuntimeError(f"'{path}' is not a valid ROS parameter file")
    keys = []
    if use_wildcard and '/**' in content:
        keys.append('/**')
    keys += [key for key in content if key in (node_name, node_name.lstrip('/'))]
    if not keys:
        raise RuntimeError(f'Param file does not contain parameters for {node_name}, '
                           f'only for nodes: {list(content.keys())}')
    values = {}
    for key in keys:
        section = content[key]
        if not isinstance(section, dict) or 'ros__parameters' not in section:
            raise RuntimeError(f'YAML file is not a valid ROS parameter file for node {key}')
        values.update(flatten(section['ros__parameters'] or {}))
    return [ParameterMsg(name=name, value=value_from_yaml(value))
            for name, value in values.items()]


def nest(parameters):
    """{dotted name: value} -> nested maps, as a parameter file holds them."""
    nested = {}
    for name, value in parameters.items():
        level = nested
        *parents, leaf = name.split(PARAMETER_SEPARATOR_STRING)
        for parent in parents:
            level = level.setdefault(parent, {})
        level[leaf] = value
    return nested
