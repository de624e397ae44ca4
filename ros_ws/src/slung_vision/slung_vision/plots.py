"""The picture of a tracked run: angle, confidence and lost frames against time.

Matplotlib with the Agg backend (no display needed); no rclpy. ``slung-track`` writes
it beside its CSV (``<stem>.png``) unless ``--no-plot``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from slung_vision.quality import QualityReport
from slung_vision.tracking import FrameMeasurement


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
