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

from slung_vision.render.planar import (
    CLEAN_EFFECTS,
    RenderEffects,
    SceneGeometry,
    read_truth_csv,
    render_video,
    scene_geometry_for,
)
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
                     geometry: SceneGeometry, effects: RenderEffects = CLEAN_EFFECTS,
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


#: Loads of the random renders: colour (B, G, R) and the background grey range.
RANDOM_LOADS: dict[str, tuple[tuple[float, float, float], tuple[float, float]]] = {
    'dark': ((40.0, 40.0, 40.0), (170.0, 215.0)),
    'bright': ((235.0, 235.0, 235.0), (60.0, 110.0)),
    'orange': ((30.0, 120.0, 230.0), (150.0, 200.0)),
    'blue': ((200.0, 90.0, 30.0), (150.0, 200.0)),
    'green': ((60.0, 170.0, 40.0), (150.0, 200.0)),
}


@dataclass
class RandomScene:
    """A seeded random render of footage nobody prepared, with its truth."""

    video: Path
    geometry: SceneGeometry
    truth: dict[str, np.ndarray]
    load: str
    effects: RenderEffects


def random_scene(seed: int, directory: Path, duration_s: float = 3.0) -> RandomScene:
    """Render 320x240 MJPG footage with random effects (seeded).

    Load dark, bright or coloured (by ``seed`` modulo 5); swing 12-30 deg, or 26-32 deg
    leaving the frame beyond 17-20 deg for half the seeds; sensor noise up to 5, motion
    blur up to half the frame interval, defocus up to 0.8 px, flicker up to 6 % at
    5-12 Hz, up to 25 clutter shapes, texture up to 8 grey levels, uneven light up to
    30 %, for half the seeds a dark disc crossing low (below the load: the distractor
    that touches the load is test_tracking's case), MJPG quality 80-95.
    """
    from slung_vision.render.planar import render_video as render
    rng = np.random.default_rng(seed)
    load = list(RANDOM_LOADS)[seed % len(RANDOM_LOADS)]
    colour, (grey_low, grey_high) = RANDOM_LOADS[load]
    leave = bool(rng.random() < 0.5)
    amplitude = math.radians(rng.uniform(26.0, 32.0) if leave else rng.uniform(12.0, 30.0))
    phase_s = float(rng.uniform(0.0, 1.4))
    t, theta = pendulum_trace(amplitude, 4.5, duration_s + phase_s)
    theta = theta[round(phase_s * 1000.0):]
    t = t[:theta.size]
    geometry = small_geometry(amplitude, leave_frame_rad=math.radians(rng.uniform(17.0, 20.0))
                              if leave else None)
    effects = RenderEffects(
        background_grey=float(rng.uniform(grey_low, grey_high)), load_bgr=colour,
        sling_bgr=tuple(0.5 * c + 30.0 for c in colour),  # type: ignore[arg-type]
        noise_std=float(rng.uniform(0.0, 5.0)), exposure_fraction=float(rng.uniform(0.0, 0.5)),
        flicker_amplitude=float(rng.uniform(0.0, 0.06)), flicker_hz=float(rng.uniform(5.0, 12.0)),
        clutter_count=int(rng.integers(0, 25)), texture_std=float(rng.uniform(0.0, 8.0)),
        light_gradient=float(rng.uniform(0.0, 0.3)), focus_blur_px=float(rng.uniform(0.0, 0.8)),
        distractor=bool(rng.random() < 0.5), distractor_start_s=float(rng.uniform(0.2, 1.5)),
        distractor_duration_s=1.2, distractor_size_px=float(geometry.box_size_px[0] * 0.6),
        distractor_row_fraction=0.97, seed=seed)
    video = directory / f'scene_{seed}_{load}.avi'
    truth = read_truth_csv(render(video, t, theta, geometry, effects, 30.0,
                                  int(rng.integers(80, 96))))
    return RandomScene(video, geometry, truth, load, effects)


def truncated_video(directory: Path) -> tuple[Path, SceneGeometry]:
    """The first 1 MB of a 10 s, 301-frame MJPG swing (more than 2 MB whole)."""
    from slung_vision.render.planar import render_video as render
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 10.0)
    geometry = small_geometry(amplitude)
    whole = directory / 'whole.avi'
    render(whole, t, theta, geometry, RenderEffects(noise_std=4.0, seed=1), 30.0, 95)
    data = whole.read_bytes()
    assert len(data) > 2 * 2 ** 20, 'the whole video must be longer than the cut'
    cut = directory / 'cut.avi'
    cut.write_bytes(data[:2 ** 20])
    return cut, geometry
