"""The control loop's two messages on the wire: LoadState and WallForce as raw CDR.

The simulator and wall_aero exchange one LoadState and one WallForce a step. As rclpy
message objects each costs the node building it, serializing it, and on the other side
deserializing it into Python objects: 10-25 us a message and node, measured in-process
(``docs/benchmarks.md``), a tenth of the loop's budget at 1 kHz. Here the loop's own
ends pack and read them with ``struct`` in the layout the middleware carries: plain
CDR (XCDR1) after a 4-byte encapsulation header, every primitive aligned to its size
counted from the end of that header, strings as a uint32 length (with the NUL) and the
bytes, sequences as a uint32 count and the elements. Little endian is written; both
endiannesses are read. Every other reader (recorder, monitor, Foxglove, any mcap tool)
sees the same bytes as rclpy's serializer makes: ``tests/nodes/test_wire.py`` compares
them byte for byte, so a change of the .msg files that this module does not follow
fails a test instead of the loop.

The field order is the .msg files' (``slung_interfaces/msg/LoadState.msg``,
``WallForce.msg``); only the fields the loop reads are unpacked. WallForce is contract
version 3 (its pitch loads last); a version-2 message, shorter, reads with them NaN.
"""
from __future__ import annotations

import math
import struct
from typing import NamedTuple

from slung_sim.errors import SlungSimError

#: Encapsulation headers: plain CDR little endian (what is written) and big endian.
_LITTLE_ENDIAN = b'\x00\x01\x00\x00'
_BIG_ENDIAN_KIND = b'\x00\x00'
#: Offset of the body (alignment is counted from here) [bytes].
_BODY = 4
_NANOSECONDS_PER_SECOND = 1_000_000_000


class StateOnWire(NamedTuple):
    """The fields of a LoadState that the loop reads."""

    stamp_sec: int
    stamp_nanosec: int
    frame_id: bytes
    source: int
    step_index: int
    swing_angle_rad: float
    swing_rate_rad_s: float
    yaw_angle_rad: float
    yaw_rate_rad_s: float
    contract_version: int
    pitch_angle_rad: float
    pitch_rate_rad_s: float
    yaw_ambiguity: int

    @property
    def stamp_ns(self) -> int:
        return self.stamp_sec * _NANOSECONDS_PER_SECOND + self.stamp_nanosec


class ForceOnWire(NamedTuple):
    """The fields of a WallForce that the loop reads (the names of WallForce's)."""

    stamp_sec: int
    stamp_nanosec: int
    step_index: int
    lateral_force_n: float
    stiffness_n_per_m: float
    contract_version: int
    yaw_moment_n_m: float
    #: Contract version 3's pitch loads; NaN from a version-2 message (none on the wire).
    vertical_force_n: float = math.nan
    drag_force_n: float = math.nan
    pitch_moment_n_m: float = math.nan

    @property
    def stamp_ns(self) -> int:
        return self.stamp_sec * _NANOSECONDS_PER_SECOND + self.stamp_nanosec


class WallForceFields(NamedTuple):
    """Every field of a WallForce but its header, in the .msg file's order."""

    step_index: int
    model: int
    model_name: str
    image_count: int
    lateral_force_n: float
    pivot_moment_n_m: float
    positive_wall_force_n: float
    negative_wall_force_n: float
    image_positions_m: tuple[float, ...]
    blockage_velocity_ratio: float
    stiffness_n_per_m: float
    contract_version: int
    yaw_moment_n_m: float
    airload_side_force_n: float
    # Contract version 3 (pitch): NaN with pitch locked.
    vertical_force_n: float = math.nan
    drag_force_n: float = math.nan
    pitch_moment_n_m: float = math.nan


