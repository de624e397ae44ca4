"""Read the stamp, frame and one angle of a LoadState or TrackedAngle from raw CDR.

The monitor needs three fields of each sample; deserializing the whole message in
Python costs more than the detector's update at 1 kHz (docs/benchmarks.md). Both
messages start ``std_msgs/Header header`` then an ``uint64`` index, then
``float64 swing_angle_rad`` (LoadState has ``uint8 source`` before its index), so the
fields are at offsets fixed by the frame_id's length (XCDR1, 8-byte alignment of
64-bit fields, counted from the end of the 4-byte encapsulation header). LoadState's
``yaw_angle_rad`` is two float64 after the swing angle (past ``swing_rate_rad_s``), and
``pitch_angle_rad`` (contract version 2) 96 bytes past the index, after the ten float64
and the two version bytes padded to 8.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

from slung_sim.errors import SlungSimError

#: Encapsulation kinds (first two bytes): plain CDR, big and little endian.
_BIG_ENDIAN = b'\x00\x00'
_LITTLE_ENDIAN = b'\x00\x01'

#: The angles that can be read, by field name: their offset past the index [bytes], and
#: whether TrackedAngle has them (it carries the swing only).
ANGLE_FIELDS: dict[str, tuple[int, bool]] = {'swing_angle_rad': (8, True),
                                              'yaw_angle_rad': (24, False),
                                              # contract version 2: past the ten doubles,
                                              # two bytes and their padding
                                              'pitch_angle_rad': (96, False)}


class AngleSample(NamedTuple):
    """The fields the monitor reads from one sample."""

    sec: int
    nanosec: int
    frame_id: str
    angle_rad: float

    @property
    def time_s(self) -> float:
        return self.sec + self.nanosec * 1e-9


def angle_sample_from_cdr(data: bytes, has_source_byte: bool,
                          field: str = 'swing_angle_rad') -> AngleSample:
    """Decode one serialized LoadState (``has_source_byte``) or TrackedAngle.

    Parameters
    ----------
    data : bytes
        The serialized message.
    has_source_byte : bool
        True for LoadState, False for TrackedAngle.
    field : str
        The angle read (a key of :data:`ANGLE_FIELDS`); TrackedAngle has only
        ``swing_angle_rad``.

    Raises
    ------
    SlungSimError
        If the bytes are not a CDR message of that layout (too short, unknown
        encapsulation), or the message type has no such field.
    """
    offset, in_tracked_angle = ANGLE_FIELDS[field]
    if not (has_source_byte or in_tracked_angle):
        raise SlungSimError(f'TrackedAngle has no {field}')
    order = _byte_order(data)
    try:
        sec, nanosec, length = struct.unpack_from(order + 'iII', data, 4)
        body = 12 + length                      # offset after frame_id, from byte 4
        frame_id = bytes(data[4 + 12:4 + body - 1]).decode('utf-8', errors='replace')
        (angle,) = struct.unpack_from(order + 'd', data,
                                      4 + _index_offset(length, has_source_byte) + offset)
    except struct.error as exc:
        raise SlungSimError(f'CDR message too short ({len(data)} bytes): {exc}') from exc
    return AngleSample(sec, nanosec, frame_id, angle)


def index_from_cdr(data: bytes | memoryview, has_source_byte: bool) -> int:
    """The ``uint64`` index after the header of a serialized LoadState
    (``has_source_byte``: its ``step_index``), WallForce (``step_index``) or
    TrackedAngle (``frame_index``).

    Raises
    ------
    SlungSimError
        As :func:`angle_sample_from_cdr`.
    """
    order = _byte_order(data)
    try:
        (length,) = struct.unpack_from(order + 'I', data, 4 + 8)
        (index,) = struct.unpack_from(order + 'Q', data,
                                      4 + _index_offset(length, has_source_byte))
    except struct.error as exc:
        raise SlungSimError(f'CDR message too short ({len(data)} bytes): {exc}') from exc
    return int(index)


def _byte_order(data: bytes | memoryview) -> str:
    kind = bytes(data[:2])
    if kind == _LITTLE_ENDIAN:
        return '<'
    if kind == _BIG_ENDIAN:
        return '>'
    raise SlungSimError(f'not a plain CDR message (encapsulation {kind!r})')


def _index_offset(frame_id_length: int, has_source_byte: bool) -> int:
    """Offset of the uint64 index past the encapsulation header [bytes]."""
    body = 12 + frame_id_length                 # after the stamp and frame_id
    if has_source_byte:
        body += 1
    return (body + 7) & ~7                      # 8-byte alignment
