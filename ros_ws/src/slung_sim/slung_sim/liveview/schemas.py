"""Message schemas for the live view, read from the installed interface packages.

A Foxglove channel carrying CDR bytes needs its type's definition in the ``ros2msg``
schema encoding: the type's own ``.msg`` text followed by every type it depends on,
each after a separator line of ``=`` and a ``MSG: pkg/Name`` line (the format rosbag2
embeds in bags). :func:`ros2msg_schema` builds it from the ``.msg`` files the packages
install (``share/<pkg>/msg/<Name>.msg``, found through the ament index), so the
definitions are never copied by hand. :func:`leading_stamp_ns` reads a message's
header stamp straight from its CDR bytes, without deserializing it.
"""
from __future__ import annotations

import re
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from slung_sim.errors import SlungSimError

#: The separator rosbag2 and Foxglove expect between the definitions of a schema.
SEPARATOR: str = '=' * 80

#: Field types that are not messages (ROS 2 IDL primitives).
PRIMITIVE_TYPES: frozenset[str] = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))

#: The type a stamp is: a message whose first field is (or starts with) one of these
#: carries its time in its first 8 bytes of CDR payload.
TIME_TYPE: str = 'builtin_interfaces/Time'

_TYPE_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*/(?:msg/)?[A-Za-z][A-Za-z0-9_]*$')


def short_type_name(msgtype: str) -> str:
    """``pkg/Name`` for ``pkg/msg/Name`` or ``pkg/Name``.

    Raises
    ------
    SlungSimError
        If ``msgtype`` is not a message type name.
    """
    if not _TYPE_NAME.match(msgtype):
        raise SlungSimError(f'message type {msgtype!r}: expected pkg/msg/Name or pkg/Name')
    package, *_, name = msgtype.split('/')
    return f'{package}/{name}'


def full_type_name(msgtype: str) -> str:
    """``pkg/msg/Name`` for ``pkg/msg/Name`` or ``pkg/Name`` (the graph's spelling)."""
    package, name = short_type_name(msgtype).split('/')
    return f'{package}/msg/{name}'


def installed_msg_file(msgtype: str) -> Path:
    """The ``.msg`` file of ``msgtype`` in its package's installed share directory.

    Raises
    ------
    SlungSimError
        If the package is not in the ament index or installs no such file.
    """
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )
    package, name = short_type_name(msgtype).split('/')
    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError, OSError) as exc:
        # OSError: no AMENT_PREFIX_PATH (the workspace is not sourced).
        raise SlungSimError(f'message type {msgtype!r}: package {package!r} is not in '
                            f'the ament index ({exc})') from exc
    path = share / 'msg' / f'{name}.msg'
    if not path.is_file():
        raise SlungSimError(f'message type {msgtype!r}: no definition {path}')
    return path


def field_types(definition: str, package: str) -> list[str]:
    """The message types (``pkg/Name``) of the fields of one ``.msg`` text, in order.

    Constants and primitive fields are left out; array and bound suffixes are dropped;
    a bare name (``DiagnosticStatus``) is a type of the same ``package``.
    """
    types: list[str] = []
    for line in definition.splitlines():
        text = line.split('#', 1)[0].strip()
        if not text:
            continue
        tokens = text.split()
        if len(tokens) < 2 or '=' in tokens[1]:
            continue  # not a field, or a constant (constants are primitives)
        type_token = re.split(r'[\[<]', tokens[0], maxsplit=1)[0]
        if type_token in PRIMITIVE_TYPES:
            continue
        types.append(short_type_name(type_token) if '/' in type_token
                     else f'{package}/{type_token}')
    return types


def first_field_type(definition: str) -> str | None:
    """The type token of the first field of a ``.msg`` text (None for no field)."""
    for line in definition.splitlines():
        text = line.split('#', 1)[0].strip()
        tokens = text.split()
        if len(tokens) >= 2 and '=' not in tokens[1]:
            return tokens[0]
    return None


