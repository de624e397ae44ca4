"""Helpers for the pure bag tests: known LoadState streams serialized with the typestore."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from slung_sim.bag.typestore import project_typestore
from slung_sim.bag.writer import BagWriter, BagWriterOptions

LOAD_STATE = 'slung_interfaces/msg/LoadState'
TOPIC = '/slung/load_state'


def load_state(step: int, stamp_ns: int) -> Any:
    """A rosbags LoadState whose fields are known functions of ``step``."""
    store = project_typestore()
    types = store.types
    return types[LOAD_STATE](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9,
                                                       nanosec=stamp_ns % 10**9),
            frame_id='tunnel'),
        source=2, step_index=step,
        swing_angle_rad=0.1 * math.sin(0.01 * step),
        swing_rate_rad_s=float('nan') if step % 7 == 0 else 0.001 * step,
        yaw_angle_rad=-0.5, yaw_rate_rad_s=0.0,
        centre_position_m=types['geometry_msgs/msg/Point'](x=0.0, y=0.25 * step, z=-1.0),
        centre_velocity_m_s=types['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0),
        contract_version=2, pitch_angle_rad=0.0, pitch_rate_rad_s=0.0, yaw_ambiguity=0)


def serialized_load_state(step: int, stamp_ns: int) -> bytes:
    return bytes(project_typestore().serialize_cdr(load_state(step, stamp_ns), LOAD_STATE))


def write_stream(path: Path, count: int, step_ns: int = 1_000_000,
                 options: BagWriterOptions | None = None,
                 start_ns: int = 5 * 10**9) -> list[bytes]:
    """Write ``count`` LoadState messages, log time = stamp = start + k step; return the bytes."""
    sent = []
    with BagWriter(path, options or BagWriterOptions()) as bag:
        bag.add_topic(TOPIC, LOAD_STATE)
        for step in range(count):
            stamp_ns = start_ns + step * step_ns
            data = serialized_load_state(step, stamp_ns)
            bag.write(TOPIC, stamp_ns, data)
            sent.append(data)
    return sent


def expected_columns(count: int, step_ns: int = 1_000_000,
                     start_ns: int = 5 * 10**9) -> dict[str, np.ndarray]:
    steps = np.arange(count)
    return {
        'step_index': steps,
        'swing_angle_rad': 0.1 * np.sin(0.01 * steps),
        'swing_rate_rad_s': np.where(steps % 7 == 0, np.nan, 0.001 * steps),
        'centre_position_m.y': 0.25 * steps,
        'stamp_ns': start_ns + steps * step_ns,
    }
