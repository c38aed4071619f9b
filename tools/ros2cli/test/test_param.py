"""`ros2 param` against a live node with typed, ranged and guarded parameters."""

import sys

from cli_runner import LIST_SPIN
from cli_runner import NODE_TIMEOUT
import graph_nodes
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rclpy.parameter import Parameter
import yaml

from cyl_arm_ros2.api.params import value_and_label


def test_get_prints_type_and_value(graph, ros2_many):
    double, array, missing, no_node, hidden = ros2_many([
        ('param', 'get', '/gains', 'gain', *NODE_TIMEOUT),
        ('param', 'get', 'gains', 'weights', *NODE_TIMEOUT),
        ('param', 'get', '/gains', 'no_such_parameter', *NODE_TIMEOUT),
        ('param', 'get', '/no_such_node', 'gain', '--spin-time', '0.1', '--timeout', '0'),
        ('param', 'get', '/gains', 'label', '--hide-type', *NODE_TIMEOUT),
    ])
    assert (double.returncode, double.stdout) == (0, 'Double value is: 2.5\n')
    assert array.stdout == 'Double values are: [1.0, 2.0, 3.5]\n'
    assert (missing.returncode, missing.stdout, missing.stderr) == (1, '', 'Parameter not set\n')
    assert (no_node.returncode, no_node.stderr) == (1, 'Node not found\n')
    assert hidden.stdout == 'fast\n'


def test_value_labels_of_every_type():
    def label(**fields):
        kind, value = value_and_label(ParameterValue(**fields))
        return f'{kind} {value}' if value is not None else kind
    assert label(type=ParameterType.PARAMETER_BOOL, bool_value=True) == 'Boolean value is: True'
    assert label(type=ParameterType.PARAMETER_INTEGER, integer_value=3) == 'Integer value is: 3'
    assert label(type=ParameterType.PARAMETER_STRING, string_value='x') == 'String value is: x'
    assert label(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                 integer_array_value=[1, 2]) == 'Integer values are: [1, 2]'
    assert label(type=ParameterType.PARAMETER_STRING_ARRAY,
                 string_array_value=['a']) == "String values are: ['a']"
    assert label(type=ParameterType.PARAMETER_NOT_SET) == 'Parameter not set.'


def test_set_reports_the_node_answer_and_keeps_refused_values(graph, ros2_many):
    refused, wrong_type, out_of_range, read_only = ros2_many([
        ('param', 'set', '/gains', 'gain', '-1.0', *NODE_TIMEOUT),
        ('param', 'set', '/gains', 'gain', '5', *NODE_TIMEOUT),
        ('param', 'set', '/gains', 'gain', '200.0', *NODE_TIMEOUT),
        ('param', 'set', '/gains', 'mode', 'realtime', *NODE_TIMEOUT),
    ])
    # a refusal is printed on stderr with the node's reason; the exit code stays 0
    assert (refused.returncode, refused.stdout, refused.stderr) == (
        0, '', 'Setting parameter failed: gain must be >= 0, got -1.0\n')
    assert wrong_type.stderr == ("Setting parameter failed: Wrong parameter type, expected "
                                 "'Type.DOUBLE' got 'Type.INTEGER'\n")
    assert out_of_range.stderr == (
        'Setting parameter failed: Parameter gain out of range Min: -100.0, Max: 100.0, '
        'value: 200.0\n')
    assert read_only.stderr == (
        'Setting parameter failed: Trying to set a read-only parameter: mode.\n')
    assert graph.gains.get_parameter('gain').value == 2.5
    assert graph.gains.get_parameter('mode').value == 'lockstep'


def test_set_then_get(graph, ros2, ros2_many):
    result = ros2('param', 'set', '/gains', 'gain', '7.25', *NODE_TIMEOUT)
    assert (result.returncode, result.stdout) == (0, 'Set parameter successful\n')
    assert graph.gains.get_parameter('gain').value == 7.25
    # a refused set and a get at once: the get answers 7.25 whichever comes first
    refused, got = ros2_many([('param', 'set', '/gains', 'gain', '-3.0', *NODE_TIMEOUT),
                              ('param', 'get', '/gains', 'gain', *NODE_TIMEOUT)])
    assert refused.stderr.startswith('Setting parameter failed: gain must be >= 0')
    assert got.stdout == 'Double value is: 7.25\n'
    assert graph.gains.get_parameter('gain').value == 7.25