@dataclass(frozen=True)
class MessageSchema:
    """One type's schema for a Foxglove channel.

    Attributes
    ----------
    name : str
        ``pkg/msg/Name``, as the graph and foxglove_bridge spell it.
    text : str
        The ``ros2msg`` schema: the type's definition, then its dependencies.
    stamped : bool
        Whether the CDR payload starts with a ``builtin_interfaces/Time`` (a
        ``std_msgs/Header`` first, or a ``Time`` first as in ``/clock``), so that
        :func:`leading_stamp_ns` reads the message's time.
    """

    name: str
    text: str
    stamped: bool


def ros2msg_schema(msgtype: str,
                   read_definition: Callable[[str], str] | None = None) -> MessageSchema:
    """The ``ros2msg`` schema of ``msgtype`` with every dependency, each once.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Name`` or ``pkg/Name``.
    read_definition : callable, optional
        Returns the ``.msg`` text of a ``pkg/Name``; by default the installed file
        (:func:`installed_msg_file`).

    Raises
    ------
    SlungSimError
        If a definition (the type's or a dependency's) is not installed.
    """
    if read_definition is None:
        def read_definition(name: str) -> str:
            return installed_msg_file(name).read_text(encoding='utf-8')
    root = short_type_name(msgtype)
    texts: dict[str, str] = {}
    order: list[str] = []
    pending = [root]
    while pending:   # breadth first: the order rosbag2 writes
        name = pending.pop(0)
        if name in texts:
            continue
        texts[name] = read_definition(name)
        order.append(name)
        pending.extend(field_types(texts[name], name.split('/')[0]))
    parts = [texts[root].rstrip('\n')]
    for name in order[1:]:
        parts.append(f'{SEPARATOR}\nMSG: {name}\n{texts[name].rstrip(chr(10))}')
    return MessageSchema(name=full_type_name(root), text='\n'.join(parts) + '\n',
                         stamped=_starts_with_time(root, texts))


def _starts_with_time(name: str, texts: dict[str, str]) -> bool:
    """Whether the first field of ``name``, followed down, is a ``Time``."""
    seen: set[str] = set()
    while name not in seen:
        if name == TIME_TYPE:
            return True
        seen.add(name)
        first = first_field_type(texts.get(name, ''))
        if first is None or first.split('[', 1)[0] != first or first in PRIMITIVE_TYPES:
            return False  # no field, an array, or a primitive first
        name = short_type_name(first) if '/' in first else f'{name.split("/")[0]}/{first}'
    return False


#: CDR encapsulation identifiers (the payload's first two bytes) by byte order.
_CDR_LITTLE_ENDIAN: tuple[bytes, ...] = (b'\x00\x01', b'\x00\x03')
_CDR_BIG_ENDIAN: tuple[bytes, ...] = (b'\x00\x00', b'\x00\x02')


def leading_stamp_ns(data: bytes | memoryview) -> int | None:
    """The time [ns] in the first 8 bytes of a CDR payload that starts with a
    ``builtin_interfaces/Time`` (``int32 sec, uint32 nanosec``), or None when the
    payload is too short, of an unknown encapsulation, or the time is zero or negative.

    Only meaningful for a :class:`MessageSchema` with ``stamped`` set.
    """
    stamp_ns = leading_time_ns(data)
    return stamp_ns if stamp_ns is not None and stamp_ns > 0 else None


def leading_time_ns(data: bytes | memoryview) -> int | None:
    """As :func:`leading_stamp_ns`, but a time of zero is a time (a simulation's first
    state is stamped 0); None only when unreadable or negative."""
    if len(data) < 12:
        return None
    kind = bytes(data[0:2])
    if kind in _CDR_LITTLE_ENDIAN:
        sec, nanosec = struct.unpack_from('<iI', data, 4)
    elif kind in _CDR_BIG_ENDIAN:
        sec, nanosec = struct.unpack_from('>iI', data, 4)
    else:
        return None
    stamp_ns = sec * 1_000_000_000 + nanosec
    return stamp_ns if stamp_ns >= 0 else None
