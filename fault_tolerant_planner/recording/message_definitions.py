"""
Message definitions (MCAP schemas) built from installed ROS 2 interface files.

The text is laid out the way rosbag2's ``LocalMessageDefinitionSource`` lays it out for the
``ros2msg`` schema encoding: the root type's ``.msg`` text, then, depth first and in sorted
order, each dependency exactly once, introduced by a line of 80 ``=`` and ``MSG: pkg/Type``.
When a type has no ``.msg`` file but an ``.idl`` one, the ``ros2idl`` layout is used (every
part introduced by ``IDL: pkg/msg/Type``), as rosbag2 does.

Pure Python: files are found through ``ament_index_python``; nothing here imports rclpy.
"""

from dataclasses import dataclass
import functools
import os
import re
from typing import Callable, List, Optional, Set, Tuple

from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

DELIMITER_LINE = '=' * 80

ENCODING_MSG = 'ros2msg'
ENCODING_IDL = 'ros2idl'
ENCODING_UNKNOWN = 'unknown'

PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})

# Short names that resolve to a fixed package whatever the package of the referring file.
_SPECIAL_TYPES = {
    'Header': 'std_msgs/Header',
    'time': 'builtin_interfaces/Time',
    'duration': 'builtin_interfaces/Duration',
}

_MAX_DEPTH = 50

_TYPE_NAME_RE = re.compile(
    r'^([A-Za-z][A-Za-z0-9_]*)/(?:(msg|srv|action)/)?([A-Za-z][A-Za-z0-9_]*)$')
