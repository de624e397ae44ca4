"""Find the pivot pixel: the centre of the arc the load's centroid sweeps.

Pure numpy/scipy; no rclpy. On a rigid sling the centroid moves on a circle about the
pivot, so a least-squares circle fit of the centroids over a swing gives the pivot
(and the radius in pixels). The algebraic (Kasa) fit gives the start; a geometric fit
(scipy.optimize.least_squares on the radial residuals) refines it, since the algebraic
fit is biased on a short arc.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import scipy.optimize

from slung_vision.errors import RefusedToGuess, SlungVisionError
from slung_vision.stabilise import CameraMotion
from slung_vision.tracking import FrameTracker, TrackerConfig
from slung_vision.video import Frame, iter_frames

#: Least arc, seen from the fitted pivot, that gives a usable pivot [deg].
MIN_ARC_DEG: float = 8.0

#: The arc the centroids span is cut into this many equal bins [-] ...
ARC_BINS: int = 10

#: ... of which at least this many must hold a centroid [-]: a load seen only near the
#: ends of its swing (two clusters) leaves the circle free to pass through both at any
#: radius, so its centre is a guess.
MIN_OCCUPIED_BINS: int = 7

#: Least share of the calibration frames in which the load must be tracked [-]: fewer,
#: and the arc is only the part of the swing the detector could see (one side of it).
MIN_TRACKED_FRACTION: float = 0.5

#: Axial view: least share of the arc on the smaller side of the fitted pivot's
#: vertical [-]. A swing seen from along the tunnel crosses the vertical; an arc on one
#: side is one side of the swing (the other lost), and its centre is biased.
MIN_SIDE_FRACTION: float = 0.2

#: Largest RMS residual of the centroids about the fitted circle, as a share of its
#: radius (and at least :data:`MIN_RESIDUAL_LIMIT_PX`) [-]: a centroid that moves along
#: the sling across the swing (a see-through top in shade on one side) bends the arc,
#: and the circle's centre then is off by tens of pixels.
MAX_RESIDUAL_FRACTION: float = 0.005

#: The residual always allowed [px].
MIN_RESIDUAL_LIMIT_PX: float = 1.0

#: What the refusals of the calibration suggest.
GIVE_PIVOT = 'give the pivot with --pivot-u-px/--pivot-v-px (pivot_u_px/pivot_v_px)'


@dataclass(frozen=True)
class PivotFit:
    """A pivot found from centroids.

    Attributes
    ----------
    pivot_u_px, pivot_v_px : float
        The pivot pixel [px].
    radius_px : float
        Pivot-to-centroid distance [px].
    residual_rms_px : float
        RMS radial residual of the centroids about the circle [px].
    arc_deg : float
        Angle the centroids span, seen from the pivot [deg].
    sample_count : int
        Centroids used [-].
    """

    pivot_u_px: float
    pivot_v_px: float
    radius_px: float
    residual_rms_px: float
    arc_deg: float
    sample_count: int


def fit_pivot(u_px: Iterable[float], v_px: Iterable[float],
              min_arc_deg: float = MIN_ARC_DEG, axial: bool = False) -> PivotFit:
    """Least-squares circle through centroids; its centre is the pivot.

    The fit is refused (:class:`~slung_vision.errors.RefusedToGuess`) when the
    centroids do not determine the centre: fewer than :data:`MIN_TRACKED_FRACTION` of
    the frames tracked, an arc shorter than ``min_arc_deg``, centroids in clusters
    (fewer than :data:`MIN_OCCUPIED_BINS` of :data:`ARC_BINS` equal parts of the arc
    hold one), centroids off the circle by more than :data:`MAX_RESIDUAL_FRACTION` of
    its radius, or, for an axial camera, an arc on one side of the vertical.

    Parameters
    ----------
    u_px, v_px : array_like
        Centroids, shape (n,) each [px], one per calibration frame; NaN entries (lost
        frames) are skipped.
    min_arc_deg : float
        Least arc the centroids must span about the fitted centre [deg]; shorter arcs
        leave the centre ill-determined along the sling.
    axial : bool
        The camera looks along the tunnel axis (the swing crosses the vertical).

    Returns
    -------
    PivotFit
        The pivot, the radius and the quality of the fit.

    Raises
    ------
    SlungVisionError
        Too few finite centroids, collinear centroids.
    RefusedToGuess
        Too few frames tracked, an arc too short, in clusters or one-sided.
    """
    u = np.asarray(list(u_px), dtype=float)
    v = np.asarray(list(v_px), dtype=float)
    if u.shape != v.shape or u.ndim != 1:
        raise SlungVisionError(f'centroid arrays u {u.shape} and v {v.shape} must be 1-D and equal')
    keep = np.isfinite(u) & np.isfinite(v)
    frames = u.size
    u, v = u[keep], v[keep]
    if u.size < 5:
        raise SlungVisionError(f'pivot fit needs at least 5 tracked centroids, got {u.size}')
    if u.size < MIN_TRACKED_FRACTION * frames:
        raise RefusedToGuess(
            f'pivot calibration refused: the load was tracked in {u.size} of {frames} '
            f'calibration frames (less than {MIN_TRACKED_FRACTION:.0%}), so the arc is only '
            f'the part of the swing the detector saw; {GIVE_PIVOT}')
    # Kasa: u^2 + v^2 + D u + E v + F = 0, linear in (D, E, F); centred for conditioning.
    u_mean, v_mean = u.mean(), v.mean()
    du, dv = u - u_mean, v - v_mean
    design = np.column_stack([du, dv, np.ones_like(du)])
    rhs = -(du ** 2 + dv ** 2)
    solution, _, rank, _ = np.linalg.lstsq(design, rhs, rcond=None)
    if rank < 3:
        raise SlungVisionError('pivot fit: the centroids are collinear or coincide')
    centre = np.array([-0.5 * solution[0], -0.5 * solution[1]])
    radius_sq = centre @ centre - solution[2]
    if not (np.all(np.isfinite(centre)) and radius_sq > 0.0):
        raise SlungVisionError('pivot fit: the centroids do not lie on an arc')

    def residuals(params: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, np.hypot(du - params[0], dv - params[1]) - params[2])

    result = scipy.optimize.least_squares(residuals, np.array([*centre, math.sqrt(radius_sq)]))
    cu, cv, radius = result.x
    residual_rms = float(np.sqrt(np.mean(residuals(result.x) ** 2)))
    residual_limit = max(MIN_RESIDUAL_LIMIT_PX, MAX_RESIDUAL_FRACTION * abs(radius))
    if residual_rms > residual_limit:
        raise RefusedToGuess(
            f'pivot calibration refused: the centroids lie {residual_rms:.2f} px (RMS) off '
            f'the fitted circle of radius {abs(radius):.1f} px, more than {residual_limit:.2f} '
            'px: they do not sweep one arc (the load looks different across its swing, or '
            f'the sling is not rigid); {GIVE_PIVOT}')
    angles = np.arctan2(du - cu, dv - cv)
    # The load hangs below the pivot, so the angles stay well inside (-pi, pi).
    arc = math.degrees(float(np.ptp(angles)))
    if arc < min_arc_deg:
        raise RefusedToGuess(
            f'pivot calibration refused: the centroids span {arc:.1f} deg about the fitted '
            f'pivot, less than {min_arc_deg} deg; use a larger swing or {GIVE_PIVOT}')
    bins = np.floor((angles - angles.min()) / max(float(np.ptp(angles)), 1e-12) * ARC_BINS)
    occupied = len(set(np.minimum(bins, ARC_BINS - 1).astype(int).tolist()))
    if occupied < MIN_OCCUPIED_BINS:
        raise RefusedToGuess(
            f'pivot calibration refused: the {u.size} centroids lie in clusters ({occupied} '
            f'of {ARC_BINS} equal parts of their {arc:.1f} deg arc hold one, fewer than '
            f'{MIN_OCCUPIED_BINS}): the load was seen only on parts of its swing, which do '
            f'not fix the circle; {GIVE_PIVOT}')
    low, high = math.degrees(float(angles.min())), math.degrees(float(angles.max()))
    if axial and min(max(high, 0.0), max(-low, 0.0)) < MIN_SIDE_FRACTION * arc:
        raise RefusedToGuess(
            f'pivot calibration refused: the centroids span {low:.1f}..{high:.1f} deg about '
            f'the fitted pivot, mostly on one side of its vertical (an axial swing crosses '
            f'it): one side of the swing was not tracked; {GIVE_PIVOT}')
    return PivotFit(pivot_u_px=float(cu + u_mean), pivot_v_px=float(cv + v_mean),
                    radius_px=float(abs(radius)),
                    residual_rms_px=residual_rms,
                    arc_deg=arc, sample_count=int(u.size))


def calibrate_pivot(video_path: str | Path, config: TrackerConfig, max_frames: int = 0,
                    min_arc_deg: float = MIN_ARC_DEG,
                    camera: Callable[[Frame], CameraMotion | None] | None = None) -> PivotFit:
    """Track a video with the pivot unknown and fit the pivot to the centroids' arc.

    Parameters
    ----------
    video_path : str or Path
        A video of the load swinging (a rigid sling, at least ``min_arc_deg`` of arc).
    config : TrackerConfig
        Detection settings; its pivot is ignored.
    max_frames : int
        Frames to use from the start; 0 for all.
    min_arc_deg : float
        See :func:`fit_pivot` (which refuses what does not fix the pivot; the view is
        ``config.camera_view``).
    camera : callable, optional
        ``camera(frame)``: the camera's motion of each frame, in order (the centroids
        and so the pivot are then in the first frame's coordinates); a frame whose
        motion is not estimated is skipped as lost.

    Returns
    -------
    PivotFit
        The fitted pivot.
    """
    tracker = FrameTracker(config.with_pivot(math.nan, math.nan))
    u_values, v_values = [], []
    for frame in iter_frames(video_path):
        if max_frames and frame.index >= max_frames:
            break
        motion = camera(frame) if camera is not None else None
        if motion is not None and not motion.estimated:
            u_values.append(math.nan)
            v_values.append(math.nan)
            continue
        measurement = tracker.analyse(frame.image, frame.index, frame.time_s, motion)
        u_values.append(measurement.centroid_u_px)
        v_values.append(measurement.centroid_v_px)
    return fit_pivot(u_values, v_values, min_arc_deg, config.axial)
