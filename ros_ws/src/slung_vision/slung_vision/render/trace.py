"""The swing-angle trace that drives a render: read from CSV and checked.

Pure numpy; no rclpy. ``slung-render --trace`` and ``slung_vision.render.planar`` take a
trace of ``time_s`` [s] and ``swing_angle_rad`` [rad] from here.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from slung_vision.errors import SlungVisionError


def check_trace(time_s: np.ndarray, angle_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Check a swing-angle trace: 1-D, same length >= 4, finite, strictly increasing time.

    Returns
    -------
    tuple of numpy.ndarray
        The trace as float arrays, shape (n,) each.
    """
    time_s = np.asarray(time_s, dtype=float)
    angle_rad = np.asarray(angle_rad, dtype=float)
    if time_s.ndim != 1 or angle_rad.shape != time_s.shape:
        raise SlungVisionError(
            f'trace time_s {time_s.shape} and swing_angle_rad {angle_rad.shape} must be 1-D '
            'and of the same length')
    if time_s.size < 4:
        raise SlungVisionError(f'trace has {time_s.size} samples; at least 4 are needed')
    if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(angle_rad))):
        raise SlungVisionError('trace time_s and swing_angle_rad must be finite (no NaN or inf)')
    if np.any(np.diff(time_s) <= 0.0):
        raise SlungVisionError('trace time_s must be strictly increasing')
    if np.any(np.abs(angle_rad) >= 0.5 * math.pi):
        raise SlungVisionError(
            f'trace swing angle reaches {math.degrees(np.max(np.abs(angle_rad))):.1f} deg; '
            'the renderer draws |theta| < 90 deg')
    return time_s, angle_rad


def read_trace_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a trace CSV with columns ``time_s`` and ``swing_angle_rad`` (others ignored)."""
    trace_path = Path(path)
    if not trace_path.is_file():
        raise SlungVisionError(f'trace file {str(trace_path)!r} does not exist')
    with trace_path.open(newline='') as stream:
        reader = csv.DictReader(stream)
        fields = reader.fieldnames or []
        for column in ('time_s', 'swing_angle_rad'):
            if column not in fields:
                raise SlungVisionError(
                    f'trace file {str(trace_path)!r} has no column {column!r} (has {fields})')
        try:
            rows = [(float(row['time_s']), float(row['swing_angle_rad'])) for row in reader]
        except (TypeError, ValueError) as error:
            raise SlungVisionError(
                f'trace file {str(trace_path)!r}: bad number ({error})') from None
    if not rows:
        raise SlungVisionError(f'trace file {str(trace_path)!r} has no rows')
    data = np.array(rows)
    return check_trace(data[:, 0], data[:, 1])
