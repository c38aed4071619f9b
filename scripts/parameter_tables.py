"""The parameter tables of docs/reference/nodes.md, read from what each node declares.

Each node is created in process (rclpy, a context of its own, nothing spun) with its default
parameters, and its declared parameters and descriptors are read back: name, type, default,
range and description. The tables sit between markers in the page,
`<!-- parameters:NODE:begin -->` and `<!-- parameters:NODE:end -->`.

    python scripts/parameter_tables.py            # print the tables
    python scripts/parameter_tables.py --write    # rewrite them in the page (idempotent)
    python scripts/parameter_tables.py --check    # exit 1 when the page differs

Run it in a ROS shell (`source env.sh`). tests/test_docs.py checks the page against the nodes.
"""

import argparse
import importlib
import math
import os
import re
import sys


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(ROOT, 'docs', 'reference', 'nodes.md')

# node name -> (module, class) of the Node subclass that declares its parameters
NODES = {
    'sim': ('cyl_arm_sim.sim_node', 'SimNode'),
    'smc': ('cyl_arm_smc.smc_node', 'SmcNode'),
    'smc_managed': ('cyl_arm_smc.managed_smc_node', 'ManagedSmcNode'),
    'arm_view': ('cyl_arm_sim.arm_view_node', 'ArmViewNode'),
    'optimizer': ('cyl_arm_ga.commands.optimizer_node', 'OptimizerNode'),
}
# Declared by rclpy itself on every node, not by the project.
RCLPY_PARAMETERS = {'use_sim_time', 'start_type_description_service'}

TYPE_NAMES = {0: 'unset', 1: 'bool', 2: 'integer', 3: 'double', 4: 'string', 5: 'byte[]',
              6: 'bool[]', 7: 'integer[]', 8: 'double[]', 9: 'string[]'}
HEADER = ('| name | type | default | range | read-only | meaning |\n'
          '|---|---|---|---|---|---|\n')


def format_value(value):
    """A parameter value as a user writes it after `-p name:=` (YAML)."""
    if value is None:
        return 'unset'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        items = value.tolist() if hasattr(value, 'tolist') else value
        return '[' + ', '.join(format_value(v) for v in items) + ']'
    return str(value)


def format_range(descriptor):
    ranges = list(descriptor.floating_point_range) or list(descriptor.integer_range)
    if not ranges:
        return '—'
    r = ranges[0]
    text = f'[{format_value(r.from_value)}, {format_value(r.to_value)}]'
    return text + (f' step {format_value(r.step)}' if r.step else '')


def declared_parameters(node_name):
    """(name, type, default, range, read-only, meaning) of every parameter `node_name`
    declares itself, in declaration order, from a node created in a context of its own."""
    import rclpy
    from rclpy.exceptions import ParameterUninitializedException
    module, class_name = NODES[node_name]
    node_class = getattr(importlib.import_module(module), class_name)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    try:
        node = node_class(context=context)
        try:
            names = [name for name in node.list_parameters([], 0).names
                     if name not in RCLPY_PARAMETERS]
            rows = []
            for name in names:
                descriptor = node.describe_parameter(name)
                try:
                    default = node.get_parameter(name).value
                except ParameterUninitializedException:
                    default = None
                kind = TYPE_NAMES.get(descriptor.type, str(descriptor.type))
                if descriptor.dynamic_typing:
                    kind = 'any' if default is None else f'{kind} (any)'
                rows.append((name, kind,
                             format_value(default), format_range(descriptor),
                             'yes' if descriptor.read_only else 'no',
                             descriptor.description))
            return rows
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _cell(text):
    return text.replace('|', '\\|')


def table(rows):
    lines = (f'| `{name}` | {kind} | `{_cell(default)}` | {_cell(limits)} | {read_only} '
             f'| {_cell(meaning)} |'
             for name, kind, default, limits, read_only, meaning in rows)
    return HEADER + '\n'.join(lines) + '\n'


def markers(node_name):
    return f'<!-- parameters:{node_name}:begin -->', f'<!-- parameters:{node_name}:end -->'


def with_tables(text, tables):
    """`text` with each node's table put between its markers (ValueError when absent)."""
    for node_name, body in tables.items():
        begin, end = markers(node_name)
        pattern = re.compile(re.escape(begin) + r'.*?' + re.escape(end), re.DOTALL)
        found = pattern.search(text)
        if not found:
            raise ValueError(f'{PAGE}: no markers {begin} … {end}')
        text = text[:found.start()] + f'{begin}\n{body}{end}' + text[found.end():]
    return text


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    action = parser.add_mutually_exclusive_group()
    action.add_argument('--write', action='store_true', help='rewrite the tables in the page')
    action.add_argument('--check', action='store_true', help='exit 1 when the page differs')
    args = parser.parse_args(argv)
    tables = {name: table(declared_parameters(name)) for name in NODES}
    if not (args.write or args.check):
        for name, body in tables.items():
            print(f'## {name}\n\n{body}')
        return 0
    with open(PAGE, encoding='utf-8') as stream:
        text = stream.read()
    try:
        new = with_tables(text, tables)
    except ValueError as error:
        print(error, file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f'{os.path.relpath(PAGE, ROOT)} differs from the declared parameters; '
                  'run scripts/parameter_tables.py --write', file=sys.stderr)
            return 1
        return 0
    if new != text:
        with open(PAGE, 'w', encoding='utf-8') as stream:
            stream.write(new)
    return 0


if __name__ == '__main__':
    sys.exit(main())