def stamp_parts(time_s: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of a stamp for ``time_s`` seconds (>= 0), rounded to 1 ns."""
    if not (math.isfinite(time_s) and time_s >= 0.0):
        raise ValueError(f'time_s={time_s!r}: a stamp needs a finite time >= 0 s')
    seconds, nanoseconds = divmod(round(time_s * _NANOSECONDS_PER_SECOND),
                                  _NANOSECONDS_PER_SECOND)
    return seconds, nanoseconds


def _pad(offset: int, size: int) -> int:
    """Padding bytes before a field of ``size`` at body offset ``offset``."""
    return -offset % size


def _header(sec: int, nanosec: int, frame_id: bytes) -> bytes:
    """Encapsulation, stamp and frame_id (body offset 12 + len(frame_id) + 1 after)."""
    return (_LITTLE_ENDIAN + struct.pack('<iII', sec, nanosec, len(frame_id) + 1)
            + frame_id + b'\x00')


#: LoadState's contract version (``LoadState.CONTRACT_VERSION``; the .msg file's).
LOAD_STATE_CONTRACT_VERSION = 2


def pack_load_state(sec: int, nanosec: int, frame_id: bytes, source: int, step_index: int,
                    swing_angle_rad: float, swing_rate_rad_s: float, yaw_angle_rad: float,
                    yaw_rate_rad_s: float,
                    centre: tuple[float, float, float, float],
                    pitch_angle_rad: float = 0.0, pitch_rate_rad_s: float = 0.0,
                    centre_x: tuple[float, float] = (0.0, 0.0)) -> bytes:
    """A serialized LoadState of the simulator; ``centre`` is the centre's
    ``(y, z, dy/dt, dz/dt)`` (``physics.load.centre_kinematics``'s for the planar
    simulator) and ``centre_x`` its ``(x, dx/dt)``: 0 without pitch. The planar
    simulator's pitch is 0 (the defaults); the yaw is unambiguous."""
    head = _header(sec, nanosec, frame_id)
    offset = len(head) - _BODY + 1                       # after the source byte
    y, z, vy, vz = centre
    x, vx = centre_x
    # The body after the padding is 8-aligned: 88 bytes of step and doubles, then the
    # version and ambiguity bytes, 6 bytes of padding and the pitch pair.
    return (head + struct.pack('<B', source) + bytes(_pad(offset, 8))
            + struct.pack('<Q10d2B6x2d', step_index, swing_angle_rad, swing_rate_rad_s,
                          yaw_angle_rad, yaw_rate_rad_s, x, y, z, vx, vy, vz,
                          LOAD_STATE_CONTRACT_VERSION, 0, pitch_angle_rad,
                          pitch_rate_rad_s))


def pack_wall_force(sec: int, nanosec: int, frame_id: bytes, fields: WallForceFields) -> bytes:
    """A serialized WallForce with this header."""
    parts = [_header(sec, nanosec, frame_id)]
    offset = len(parts[0]) - _BODY

    def put(data: bytes, align: int) -> None:
        nonlocal offset
        padding = _pad(offset, align)
        parts.append(bytes(padding) + data)
        offset += padding + len(data)

    name = fields.model_name.encode('utf-8')
    put(struct.pack('<QB', fields.step_index, fields.model), 8)
    put(struct.pack('<I', len(name) + 1) + name + b'\x00', 4)
    put(struct.pack('<I', fields.image_count), 4)
    put(struct.pack('<4d', fields.lateral_force_n, fields.pivot_moment_n_m,
                    fields.positive_wall_force_n, fields.negative_wall_force_n), 8)
    count = len(fields.image_positions_m)
    put(struct.pack('<I', count), 4)
    if count:
        put(struct.pack(f'<{count}d', *fields.image_positions_m), 8)
    put(struct.pack('<2dB', fields.blockage_velocity_ratio, fields.stiffness_n_per_m,
                    fields.contract_version), 8)
    put(struct.pack('<5d', fields.yaw_moment_n_m, fields.airload_side_force_n,
                    fields.vertical_force_n, fields.drag_force_n, fields.pitch_moment_n_m), 8)
    return b''.join(parts)


def _order(data: bytes) -> str:
    kind = bytes(data[:2])
    if kind == _LITTLE_ENDIAN[:2]:
        return '<'
    if kind == _BIG_ENDIAN_KIND:
        return '>'
    raise SlungSimError(f'not a plain CDR message (encapsulation {kind!r})')


def read_load_state(data: bytes) -> StateOnWire:
    """The loop's fields of a serialized LoadState.

    Raises
    ------
    SlungSimError
        If the bytes are not a plain CDR LoadState (too short, another encapsulation).
    """
    order = _order(data)
    try:
        sec, nanosec, length = struct.unpack_from(order + 'iII', data, _BODY)
        end = _BODY + 12 + length
        frame_id = bytes(data[_BODY + 12:end - 1])
        (source,) = struct.unpack_from(order + 'B', data, end)
        offset = end + 1 - _BODY
        offset += _pad(offset, 8)
        step_index, angle, rate, yaw, yaw_rate = struct.unpack_from(order + 'Q4d', data,
                                                                    _BODY + offset)
        # step_index and ten doubles (the angles, the centre's position and velocity).
        offset += 88
        version, ambiguity, pitch, pitch_rate = struct.unpack_from(order + '2B6x2d', data,
                                                                   _BODY + offset)
    except struct.error as exc:
        raise SlungSimError(f'LoadState CDR too short ({len(data)} bytes): {exc}') from exc
    return StateOnWire(sec, nanosec, frame_id, source, step_index, angle, rate, yaw, yaw_rate,
                       version, pitch, pitch_rate, ambiguity)


def read_wall_force(data: bytes) -> ForceOnWire:
    """The loop's fields of a serialized WallForce.

    Raises
    ------
    SlungSimError
        If the bytes are not a plain CDR WallForce (too short, another encapsulation).
    """
    order = _order(data)
    try:
        sec, nanosec, length = struct.unpack_from(order + 'iII', data, _BODY)
        offset = 12 + length
        offset += _pad(offset, 8)
        (step_index,) = struct.unpack_from(order + 'Q', data, _BODY + offset)
        offset += 9                                         # step_index, model
        offset += _pad(offset, 4)
        (name_length,) = struct.unpack_from(order + 'I', data, _BODY + offset)
        offset += 4 + name_length
        offset += _pad(offset, 4) + 4                       # image_count
        offset += _pad(offset, 8)
        (lateral_force_n,) = struct.unpack_from(order + 'd', data, _BODY + offset)
        offset += 32                                        # the four forces
        (count,) = struct.unpack_from(order + 'I', data, _BODY + offset)
        offset += 4
        if count:
            offset += _pad(offset, 8) + 8 * count
        offset += _pad(offset, 8) + 8                       # blockage
        stiffness_n_per_m, contract_version = struct.unpack_from(order + 'dB', data,
                                                                 _BODY + offset)
        offset += 9
        offset += _pad(offset, 8)
        (yaw_moment_n_m,) = struct.unpack_from(order + 'd', data, _BODY + offset)
        offset += 16                                        # yaw moment, airload side force
        # Contract version 3's pitch loads; a version-2 message ends before them.
        pitch_loads = (struct.unpack_from(order + '3d', data, _BODY + offset)
                       if len(data) >= _BODY + offset + 24 else (math.nan,) * 3)
    except struct.error as exc:
        raise SlungSimError(f'WallForce CDR too short ({len(data)} bytes): {exc}') from exc
    return ForceOnWire(sec, nanosec, step_index, lateral_force_n, stiffness_n_per_m,
                       contract_version, yaw_moment_n_m, *pitch_loads)
