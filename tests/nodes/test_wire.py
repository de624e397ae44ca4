"""The loop's raw CDR (slung_sim.loop.wire) against rclpy's own serializer: the same length,
the same message when rclpy reads it back, and the same fields when the loop reads what
rclpy wrote (rclpy leaves its alignment padding uninitialised, so the padding bytes are
the one thing that may differ)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.errors import SlungSimError
from slung_sim.loop.wire import (
    WallForceFields,
    pack_load_state,
    pack_wall_force,
    read_load_state,
    read_wall_force,
    stamp_parts,
)
from slung_sim.physics.pendulum.load import centre_kinematics
from slung_sim.ros_common.conversions import load_state_message, stamp_from_seconds

RNG = np.random.default_rng(20261221)
#: Frame ids of every length modulo 8, so that every padding case is met.
FRAME_IDS = ['', 't', 'tu', 'tun', 'tunn', 'tunne', 'tunnel', 'tunnel_', 'tunnel_f']


@pytest.mark.parametrize('frame_id', FRAME_IDS)
def test_a_packed_load_state_is_what_rclpy_serializes(frame_id: str) -> None:
    for _ in range(20):
        time_s = float(RNG.uniform(0.0, 1e5))
        angle, rate, yaw, yaw_rate = (float(v) for v in RNG.normal(size=4))
        step_index = int(RNG.integers(0, 2 ** 63))
        source = int(RNG.integers(0, 4))
        length = float(RNG.uniform(0.1, 3.0))
        message = load_state_message(step_index, time_s, angle, rate, length, source=source,
                                     frame_id=frame_id, yaw_angle_rad=yaw,
                                     yaw_rate_rad_s=yaw_rate, pitch_angle_rad=0.0,
                                     pitch_rate_rad_s=0.0)
        sec, nanosec = stamp_parts(time_s)
        packed = pack_load_state(sec, nanosec, frame_id.encode(), source, step_index, angle,
                                 rate, yaw, yaw_rate, centre_kinematics(length, angle, rate))
        serialized = bytes(serialize_message(message))
        assert len(packed) == len(serialized)
        assert deserialize_message(packed, LoadState) == message
        expected = (sec, nanosec, frame_id.encode(), source, step_index, angle, rate, yaw,
                    yaw_rate, LoadState.CONTRACT_VERSION, 0.0, 0.0, LoadState.YAW_UNAMBIGUOUS)
        assert read_load_state(serialized) == expected
        assert read_load_state(packed) == expected


def test_stamp_parts_are_the_stamp_of_stamp_from_seconds() -> None:
    for time_s in [0.0, 1e-9, 0.999999999, 1.0, 12.3456789, *RNG.uniform(0, 1e6, 50)]:
        stamp = stamp_from_seconds(float(time_s))
        assert stamp_parts(float(time_s)) == (stamp.sec, stamp.nanosec)
    with pytest.raises(ValueError, match='finite time'):
        stamp_parts(math.nan)


def _wall_force(fields: WallForceFields, sec: int, nanosec: int, frame_id: str) -> WallForce:
    message = WallForce()
    message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
    message.header.frame_id = frame_id
    for name, value in fields._asdict().items():
        setattr(message, name, list(value) if name == 'image_positions_m' else value)
    return message


@pytest.mark.parametrize('frame_id', FRAME_IDS)
@pytest.mark.parametrize('images', [0, 1, 2, 5])
def test_a_packed_wall_force_is_what_rclpy_serializes(frame_id: str, images: int) -> None:
    for name in ['', 'paper', 'images', 'images-12', 'none']:
        floats = [float(v) for v in RNG.normal(size=11)]
        floats[6] = math.nan if RNG.random() < 0.3 else floats[6]
        if RNG.random() < 0.3:   # pitch locked: the version-3 loads NaN
            floats[8:] = [math.nan] * 3
        fields = WallForceFields(
            int(RNG.integers(0, 2 ** 63)), int(RNG.integers(0, 4)), name,
            int(RNG.integers(0, 2 ** 32)), *floats[:4],
            tuple(float(v) for v in RNG.normal(size=images)), floats[4], floats[5],
            int(RNG.integers(0, 256)), floats[6], floats[7], *floats[8:])
        sec, nanosec = int(RNG.integers(0, 2 ** 31)), int(RNG.integers(0, 10 ** 9))
        packed = pack_wall_force(sec, nanosec, frame_id.encode(), fields)
        message = _wall_force(fields, sec, nanosec, frame_id)
        serialized = bytes(serialize_message(message))
        assert len(packed) == len(serialized)
        back = deserialize_message(packed, WallForce)
        for field, value in fields._asdict().items():
            got = getattr(back, field)
            got = tuple(got) if field == 'image_positions_m' else got
            assert got == value or (isinstance(value, float) and math.isnan(value)
                                    and math.isnan(got)), field
        assert (back.header.stamp.sec, back.header.stamp.nanosec,
                back.header.frame_id) == (sec, nanosec, frame_id)
        for read in (read_wall_force(serialized), read_wall_force(packed)):
            assert read[:3] == (sec, nanosec, fields.step_index)
            assert read.lateral_force_n == fields.lateral_force_n
            assert read.stiffness_n_per_m == fields.stiffness_n_per_m
            assert read.contract_version == fields.contract_version
            for name in ('yaw_moment_n_m', 'vertical_force_n', 'drag_force_n',
                         'pitch_moment_n_m'):
                got, sent = getattr(read, name), getattr(fields, name)
                assert got == sent or (math.isnan(got) and math.isnan(sent)), name


def test_big_endian_is_read_and_garbage_is_one_clear_error() -> None:
    fields = WallForceFields(7, 2, 'images', 0, 1.5, 0.0, 0.0, 0.0, (), 0.0, -2.5, 3, 0.25,
                             math.nan, 0.5, -1.25, 3.0)
    little = pack_wall_force(3, 4, b'tunnel', fields)
    big = _to_big_endian_wall_force(little)
    assert read_wall_force(big) == read_wall_force(little)
    with pytest.raises(SlungSimError, match='not a plain CDR message'):
        read_load_state(b'\x00\x07\x00\x00' + bytes(100))
    with pytest.raises(SlungSimError, match='LoadState CDR too short'):
        read_load_state(little[:20])
    with pytest.raises(SlungSimError, match='WallForce CDR too short'):
        read_wall_force(little[:-40])   # no yaw moment
    # A version-2 message (no pitch loads at the end) reads them as NaN.
    version_2 = read_wall_force(little[:-24])
    assert version_2[:7] == read_wall_force(little)[:7]
    assert all(math.isnan(v) for v in (version_2.vertical_force_n, version_2.drag_force_n,
                                       version_2.pitch_moment_n_m))


def _to_big_endian_wall_force(data: bytes) -> bytes:
    """The same WallForce (no images) with every primitive byte-swapped."""
    import struct
    sec, nanosec, length = struct.unpack_from('<iII', data, 4)
    out = bytearray(data)
    out[1] = 0
    struct.pack_into('>iII', out, 4, sec, nanosec, length)
    offset = 4 + 12 + length
    offset += -(offset - 4) % 8
    for fmt, size in [('Q', 8), ('B', 1)]:
        (value,) = struct.unpack_from('<' + fmt, data, offset)
        struct.pack_into('>' + fmt, out, offset, value)
        offset += size
    offset += -(offset - 4) % 4
    (name_length,) = struct.unpack_from('<I', data, offset)
    struct.pack_into('>I', out, offset, name_length)
    offset += 4 + name_length
    offset += -(offset - 4) % 4
    for fmt, size, align in [('I', 4, 4), ('d', 8, 8), ('d', 8, 8), ('d', 8, 8), ('d', 8, 8),
                             ('I', 4, 4), ('d', 8, 8), ('d', 8, 8), ('B', 1, 1),
                             ('d', 8, 8), ('d', 8, 8), ('d', 8, 8), ('d', 8, 8), ('d', 8, 8)]:
        offset += -(offset - 4) % align
        (value,) = struct.unpack_from('<' + fmt, data, offset)
        struct.pack_into('>' + fmt, out, offset, value)
        offset += size
    assert offset == len(data)
    return bytes(out)


def test_the_message_names_every_wall_model_code_physics_sends() -> None:
    from slung_sim.physics.walls import base as walls
    for name in ('MODEL_NONE', 'MODEL_PAPER', 'MODEL_IMAGES', 'MODEL_IMAGES_TRUNCATED',
                 'MODEL_SECTION'):
        assert getattr(WallForce, name) == getattr(walls, name), name
