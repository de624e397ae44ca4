"""Pitch on the wire: LoadState with a pitch and WallForce contract version 3, as the loop
packs and reads them, against rclpy's own serializer; a version-2 WallForce (no pitch
loads) still reads, its pitch loads NaN; the loads the simulator integrates."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.loop.wire import (
    WallForceFields,
    pack_load_state,
    pack_wall_force,
    read_load_state,
    read_wall_force,
    stamp_parts,
)
from slung_sim.monitor.cdr import angle_sample_from_cdr
from slung_sim.ros_common.conversions import (
    SpatialLoads,
    centre_with_pitch,
    load_state_message,
    spatial_force_loads,
    spatial_wall_force_fields,
)

RNG = np.random.default_rng(20261224)
FRAME_IDS = ['', 't', 'tu', 'tun', 'tunn', 'tunne', 'tunnel', 'tunnel_', 'tunnel_f']


def test_the_contract_versions() -> None:
    assert WallForce.CONTRACT_VERSION == 3
    assert LoadState.CONTRACT_VERSION == 2


@pytest.mark.parametrize('frame_id', FRAME_IDS)
def test_a_packed_load_state_with_pitch_is_what_rclpy_serializes(frame_id: str) -> None:
    for _ in range(10):
        time_s = float(RNG.uniform(0.0, 1e4))
        angle, rate, yaw, yaw_rate, pitch, pitch_rate = (float(v) for v in RNG.normal(size=6))
        length = float(RNG.uniform(0.1, 3.0))
        message = load_state_message(7, time_s, angle, rate, length, frame_id=frame_id,
                                     yaw_angle_rad=yaw, yaw_rate_rad_s=yaw_rate,
                                     pitch_angle_rad=pitch, pitch_rate_rad_s=pitch_rate)
        sec, nanosec = stamp_parts(time_s)
        (x, y, z), (vx, vy, vz) = centre_with_pitch(length, angle, rate, pitch, pitch_rate)
        packed = pack_load_state(sec, nanosec, frame_id.encode(), LoadState.SOURCE_SIM, 7,
                                 angle, rate, yaw, yaw_rate, (y, z, vy, vz), pitch,
                                 pitch_rate, (x, vx))
        serialized = bytes(serialize_message(message))
        assert len(packed) == len(serialized)
        back = deserialize_message(packed, LoadState)
        assert (back.pitch_angle_rad, back.pitch_rate_rad_s) == (pitch, pitch_rate)
        assert (back.centre_position_m.x, back.centre_velocity_m_s.x) == (x, vx)
        assert back.centre_position_m.x == message.centre_position_m.x
        read = read_load_state(packed)
        assert (read.pitch_angle_rad, read.pitch_rate_rad_s) == (pitch, pitch_rate)
        # The monitor reads the pitch at its fixed offset.
        assert angle_sample_from_cdr(packed, True, 'pitch_angle_rad').angle_rad == pitch
        assert angle_sample_from_cdr(serialized, True, 'pitch_angle_rad').angle_rad == pitch


def test_the_centre_with_pitch_is_on_the_sling() -> None:
    length, roll, pitch = 1.3, 0.4, 0.2
    (x, y, z), (vx, vy, vz) = centre_with_pitch(length, roll, 0.7, pitch, -0.3)
    np.testing.assert_allclose([x, y, z], [length * math.sin(pitch),
                                           length * math.cos(pitch) * math.sin(roll),
                                           -length * math.cos(pitch) * math.cos(roll)],
                               rtol=0, atol=1e-15)
    assert abs(x * vx + y * vy + z * vz) < 1e-14          # |r| = l: r . v = 0


def _fields(images: int, pitch_loads: tuple[float, float, float]) -> WallForceFields:
    floats = [float(v) for v in RNG.normal(size=8)]
    return WallForceFields(
        int(RNG.integers(0, 2 ** 63)), 2, 'images', 0, *floats[:4],
        tuple(float(v) for v in RNG.normal(size=images)), floats[4], floats[5],
        WallForce.CONTRACT_VERSION, floats[6], floats[7], *pitch_loads)


@pytest.mark.parametrize('frame_id', FRAME_IDS)
@pytest.mark.parametrize('images', [0, 1, 2])
def test_a_version_3_wall_force_is_what_rclpy_serializes(frame_id: str, images: int) -> None:
    loads = tuple(float(v) for v in RNG.normal(size=3))
    fields = _fields(images, loads)       # type: ignore[arg-type]
    packed = pack_wall_force(5, 6, frame_id.encode(), fields)
    message = WallForce()
    message.header.stamp.sec, message.header.stamp.nanosec = 5, 6
    message.header.frame_id = frame_id
    for name, value in fields._asdict().items():
        setattr(message, name, list(value) if name == 'image_positions_m' else value)
    serialized = bytes(serialize_message(message))
    assert len(packed) == len(serialized)
    back = deserialize_message(packed, WallForce)
    assert (back.vertical_force_n, back.drag_force_n, back.pitch_moment_n_m) == loads
    for read in (read_wall_force(packed), read_wall_force(serialized)):
        assert (read.vertical_force_n, read.drag_force_n, read.pitch_moment_n_m) == loads
        assert read.yaw_moment_n_m == fields.yaw_moment_n_m


def test_a_version_2_wall_force_reads_with_its_pitch_loads_nan() -> None:
    """A version-2 publisher's message ends after airload_side_force_n (24 bytes fewer)."""
    fields = _fields(2, (1.0, 2.0, 3.0))
    version_2 = pack_wall_force(1, 2, b'tunnel', fields)[:-24]
    read = read_wall_force(version_2)
    assert read.lateral_force_n == fields.lateral_force_n
    assert read.yaw_moment_n_m == fields.yaw_moment_n_m
    assert all(math.isnan(v) for v in (read.vertical_force_n, read.drag_force_n,
                                       read.pitch_moment_n_m))
    assert spatial_force_loads(read, yaw_free=True) is None      # refused with pitch free
    # The version-3 tail: the three doubles last.
    little = pack_wall_force(1, 2, b'tunnel', fields)
    assert struct.unpack('<3d', little[-24:]) == (1.0, 2.0, 3.0)


