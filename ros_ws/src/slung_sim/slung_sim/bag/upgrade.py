"""Bags recorded with an older definition of a project message (WallForce contracts 1
and 2, LoadState 1, DivergenceStatus before its version 2).

A bag embeds the definitions it was written with. :func:`outdated_definitions` finds
the project types whose embedded definition is not the installed one;
:func:`typestore_for_bag` decodes those with the bag's own definition (the reader), and
:class:`MessageUpgrade` turns one such message into the installed definition (the
player), so live subscribers, which know only the installed one, decode it. A field
the old definition lacks gets its documented "not given" value: NaN for a float, 0 for
an integer, '' for a string, an empty sequence (a version-2 WallForce played today has
its vertical force, drag and pitch moment NaN). The contract changes: docs/interfaces.md.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from slung_sim.bag.typestore import project_typestore
from slung_sim.errors import SlungSimError

_FLOAT_TYPES = frozenset({'float32', 'float64'})
_STRING_TYPES = frozenset({'string', 'wstring'})
#: The numpy dtype of a sequence of each ROS number type whose name numpy does not know.
_NUMPY_TYPES: dict[str, str] = {'byte': 'uint8', 'octet': 'uint8', 'char': 'uint8',
                                'bool': 'bool'}


def _parsed(msgtype: str, msgdef: str) -> dict[str, Any]:
    try:
        return dict(get_types_from_msg(msgdef, msgtype))
    except Exception as exc:  # rosbags raises its own parser errors
        raise SlungSimError(f'message type {msgtype!r}: the embedded definition does not '
                            f'parse: {exc}') from exc


def outdated_definitions(embedded: Mapping[str, str],
                         store: Typestore | None = None) -> dict[str, str]:
    """``{msgtype: embedded definition}`` for each type the store knows differently.

    Parameters
    ----------
    embedded
        ``{msgtype: ros2msg definition}`` as a bag embeds them (empty ones are skipped).
    store
        The installed definitions; the project typestore by default.
    """
    installed = store if store is not None else project_typestore()
    outdated: dict[str, str] = {}
    for msgtype, msgdef in embedded.items():
        if msgtype not in installed.fielddefs or not msgdef.strip():
            continue
        if _parsed(msgtype, msgdef)[msgtype][1] != installed.fielddefs[msgtype][1]:
            outdated[msgtype] = msgdef
    return outdated


def typestore_for_bag(outdated: Mapping[str, str],
                      store: Typestore | None = None) -> Typestore:
    """A typestore with the bag's own definitions of the ``outdated`` types and the
    installed ones of every other type."""
    installed = store if store is not None else project_typestore()
    bag_store = get_typestore(Stores.ROS2_JAZZY)
    own = {name: definition for name, definition in installed.fielddefs.items()
           if name not in outdated and name not in bag_store.fielddefs}
    bag_store.register(own)
    for msgtype, msgdef in outdated.items():
        types = _parsed(msgtype, msgdef)
        bag_store.register({name: definition for name, definition in types.items()
                            if name == msgtype or name not in bag_store.fielddefs})
    return bag_store


def _not_given(field_type: tuple[Any, Any], store: Typestore) -> Any:
    """The documented "not given" value of a field the old definition lacks."""
    node_type, detail = field_type
    kind = getattr(node_type, 'name', str(node_type))
    if kind == 'BASE':
        name = detail[0]
        if name in _FLOAT_TYPES:
            return math.nan
        if name in _STRING_TYPES:
            return ''
        if name == 'bool':
            return False
        return 0
    if kind == 'NAME':
        return _default_message(detail, store)
    if kind == 'SEQUENCE':
        # rosbags serializes a sequence of numbers from an array of their dtype only.
        inner_type, inner = detail[0]
        number = getattr(inner_type, 'name', '') == 'BASE' and inner[0] not in _STRING_TYPES
        return np.zeros(0, dtype=_NUMPY_TYPES.get(inner[0], inner[0])) if number else []
    raise SlungSimError(f'a new fixed-size array field ({field_type!r}) has no "not given" '
                        f'value; convert such bags by hand')


def _default_message(msgtype: str, store: Typestore) -> Any:
    _, fields = store.fielddefs[msgtype]
    values = {name: _not_given(kind, store) for name, kind in fields}
    return store.types[msgtype](**values)


class MessageUpgrade:
    """Serialized message of an old definition -> the same message, installed definition.

    Parameters
    ----------
    msgtype
        ``pkg/msg/Name``.
    old_store, new_store
        Typestores with the bag's and the installed definition of ``msgtype``.

    Raises
    ------
    SlungSimError
        When a field the two share changed its type (not an addition: no safe upgrade).
    """

    def __init__(self, msgtype: str, old_store: Typestore, new_store: Typestore) -> None:
        self.msgtype = msgtype
        self.old_store, self.new_store = old_store, new_store
        old_fields = dict(old_store.fielddefs[msgtype][1])
        new_fields = new_store.fielddefs[msgtype][1]
        changed = [name for name, kind in new_fields
                   if name in old_fields and old_fields[name] != kind]
        if changed:
            raise SlungSimError(f'{msgtype}: fields {changed} changed type between the bag\'s '
                                f'definition and the installed one; it cannot be upgraded')
        self.added = [name for name, _ in new_fields if name not in old_fields]
        self.dropped = [name for name in old_fields
                        if name not in {name for name, _ in new_fields}]
        self._new_fields = new_fields

    def __call__(self, data: bytes | memoryview) -> bytes:
        old = self.old_store.deserialize_cdr(bytes(data), self.msgtype)
        values = {name: getattr(old, name) if name not in self.added
                  else _not_given(kind, self.new_store) for name, kind in self._new_fields}
        message = self.new_store.types[self.msgtype](**values)
        return bytes(self.new_store.serialize_cdr(message, self.msgtype))