def test_list_and_describe(graph, ros2_many):
    listing, every_node, typed, described = ros2_many([
        ('param', 'list', '/gains', *NODE_TIMEOUT),
        ('param', 'list', *LIST_SPIN),
        ('param', 'list', '/gains', '--param-type', '--filter', 'ga.*', *NODE_TIMEOUT),
        ('param', 'describe', '/gains', 'gain', 'mode', *NODE_TIMEOUT),
    ])
    assert listing.stdout == ''.join(f'  {name}\n' for name in [
        'count', 'enabled', 'fuzzy.phi_s', 'gain', 'label', 'mode',
        'start_type_description_service', 'use_sim_time', 'weights'])
    # without a node: each node's name, then its parameters
    assert every_node.stdout == '/gains:\n' + listing.stdout + ''.join(
        f'{node}:\n  start_type_description_service\n  use_sim_time\n'
        for node in ('/joints', '/resetter'))
    assert typed.stdout == '  gain (type: double)\n'
    assert described.stdout == (
        'Parameter name: gain\n'
        '  Type: double\n'
        '  Description: A gain that must not be negative\n'
        '  Constraints:\n'
        '    Min value: -100.0\n'
        '    Max value: 100.0\n'
        'Parameter name: mode\n'
        '  Type: string\n'
        '  Constraints:\n'
        '    Read only: true\n')


DUMP = """\
/dumped/gains:
  ros__parameters:
    count: 3
    enabled: true
    fuzzy:
      phi_s: 0.05
    gain: 0.125
    label: fast
    mode: lockstep
    start_type_description_service: true
    use_sim_time: false
    weights:
    - 1.0
    - 2.0
    - 3.5

"""


def test_dump_loads_back_with_params_file(graph, ros2, ros2_many, processes, tmp_path):
    node = graph.add('gains', namespace='/dumped')
    node.set_parameters([Parameter('gain', value=0.125)])
    result = ros2('param', 'dump', '/dumped/gains', *NODE_TIMEOUT)
    assert (result.returncode, result.stdout) == (0, DUMP)
    path = tmp_path / 'gains.yaml'
    path.write_text(result.stdout)
    graph.remove(node)
    # the same node, started anew with the dumped file, has the dumped values
    restored = processes.start([
        sys.executable, graph_nodes.__file__, 'gains',
        '--ros-args', '-r', '__ns:=/dumped', '--params-file', str(path)])
    for line in restored.stdout:  # the node prints 'ready' once it spins
        if line == 'ready\n':
            break
    got, dumped = ros2_many([('param', 'get', '/dumped/gains', 'gain', *NODE_TIMEOUT),
                             ('param', 'dump', '/dumped/gains', *NODE_TIMEOUT)])
    assert got.stdout == 'Double value is: 0.125\n'
    assert yaml.safe_load(dumped.stdout) == yaml.safe_load(DUMP)


def test_load_sets_each_parameter_and_reports_refusals(graph, ros2_many, tmp_path):
    path = tmp_path / 'gains.yaml'
    path.write_text(yaml.dump({
        '/**': {'ros__parameters': {'label': 'slow'}},
        '/gains': {'ros__parameters': {'gain': 1e-05, 'fuzzy': {'phi_s': 0.5},
                                       'weights': [4.0, 5.0], 'mode': 'realtime'}},
        '/other_node': {'ros__parameters': {'count': 99}}}))
    # with and without the wildcard section at once: both set the same values but `label`
    result, without_wildcard = ros2_many([
        ('param', 'load', '/gains', str(path), *NODE_TIMEOUT),
        ('param', 'load', '/gains', str(path), '--no-use-wildcard', *NODE_TIMEOUT)])
    assert result.returncode == 0
    assert result.stdout == ''.join(f'Set parameter {name} successful\n' for name in [
        'label', 'fuzzy.phi_s', 'gain', 'weights'])
    assert result.stderr == (
        'Set parameter mode failed: Trying to set a read-only parameter: mode.\n')
    values = {p.name: p.value for p in graph.gains.get_parameters(
        ['label', 'gain', 'fuzzy.phi_s', 'weights', 'count'])}
    assert list(values.pop('weights')) == [4.0, 5.0]
    # a double stays a double (1e-05 is no string), other nodes' sections are not applied
    assert values == {'label': 'slow', 'gain': 1e-05, 'fuzzy.phi_s': 0.5, 'count': 3}
    assert without_wildcard.returncode == 0
    assert 'label' not in without_wildcard.stdout