def test_the_loads_integrated_with_pitch_free() -> None:
    read = read_wall_force(pack_wall_force(1, 2, b'tunnel', _fields(0, (0.5, 1.5, 0.25))))
    loads = spatial_force_loads(read, yaw_free=True)
    assert loads == SpatialLoads(read.lateral_force_n, read.stiffness_n_per_m,
                                 read.yaw_moment_n_m, 0.5, 1.5)
    locked = spatial_force_loads(read._replace(yaw_moment_n_m=math.nan), yaw_free=False)
    assert locked is not None and locked.yaw_moment_n_m == 0.0
    assert spatial_force_loads(read._replace(drag_force_n=math.inf), yaw_free=True) is None


def test_a_spatial_answer_carries_the_pitch_loads_and_nan_yaw_with_yaw_locked() -> None:
    from slung_sim.physics.presets import load_preset
    from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
    from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
    from slung_sim.physics.spatial.stepper import spatial_wall_loads
    from slung_sim.physics.yaw.dynamics import YawConfig
    config = load_preset('conex_42in').replace(wall_model='images', forcing='none')
    pitch = PitchConfig(mode=PitchMode.FREE)
    for yaw in (YawConfig(locked=True), YawConfig(locked=False)):
        model = SpatialModel(config, yaw, pitch)
        state = SpatialState(0.2, 0.1, 0.05, 0.0, 0.0 if yaw.locked else 0.3, 0.0)
        loads = spatial_wall_loads(model, state)
        fields = spatial_wall_force_fields(loads, 9, WallForce.MODEL_IMAGES, 'images',
                                           config.centre_distance_m, 0.2, 0.05,
                                           not yaw.locked)
        assert fields.contract_version == 3
        assert (fields.vertical_force_n, fields.drag_force_n, fields.pitch_moment_n_m) == (
            loads.vertical_force_n, loads.drag_force_n, loads.pitch_moment_n_m)
        assert fields.drag_force_n > 0.0
        assert math.isnan(fields.yaw_moment_n_m) == yaw.locked
        assert fields.pivot_moment_n_m == (config.centre_distance_m * math.cos(0.05)
                                           * math.cos(0.2) * loads.lateral_force_n)
