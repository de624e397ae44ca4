"""Recorded runs as traces for identification: bags, encoder logs, tracked-angle CSVs.

A bag gives its LoadState swing and yaw (a yaw the source did not measure is NaN and
left out), or its TrackedAngle swing; a CSV gives the column ``csv_log`` finds (an
encoder log's counts, a ``slung-track`` CSV's ``swing_angle_rad``), and its
``yaw_angle_rad`` or ``yaw_angle_deg`` column when it has one. Each run is one tunnel
speed, given by the caller.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from slung_sim.encoder.csv_log import read_encoder_log
from slung_sim.encoder.geometry import EncoderGeometry
from slung_sim.errors import SlungSimError
from slung_sim.modal.sweep import SWING, YAW
from slung_sim.topics import LOAD_STATE_TOPIC, TRACKED_ANGLE_TOPIC

#: CSV columns read as the yaw angle, and their unit.
YAW_COLUMNS: dict[str, str] = {"yaw_angle_rad": "rad", "yaw_angle_deg": "deg"}


class RecordedRun(NamedTuple):
    """One recorded run: where from, its speed [m/s], times [s] and channels [rad]."""

    source: str
    speed_m_s: float
    time_s: np.ndarray
    channels: dict[str, np.ndarray]


def _is_bag(path: Path) -> bool:
    return path.is_dir() or path.suffix in (".mcap", ".db3")


def _bag_run(path: Path, speed_m_s: float) -> RecordedRun:
    from slung_sim.bag.reader import list_topics, read_topic_arrays

    topics = list_topics(path)
    if LOAD_STATE_TOPIC in topics and topics[LOAD_STATE_TOPIC].message_count:
        arrays = read_topic_arrays(path, LOAD_STATE_TOPIC)
        channels = {SWING: arrays["swing_angle_rad"], YAW: arrays["yaw_angle_rad"]}
    elif TRACKED_ANGLE_TOPIC in topics and topics[TRACKED_ANGLE_TOPIC].message_count:
        arrays = read_topic_arrays(path, TRACKED_ANGLE_TOPIC)
        channels = {SWING: arrays["swing_angle_rad"]}
    else:
        raise SlungSimError(f"bag {str(path)!r} has no {LOAD_STATE_TOPIC} or "
                            f"{TRACKED_ANGLE_TOPIC} messages (topics: {sorted(topics)})")
    time = np.asarray(arrays["stamp_s"], dtype=float)
    order = np.argsort(time, kind="stable")
    time = time[order]
    keep = np.concatenate([[True], np.diff(time) > 0.0])
    measured = {name: np.asarray(values, dtype=float)[order][keep]
                for name, values in channels.items()
                if np.mean(np.isfinite(values)) > 0.5}
    if not measured:
        raise SlungSimError(f"bag {str(path)!r}: no angle was measured (all NaN)")
    return RecordedRun(str(path), speed_m_s, time[keep], measured)


def _csv_yaw(path: Path, time_s: np.ndarray) -> np.ndarray | None:
    with path.open(newline="") as stream:
        rows = csv.reader(line for line in stream if not line.lstrip().startswith("#"))
        header = [name.strip() for name in next(rows, [])]
    for column, unit in YAW_COLUMNS.items():
        if column in header:
            log = read_encoder_log(path, value_column=column, value_unit=unit)
            if log.time_s.size != time_s.size:
                raise SlungSimError(f"{path}: {column!r} has {log.time_s.size} usable rows "
                                    f"but the swing {time_s.size}")
            return log.angle_rad()
    return None


def _csv_run(path: Path, speed_m_s: float, channel: str,
             geometry: EncoderGeometry | None) -> RecordedRun:
    log = read_encoder_log(path)
    angle = log.angle_rad(geometry)
    channels = {channel: angle}
    if channel == SWING:
        yaw = _csv_yaw(path, log.time_s)
        if yaw is not None:
            channels[YAW] = yaw
    order = np.argsort(log.time_s, kind="stable")
    time = log.time_s[order]
    keep = np.concatenate([[True], np.diff(time) > 0.0])
    return RecordedRun(str(path), speed_m_s, time[keep],
                       {name: values[order][keep] for name, values in channels.items()})


def read_run(path: Path | str, speed_m_s: float, channel: str = SWING,
             counts_per_revolution: float | None = None) -> RecordedRun:
    """One run from a bag or a CSV, at ``speed_m_s`` [m/s].

    ``channel`` names what a one-angle CSV measures (``swing``, or ``yaw`` for a yaw
    encoder); ``counts_per_revolution`` converts a log in counts.

    Raises
    ------
    SlungSimError
        A missing file, a bag or CSV without angles, a speed that is not > 0.
    """
    run_path = Path(path)
    if not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise SlungSimError(f"the speed of {str(run_path)!r} must be > 0 m/s, not {speed_m_s!r}")
    if channel not in (SWING, YAW):
        raise SlungSimError(f"channel {channel!r} must be {SWING} or {YAW}")
    if not run_path.exists():
        raise SlungSimError(f"run {str(run_path)!r} does not exist")
    if _is_bag(run_path):
        return _bag_run(run_path, speed_m_s)
    geometry = EncoderGeometry(counts_per_revolution) if counts_per_revolution else None
    return _csv_run(run_path, speed_m_s, channel, geometry)
