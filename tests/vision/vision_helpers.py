"""Helpers of the vision tests: analytic traces, rendering a video and tracking it.

Videos are rendered into pytest's tmp_path with known truth. Unless a test says
otherwise they are FFV1 in .mkv (lossless), 320x240 px at 30 fps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.special

from slung_vision.render import (RenderEffects, SceneGeometry, read_truth_csv, render_video,
                                 scene_geometry_for)
from slung_vision.tracking import FrameTracker, TrackerConfig
from slung_vision.video import iter_frames

#: The 1/11-scale CONEX's pivot-to-centre distance and section (slung_sim's defaults).
CENTRE_DISTANCE_M = 0.472382
BOX_WIDTH_M = 0.16626
BOX_HEIGHT_M = 0.16626


def pendulum_trace(amplitude_rad: float, omega0_rad_s: float, duration_s: float,
                   dt_s: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Exact undamped simple-pendulum swing released from ``amplitude_rad`` at t = 0.

    theta(t) = 2 asin(k sn(K - omega0 t | k^2)), k = sin(amplitude / 2): at t = 0
    sn(K) = 1, so theta = amplitude; the period is 4 K / omega0.
    """
    t = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
    k = math.sin(0.5 * amplitude_rad)
    quarter = scipy.special.ellipk(k * k)
    sn, _, _, _ = scipy.special.ellipj(quarter - omega0_rad_s * t, k * k)
    return t, 2.0 * np.arcsin(k * sn)


def exact_period_s(amplitude_rad: float, omega0_rad_s: float) -> float:
    """4 K(sin^2(amplitude / 2)) / omega0 [s]."""
    return 4.0 * float(scipy.special.ellipk(math.sin(0.5 * amplitude_rad) ** 2)) / omega0_rad_s


def small_geometry(max_angle_rad: float, **changes: Any) -> SceneGeometry:
    """A 320x240 scene of the CONEX section that frames a swing up to ``max_angle_rad``."""
    options: dict[str, Any] = dict(width_px=320, height_px=240, centre_distance_m=CENTRE_DISTANCE_M,
                                   box_width_m=BOX_WIDTH_M, box_height_m=BOX_HEIGHT_M,
                                   max_angle_rad=max_angle_rad)
    options.update(changes)
    return scene_geometry_for(**options)


@dataclass
class TrackedRun:
    """A rendered video, its truth and what the tracker made of it."""

    video: Path
    geometry: SceneGeometry
    truth: dict[str, np.ndarray]
    angle_rad: np.ndarray
    u_px: np.ndarray
    v_px: np.ndarray
    confidence: np.ndarray
    time_s: np.ndarray

    @property
    def tracked(self) -> np.ndarray:
        return np.isfinite(self.angle_rad)

    @property
    def angle_error_deg(self) -> np.ndarray:
        return np.degrees(self.angle_rad - self.truth['swing_angle_rad'])

    def rms_error_deg(self) -> float:
        error = self.angle_error_deg[self.tracked]
        return float(np.sqrt(np.mean(error ** 2)))


def track(video: Path, config: TrackerConfig) -> dict[str, np.ndarray]:
    """Track a video frame by frame; arrays by measurement field."""
    tracker = FrameTracker(config)
    rows = [tracker.analyse(f.image, f.index, f.time_s) for f in iter_frames(video)]
    return {name: np.array([getattr(m, name) for m in rows])
            for name in ('swing_angle_rad', 'trailing_angle_rad', 'centroid_u_px',
                         'centroid_v_px', 'confidence', 'time_s', 'area_px')}


def render_and_track(directory: Path, name: str, time_s: np.ndarray, angle_rad: np.ndarray,
                     geometry: SceneGeometry, effects: RenderEffects = RenderEffects(),
                     fps: float = 30.0, suffix: str = '.mkv', **tracker_options: Any) -> TrackedRun:
    """Render a trace, then track the video with the true pivot (unless options say)."""
    video = directory / f'{name}{suffix}'
    truth_path = render_video(video, time_s, angle_rad, geometry, effects, fps)
    options: dict[str, Any] = dict(pivot_u_px=geometry.pivot_u_px, pivot_v_px=geometry.pivot_v_px)
    options.update(tracker_options)
    result = track(video, TrackerConfig(**options))
    return TrackedRun(video, geometry, read_truth_csv(truth_path), result['swing_angle_rad'],
                      result['centroid_u_px'], result['centroid_v_px'], result['confidence'],
                      result['time_s'])
