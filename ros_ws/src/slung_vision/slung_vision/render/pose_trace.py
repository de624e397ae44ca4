"""The pose trace that drives a 3-D render: roll, pitch and yaw against time.

Pure numpy (the free-yaw run imports slung_sim's physics); no rclpy. A trace is read
from and written to CSV with columns ``time_s, swing_angle_rad, pitch_angle_rad,
yaw_angle_rad`` (LoadState's names; others
ignored), checked (>= 2 samples, finite, strictly increasing time), and sampled at any
time by linear interpolation (:meth:`PoseTrace.pose_at`). :func:`free_yaw_trace` makes
one from a free-yaw run of the model (``simulate_coupled`` on the ``conex_42in``
preset, ``forcing: none``, wall images), pitch held at a steady trailing angle.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from slung_vision.errors import SlungVisionError
from slung_vision.pose.kinematics import BoxPose

#: The columns of a pose trace CSV, in order.
POSE_TRACE_COLUMNS: tuple[str, ...] = ('time_s', 'swing_angle_rad', 'pitch_angle_rad',
                                       'yaw_angle_rad')


class PoseTrace(NamedTuple):
    """Roll, pitch and yaw [rad] at times [s], shape (n,) each."""

    time_s: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    yaw_rad: np.ndarray

    def pose_at(self, time_s: float) -> BoxPose:
        """The pose at ``time_s`` (linear between samples, held beyond the ends)."""
        return BoxPose(float(np.interp(time_s, self.time_s, self.roll_rad)),
                       float(np.interp(time_s, self.time_s, self.pitch_rad)),
                       float(np.interp(time_s, self.time_s, self.yaw_rad)))

    @property
    def duration_s(self) -> float:
        """Last time minus first [s]."""
        return float(self.time_s[-1] - self.time_s[0])


def check_pose_trace(time_s: np.ndarray, roll_rad: np.ndarray, pitch_rad: np.ndarray,
                     yaw_rad: np.ndarray, where: str = 'pose trace') -> PoseTrace:
    """A checked :class:`PoseTrace`: 1-D, equal lengths >= 2, finite, time increasing,
    |roll| and |pitch| below 90 deg."""
    arrays = [np.asarray(a, dtype=float) for a in (time_s, roll_rad, pitch_rad, yaw_rad)]
    if any(a.ndim != 1 or a.shape != arrays[0].shape for a in arrays):
        raise SlungVisionError(f'{where}: {", ".join(POSE_TRACE_COLUMNS)} must be 1-D and '
                               'of one length')
    if arrays[0].size < 2:
        raise SlungVisionError(f'{where} has {arrays[0].size} samples; at least 2 are needed')
    for name, values in zip(POSE_TRACE_COLUMNS, arrays):
        if not np.all(np.isfinite(values)):
            raise SlungVisionError(f'{where}: {name} must be finite (no NaN or inf)')
    if np.any(np.diff(arrays[0]) <= 0.0):
        raise SlungVisionError(f'{where}: time_s must be strictly increasing')
    for name, values in zip(POSE_TRACE_COLUMNS[1:3], arrays[1:3]):
        if np.any(np.abs(values) >= 0.5 * math.pi):
            raise SlungVisionError(f'{where}: |{name}| reaches '
                                   f'{math.degrees(float(np.max(np.abs(values)))):.1f} deg; '
                                   'it must stay below 90 deg')
    return PoseTrace(*arrays)


def read_pose_trace(path: str | Path) -> PoseTrace:
    """Read a pose trace CSV (columns :data:`POSE_TRACE_COLUMNS`, others ignored)."""
    trace_path = Path(path)
    if not trace_path.is_file():
        raise SlungVisionError(f'pose trace {str(trace_path)!r} does not exist')
    with trace_path.open(newline='') as stream:
        reader = csv.DictReader(stream)
        fields = reader.fieldnames or []
        missing = [c for c in POSE_TRACE_COLUMNS if c not in fields]
        if missing:
            raise SlungVisionError(f'pose trace {str(trace_path)!r} has no column(s) '
                                   f'{missing} (has {fields})')
        try:
            rows = [[float(row[c]) for c in POSE_TRACE_COLUMNS] for row in reader]
        except (TypeError, ValueError) as error:
            raise SlungVisionError(f'pose trace {str(trace_path)!r}: bad number '
                                   f'({error})') from None
    if not rows:
        raise SlungVisionError(f'pose trace {str(trace_path)!r} has no rows')
    columns = np.array(rows, dtype=float).T
    return check_pose_trace(columns[0], columns[1], columns[2], columns[3],
                            where=f'pose trace {str(trace_path)!r}')


def write_pose_trace(path: str | Path, trace: PoseTrace) -> None:
    """Write ``trace`` as the CSV :func:`read_pose_trace` reads (full precision)."""
    checked = check_pose_trace(trace.time_s, trace.roll_rad, trace.pitch_rad, trace.yaw_rad)
    with Path(path).open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(POSE_TRACE_COLUMNS)
        for row in zip(*checked):
            writer.writerow([repr(float(v)) for v in row])


def free_yaw_trace(duration_s: float, fps: float, initial_swing_deg: float = 8.0,
                   initial_yaw_deg: float = 25.0, pitch_deg: float = 0.0,
                   sling_yaw_stiffness_n_m_per_rad: float = 0.5,
                   initial_yaw_rate_rad_s: float = 0.0) -> PoseTrace:
    """A free-yaw run of the model, sampled at ``fps``.

    The ``conex_42in`` preset with exact wall images and no forcing, yaw free on a
    sling of ``sling_yaw_stiffness_n_m_per_rad``, started at ``initial_swing_deg`` of
    swing and ``initial_yaw_deg`` of yaw (the defaults give a yaw oscillation of about
    +-25 deg about 0, period about 1.1 s, beside a +-8 deg swing; on a soft sling, e.g.
    0.05, the model's yaw moment turns the box toward broadside, yaw 25 to 105 deg);
    pitch is the steady trailing angle
    ``pitch_deg``. Samples at k / fps for k = 0 .. floor(duration_s * fps).
    """
    from slung_sim.physics.presets import load_preset
    from slung_sim.physics.yaw.dynamics import Scheme, YawConfig, simulate_coupled

    if not (math.isfinite(duration_s) and 0.0 < duration_s <= 600.0):
        raise SlungVisionError(f'duration_s={duration_s!r} must be in (0, 600]')
    if not (math.isfinite(fps) and 0.0 < fps <= 10000.0):
        raise SlungVisionError(f'fps={fps!r} must be in (0, 10000]')
    for name, value in (('initial_swing_deg', initial_swing_deg), ('pitch_deg', pitch_deg)):
        if not (math.isfinite(value) and abs(value) < 60.0):
            raise SlungVisionError(f'{name}={value!r} must be finite and below 60 deg')
    if not math.isfinite(initial_yaw_deg):
        raise SlungVisionError(f'initial_yaw_deg={initial_yaw_deg!r} must be finite')
    config = load_preset('conex_42in').replace(
        wall_model='images', forcing='none', duration_s=float(duration_s),
        initial_angle_rad=math.radians(initial_swing_deg), initial_rate_rad_s=0.0)
    try:
        yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=sling_yaw_stiffness_n_m_per_rad,
                        initial_yaw_rad=math.radians(initial_yaw_deg),
                        initial_yaw_rate_rad_s=initial_yaw_rate_rad_s)
    except ValueError as error:
        raise SlungVisionError(f'free-yaw model: {error}') from None
    run = simulate_coupled(config, yaw, Scheme.HELD)
    finite = np.isfinite(run.swing_angle_rad) & np.isfinite(run.yaw_angle_rad)
    model_time = run.time_s[finite]
    if model_time.size < 2 or model_time[-1] < duration_s - 1e-9:
        raise SlungVisionError(f'the free-yaw run stopped at {model_time[-1]:.3f} s of '
                               f'{duration_s} s: {run.message}')
    times = np.arange(math.floor(duration_s * fps + 1e-9) + 1) / fps
    roll = np.interp(times, model_time, run.swing_angle_rad[finite])
    yaw_rad = np.interp(times, model_time, run.yaw_angle_rad[finite])
    pitch = np.full_like(times, math.radians(pitch_deg))
    return check_pose_trace(times, roll, pitch, yaw_rad, where='free-yaw trace')
