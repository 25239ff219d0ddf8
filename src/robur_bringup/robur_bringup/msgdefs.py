"""Message definitions and type hashes of installed interfaces, as rosbag2 stores them.

Found through the ament index: ``share/<pkg>/msg/<Type>.msg`` (definition text) and
``share/<pkg>/msg/<Type>.json`` (type description with its ``RIHS01_`` hash).
"""
import functools
import importlib
import json
import os
import re

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

SEPARATOR = '=' * 80
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z][\w/]*)')


class DefinitionNotFound(LookupError):
    """The type's package or its .msg/.json file is not installed."""


def split_type(type_name: str):
    """'pkg/msg/Type' -> ('pkg', 'Type'); raises ValueError for anything else."""
    parts = type_name.split('/')
    if len(parts) != 3 or parts[1] != 'msg' or not all(parts):
        raise ValueError(f'not a message type name (pkg/msg/Type): {type_name!r}')
    return parts[0], parts[2]


def _interface_file(type_name: str, suffix: str) -> str:
    pkg, name = split_type(type_name)
    try:
        share = get_package_share_directory(pkg)
    except PackageNotFoundError:
        raise DefinitionNotFound(f'package {pkg!r} of {type_name} is not installed') from None
    path = os.path.join(share, 'msg', name + suffix)
    if not os.path.isfile(path):
        raise DefinitionNotFound(f'{path} not found for {type_name}')
    return path


@functools.lru_cache(maxsize=None)
def own_definition(type_name: str) -> str:
    """The text of the type's own .msg file."""
    with open(_interface_file(type_name, '.msg'), encoding='utf-8') as f:
        return f.read()


def nested_types(type_name: str, text: str):
    """The message types that the fields of ``text`` (the definition of ``type_name``) use.

    Constants are always primitive, so only field lines can name a message type.
    """
    pkg, _ = split_type(type_name)
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0]
        match = _FIELD_TYPE.match(line)
        if not match:
            continue
        base = re.sub(r'(\[.*|<=.*)$', '', match.group(1))
        if base in _PRIMITIVES:
            continue
        if base == 'Header':
            found.append('std_msgs/msg/Header')
        elif '/' in base:
            dep_pkg, dep_name = base.split('/')[0], base.split('/')[-1]
            found.append(f'{dep_pkg}/msg/{dep_name}')
        else:
            found.append(f'{pkg}/msg/{base}')
    return found


@functools.lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """rosbag2's ``ros2msg`` schema: own text, then each nested type once (depth first).

    Every nested definition is preceded by a line of 80 ``=`` and ``MSG: pkg/msg/Type``
    (rosbag2 ``docs/message_definition_encoding.md``).
    """
    parts = [own_definition(type_name).rstrip('\n')]
    seen = {type_name}
    stack = list(reversed(nested_types(type_name, own_definition(type_name))))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        text = own_definition(dep)
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        stack.extend(reversed(nested_types(dep, text)))
    return '\n'.join(parts) + '\n'


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_<sha256>`` hash from the installed type description."""
    with open(_interface_file(type_name, '.json'), encoding='utf-8') as f:
        description = json.load(f)
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == type_name:
            return entry['hash_string']
    raise DefinitionNotFound(f'no type hash for {type_name} in its .json description')


def message_class(type_name: str):
    """The Python class of 'pkg/msg/Type' (rosidl_runtime_py is not in the pip install)."""
    pkg, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise DefinitionNotFound(f'no Python message class for {type_name}') from None
