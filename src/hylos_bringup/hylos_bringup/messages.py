"""ROS 2 message types by name and their complete ``ros2msg`` definitions (no rclpy).

A bag is only self-describing when every channel carries the complete message definition:
the type's own ``.msg`` text followed by the text of every type it uses, recursively,
each after a delimiter line of 80 ``=`` and ``MSG: pkg/msg/Type`` (the rosbag2 ``ros2msg``
encoding that ``ros2 bag`` and Foxglove decode).
"""

import importlib
import os
import re
import sys
from functools import cache
from pathlib import Path

PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
DELIMITER = '=' * 80
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z_][\w/]*)')


def split_type_name(type_name: str) -> tuple[str, str]:
    """``'sensor_msgs/msg/JointState'`` (or ``'sensor_msgs/JointState'``) -> (package, name)."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'not a message type name: {type_name!r}')


def message_class(type_name: str):
    """The Python class of a message type, e.g. ``message_class('nav_msgs/msg/Path')``."""
    package, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise ValueError(f'unknown message type {type_name!r}') from None


def _prefixes(package: str) -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    try:
        module = importlib.import_module(package)
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        prefixes.append(Path(module.__file__).resolve().parents[4])
    except (ImportError, TypeError, IndexError):
        pass
    prefixes.append(Path(sys.prefix))
    return prefixes


@cache
def message_text(type_name: str) -> str:
    """The text of the installed ``.msg`` file of one type."""
    package, name = split_type_name(type_name)
    for prefix in _prefixes(package):
        path = prefix / 'share' / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path.read_text(encoding='utf-8')
    raise FileNotFoundError(f'no installed definition {package}/msg/{name}.msg')


def field_types(text: str, package: str) -> list[str]:
    """The non-primitive types a ``.msg`` text uses, as ``pkg/msg/Type``, in order."""
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0]
        match = _FIELD_TYPE.match(line)
        if not match or '=' in line:  # blank, comment or constant
            continue
        base = match.group(1)
        if base in PRIMITIVES or base.startswith(('string', 'wstring')):
            continue
        dep_package, dep_name = split_type_name(base) if '/' in base else (package, base)
        dep = f'{dep_package}/msg/{dep_name}'
        if dep not in found:
            found.append(dep)
    return found


@cache
def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition: the type's text, then each dependency once."""
    package, name = split_type_name(type_name)
    root = f'{package}/msg/{name}'
    order, pending = [], [root]
    while pending:
        current = pending.pop(0)
        if current in order:
            continue
        order.append(current)
        pending.extend(field_types(message_text(current), split_type_name(current)[0]))
    parts = [message_text(root).rstrip('\n')]
    for dep in order[1:]:
        parts.append(f'{DELIMITER}\nMSG: {dep}\n{message_text(dep).rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'
