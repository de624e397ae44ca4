"""The picture of a tracked run: angle, confidence and lost frames against time (and,
with a pose, the yaw and pitch and why frames have none).

Matplotlib with the Agg backend (no display needed); no rclpy. ``slung-track`` writes
it beside its CSV (``<stem>.png``) unless ``--no-plot``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from slung_vision.pose.base import PoseStatus
from slung_vision.quality import QualityReport
from slung_vision.tracking import FrameMeasurement

if TYPE_CHECKING:
    from slung_vision.pose.session import PoseFrame, PoseReport


def plot_path_for(csv_path: str | Path) -> Path:
    """The plot written beside a tracked CSV: ``<stem>.png``."""
    path = Path(csv_path)
    return path.with_suffix('.png')


def plot_track(path: str | Path, measurements: list[FrameMeasurement], camera_view: str,
               report: QualityReport, title: str) -> Path:
    """Plot the tracked angle (degrees), the confidence and the lost frames against time.

    Returns
    -------
    Path
        The PNG written.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    time_s = np.array([m.time_s for m in measurements])
    angle_deg = np.degrees([m.view_angle_rad(camera_view) for m in measurements])
    confidence = np.array([m.confidence for m in measurements])
    lost = np.array([m.lost for m in measurements])
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9, 5.5),
                                         gridspec_kw={'height_ratios': [3, 1.4]})
    label = 'swing angle' if camera_view == 'axial' else 'trailing angle'
    top.plot(time_s, angle_deg, lw=1.0, color='tab:blue', label=f'{label} [deg]')
    if np.any(lost):
        finite = angle_deg[np.isfinite(angle_deg)]
        level = float(np.min(finite)) if finite.size else 0.0
        top.plot(time_s[lost], np.full(np.count_nonzero(lost), level), '|', color='tab:red',
                 ms=8, label=f'lost ({np.count_nonzero(lost)} frames)')
    top.set_ylabel(f'{label} [deg]')
    top.grid(alpha=0.3)
    top.legend(loc='upper right', fontsize=8)
    top.set_title(title, fontsize=9)
    bottom.plot(time_s, confidence, lw=0.8, color='tab:green')
    bottom.fill_between(time_s, 0.0, 1.0, where=lost, color='tab:red', alpha=0.15, step='mid')
    bottom.set_ylim(-0.02, 1.02)
    bottom.set_ylabel('confidence [-]')
    bottom.set_xlabel('time [s]')
    bottom.grid(alpha=0.3)
    flags = ', '.join(report.flags) or 'none'
    p50 = report.confidence_percentiles.get('p50', math.nan)
    bottom.set_title(f'{report.tracked}/{report.frames} tracked, median confidence {p50:.2f}; '
                     f'flags: {flags}', fontsize=8)
    figure.tight_layout()
    out = Path(path)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


def plot_pose_track(path: str | Path, frames: Sequence[PoseFrame], report: PoseReport,
                    title: str) -> Path:
    """Plot the swing, yaw and pitch (degrees) and why frames have no pose, against time.

    Returns
    -------
    Path
        The PNG written.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    time_s = np.array([f.measurement.time_s for f in frames])
    swing = np.degrees([f.measurement.swing_angle_rad for f in frames])
    yaw = np.degrees([f.pose.yaw_rad for f in frames])
    pitch = np.degrees([f.pose.pitch_rad for f in frames])
    status = np.array([int(f.pose.status) for f in frames])
    figure, (top, middle, bottom) = plt.subplots(3, 1, sharex=True, figsize=(9, 7),
                                                 gridspec_kw={'height_ratios': [2, 2, 1]})
    top.plot(time_s, swing, lw=1.0, color='tab:blue', label='swing (roll)')
    if np.any(np.isfinite(pitch)):
        top.plot(time_s, pitch, lw=1.0, color='tab:orange', label='pitch')
    top.set_ylabel('angle [deg]')
    top.legend(loc='upper right', fontsize=8)
    top.grid(alpha=0.3)
    top.set_title(title, fontsize=9)
    middle.plot(time_s, yaw, lw=1.0, color='tab:purple',
                label=f'yaw ({report.yaw_ambiguity.lower().replace("_", " ")})')
    middle.set_ylabel('yaw [deg]')
    middle.legend(loc='upper right', fontsize=8)
    middle.grid(alpha=0.3)
    bottom.plot(time_s, status, '.', ms=2, color='tab:red')
    bottom.set_yticks(range(len(PoseStatus)))
    bottom.set_yticklabels([s.name.lower() for s in PoseStatus], fontsize=6)
    bottom.set_xlabel('time [s]')
    bottom.grid(alpha=0.3)
    bottom.set_title(f'{report.posed}/{report.frames} frames posed', fontsize=8)
    figure.tight_layout()
    out = Path(path)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out
