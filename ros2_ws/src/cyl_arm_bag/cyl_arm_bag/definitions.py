"""Message definitions and type hashes of installed ROS 2 message types.

rosbag2 stores, per type, the full `ros2msg` text: the type's own `.msg` file verbatim, then
each dependency once, depth first, in sorted order, each preceded by a newline, a line of 80
`=` and `MSG: pkg/Type` (as the field spells it; a bare name gets the package prefixed).
The RIHS01 type hash is read from the `.json` type description installed next to the `.msg`.
"""

import functools
import json
import os
import re

from ament_index_python.packages import get_package_share_directory
from ament_index_python.packages import PackageNotFoundError


SEPARATOR = '=' * 80

# `pkg/Type` or `pkg/msg/Type` (as in rosbag2's definition cache).
_TYPENAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/((?:msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$')
# The type token at the start of each field line of a `.msg` ("pkg/Bar" in "pkg/Bar[] bar").
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))


class DefinitionNotFound(LookupError):
    """No installed `.msg` file for a type."""


def split_type_name(type_name):
    """`pkg/msg/Type` or `pkg/Type` -> (pkg, namespace, Type); ValueError if not a type name."""
    match = _TYPENAME.match(type_name)
    if not match:
        raise ValueError(f"'{type_name}' is not a ROS message type name")
    return match.group(1), (match.group(2) or 'msg/').rstrip('/'), match.group(3)


def normalize_type_name(type_name):
    """The `pkg/msg/Type` spelling rosbag2 records."""
    package, namespace, name = split_type_name(type_name)
    return f'{package}/{namespace}/{name}'


def _interface_path(type_name, extension):
    package, namespace, name = split_type_name(type_name)
    try:
        share = get_package_share_directory(package)
    except PackageNotFoundError:
        raise DefinitionNotFound(type_name) from None
    path = os.path.join(share, namespace, name + extension)
    if not os.path.isfile(path):
        raise DefinitionNotFound(type_name)
    return path


@functools.lru_cache(maxsize=None)
def _msg_text(type_name):
    with open(_interface_path(type_name, '.msg'), encoding='utf-8') as stream:
        return stream.read()


def _dependencies(text, package):
    """Non-primitive field types of a `.msg` text, sorted, bare names package-qualified."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name):
    """Full `ros2msg` definition of `type_name` (raises DefinitionNotFound)."""
    seen = set()

    def append(name, depth):
        if depth <= 0:
            raise RecursionError(f'definition of {type_name} nests too deep')
        text = _msg_text(name)
        parts = [text]
        for dependency in _dependencies(text, split_type_name(name)[0]):
            if dependency not in seen:
                seen.add(dependency)
                parts.append(f'\n{SEPARATOR}\nMSG: {dependency}\n')
                parts.append(append(dependency, depth - 1))
        return ''.join(parts)

    return append(type_name, 50)


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name):
    """The `RIHS01_...` hash of an installed type, or '' if its description is not installed."""
    try:
        path = _interface_path(type_name, '.json')
        with open(path, encoding='utf-8') as stream:
            description = json.load(stream)
    except (DefinitionNotFound, OSError, ValueError):
        return ''
    wanted = normalize_type_name(type_name)
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return entry.get('hash_string', '')
    return ''


def message_class(type_name):
    """The generated Python class of `pkg/msg/Type` (rosidl_runtime_py's get_message)."""
    try:
        from rosidl_runtime_py.utilities import get_message
    except ImportError:
        import importlib
        package, namespace, name = split_type_name(type_name)
        try:
            return getattr(importlib.import_module(f'{package}.{namespace}'), name)
        except (ImportError, AttributeError):
            raise ValueError(f"The message type '{type_name}' is invalid") from None
    return get_message(normalize_type_name(type_name))


def type_name_of(message_or_class):
    """`pkg/msg/Type` of a generated message instance or class."""
    cls = message_or_class if isinstance(message_or_class, type) else type(message_or_class)
    package, namespace = cls.__module__.split('.')[:2]
    return f'{package}/{namespace}/{cls.__name__}'
