"""Block YAML as yaml-cpp emits it for rosbag2: two-space indents, `- ` items, plain scalars.

Only what bag metadata needs: maps (insertion order), lists, str, int, bool, None.
Strings that would read back as another type, or need escaping, are double-quoted.
"""

import json
import re


_PLAIN = re.compile(r'[A-Za-z0-9_/.\-]+')
_NOT_STRING = re.compile(
    r'[-+]?(\d[\d_]*(\.\d*)?([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?|0x[0-9a-fA-F]+|0o[0-7]+'
    r'|\.inf|\.Inf|\.INF|\.nan|\.NaN|\.NAN)')
_KEYWORDS = frozenset(('true', 'false', 'yes', 'no', 'on', 'off', 'y', 'n', 'null', '~'))


def scalar(value):
    """One scalar as yaml-cpp writes it."""
    if value is None:
        return '~'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if (_PLAIN.fullmatch(text) and not _NOT_STRING.fullmatch(text)
            and text.lower() not in _KEYWORDS):
        return text
    return json.dumps(text, ensure_ascii=False)


def _is_block(value):
    return isinstance(value, (dict, list)) and len(value) > 0


def _empty(value):
    return '{}' if isinstance(value, dict) else '[]'


def _lines(value, indent):
    pad = ' ' * indent
    lines = []
    if isinstance(value, dict):
        for key, item in value.items():
            if _is_block(item):
                lines.append(f'{pad}{scalar(key)}:')
                lines.extend(_lines(item, indent + 2))
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}{scalar(key)}: {_empty(item)}')
            else:
                lines.append(f'{pad}{scalar(key)}: {scalar(item)}')
    else:
        for item in value:
            if _is_block(item):
                inner = _lines(item, indent + 2)
                inner[0] = pad + '- ' + inner[0][indent + 2:]
                lines.extend(inner)
            elif isinstance(item, (dict, list)):
                lines.append(f'{pad}- {_empty(item)}')
            else:
                lines.append(f'{pad}- {scalar(item)}')
    return lines


def dump(value):
    """The YAML document text of `value`, without a trailing newline (YAML::Dump)."""
    if not _is_block(value):
        return _empty(value) if isinstance(value, (dict, list)) else scalar(value)
    return '\n'.join(_lines(value, 0))