# A field type token: base name, optional string bound, optional array suffix.
_FIELD_TYPE_RE = re.compile(
    r'^(?P<base>[A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*){0,2})'
    r'(?:<=(?P<bound>\d+))?'
    r'(?:\[(?P<array>(?:<=)?\d*)\])?$')
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([A-Za-z0-9_/]+)\.idl(?:"|>)')


class MessageDefinitionError(LookupError):
    """A message definition could not be found or parsed."""


@dataclass(frozen=True)
class MessageDefinition:
    """
    A schema for one message type.

    :ivar type_name: the ROS type, ``pkg/msg/Type``.
    :ivar encoding: ``ros2msg``, ``ros2idl``, or ``unknown`` (text empty) when no definition
        was found.
    :ivar text: the full schema text, dependencies included.
    :ivar error: why no definition was found (empty when one was).
    """

    type_name: str
    encoding: str
    text: str
    error: str = ''


def split_type_name(type_name: str) -> Tuple[str, str, str]:
    """
    Split ``pkg/msg/Type`` (or ``pkg/Type``) into ``(pkg, 'msg', Type)``.

    :raises MessageDefinitionError: the name is not of that form.
    """
    match = _TYPE_NAME_RE.match(type_name.strip())
    if match is None:
        raise MessageDefinitionError(
            f'type name {type_name!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2) or 'msg', match.group(3)


def normalize_dependency(type_token: str, package: str) -> Optional[str]:
    """
    Return the ``pkg/Type`` a field type token refers to, or None for a builtin type.

    :param type_token: the type as written in a ``.msg`` field, e.g. ``Header``,
        ``string<=8[<=3]``, ``geometry_msgs/Point[]``, ``KeyValue[4]``.
    :param package: the package of the file the field comes from (for short names).
    :raises MessageDefinitionError: the token is not a valid field type.
    """
    match = _FIELD_TYPE_RE.match(type_token)
    if match is None:
        raise MessageDefinitionError(f'field type {type_token!r} not understood')
    base = match.group('base')
    if match.group('bound') is not None and base not in ('string', 'wstring'):
        raise MessageDefinitionError(f'only strings can be bounded: {type_token!r}')
    if base in PRIMITIVE_TYPES:
        return None
    if base in _SPECIAL_TYPES:
        return _SPECIAL_TYPES[base]
    parts = base.split('/')
    if len(parts) == 1:
        return f'{package}/{parts[0]}'
    if len(parts) == 3:
        if parts[1] != 'msg':
            raise MessageDefinitionError(f'field type {type_token!r} is not a message')
        return f'{parts[0]}/{parts[2]}'
    return base


def parse_msg_dependencies(text: str, package: str) -> List[str]:
    """
    List (sorted, unique) the ``pkg/Type`` names the fields of a ``.msg`` text refer to.

    Comments, blank lines, constants (``TYPE NAME=VALUE``) and the ``---`` separators of
    services and actions are handled; constants are always of builtin types.

    :raises MessageDefinitionError: a line does not parse as a field or a constant.
    """
    dependencies: Set[str] = set()
    for number, raw_line in enumerate(text.splitlines(), start=1):
        line = raw_line.strip()
        if not line or line.startswith('#') or line == '---':
            continue
        tokens = line.split(None, 1)
        if len(tokens) < 2:
            raise MessageDefinitionError(f'line {number} {raw_line!r} has no field name')
        try:
            dependency = normalize_dependency(tokens[0], package)
        except MessageDefinitionError as error:
            raise MessageDefinitionError(f'line {number}: {error}') from None
        if dependency is not None:
            dependencies.add(dependency)
    return sorted(dependencies)


def _interface_path(package: str, kind: str, name: str, extension: str) -> str:
    try:
        share = get_package_share_directory(package)
    except (PackageNotFoundError, ValueError, LookupError) as error:
        raise MessageDefinitionError(f'package {package!r} not found: {error}') from None
    return os.path.join(share, kind, name + extension)


@functools.lru_cache(maxsize=512)
def load_interface_text(package: str, kind: str, name: str, extension: str = '.msg') -> str:
    """
    Return the text of ``<share of package>/<kind>/<name><extension>``.

    :raises MessageDefinitionError: the package or the file does not exist.
    """
    path = _interface_path(package, kind, name, extension)
    try:
        with open(path, encoding='utf-8') as stream:
            return stream.read()
    except OSError as error:
        raise MessageDefinitionError(f'cannot read {path}: {error.strerror}') from None


def _append_recursive(
    text: str, dependencies: List[str], seen: Set[str], depth: int,
    load: Callable[[str], Tuple[str, List[str]]], header: Callable[[str], str],
) -> str:
    if depth <= 0:
        raise MessageDefinitionError('maximum nesting depth reached resolving dependencies')
    result = text
    for dependency in dependencies:
        if dependency in seen:
            continue
        seen.add(dependency)
        dependency_text, nested = load(dependency)
        result += '\n' + header(dependency)
        result += _append_recursive(dependency_text, nested, seen, depth - 1, load, header)
    return result


def _load_msg(type_name: str) -> Tuple[str, List[str]]:
    package, kind, name = split_type_name(type_name)
    text = load_interface_text(package, kind, name, '.msg')
    return text, parse_msg_dependencies(text, package)


def _load_idl(type_name: str) -> Tuple[str, List[str]]:
    package, kind, name = split_type_name(type_name)
    text = load_interface_text(package, kind, name, '.idl')
    return text, sorted(set(_IDL_INCLUDE_RE.findall(text)))


def build_msg_schema_text(type_name: str) -> str:
    """
    Build the ``ros2msg`` schema text of ``pkg/msg/Type`` from the installed ``.msg`` files.

    :raises MessageDefinitionError: a ``.msg`` file of the type or of a dependency is missing, or
        does not parse.
    """
    split_type_name(type_name)
    text, dependencies = _load_msg(type_name)
    return _append_recursive(
        text, dependencies, set(), _MAX_DEPTH, _load_msg,
        lambda name: f'{DELIMITER_LINE}\nMSG: {name}\n')


def build_idl_schema_text(type_name: str) -> str:
    """
    Build the ``ros2idl`` schema text of ``pkg/msg/Type`` from the installed ``.idl`` files.

    :raises MessageDefinitionError: an ``.idl`` file is missing.
    """
    package, kind, name = split_type_name(type_name)
    root = f'{package}/{kind}/{name}'
    text, dependencies = _load_idl(root)
    header = functools.partial('{0}\nIDL: {1}\n'.format, DELIMITER_LINE)
    return header(root) + _append_recursive(
        text, dependencies, {root}, _MAX_DEPTH, _load_idl, header)


@functools.lru_cache(maxsize=256)
def get_message_definition(type_name: str) -> MessageDefinition:
    """
    Return the schema of ``pkg/msg/Type``; never raises.

    ``.msg`` files are preferred; when the root type has none, ``.idl`` files are used. When
    neither is found the definition has encoding ``unknown`` and empty text, which is what
    rosbag2 stores in that case, and ``error`` says why.
    """
    try:
        return MessageDefinition(type_name, ENCODING_MSG, build_msg_schema_text(type_name))
    except MessageDefinitionError as msg_error:
        try:
            return MessageDefinition(type_name, ENCODING_IDL, build_idl_schema_text(type_name))
        except MessageDefinitionError:
            return MessageDefinition(type_name, ENCODING_UNKNOWN, '', str(msg_error))
