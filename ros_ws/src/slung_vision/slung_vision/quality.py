"""How good one tracked run is: the static-lock guard and the per-run quality report.

Pure Python/numpy; no rclpy. :class:`TrackQuality` watches the measurements as they
come (so the node can report while it runs) and :meth:`TrackQuality.report` gives the
:class:`QualityReport` that ``slung-track`` prints and writes beside its CSV and the
node puts in /diagnostics. How a static lock is told from a load at rest is in
docs/vision.md ("Static lock or a load at rest").
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from slung_vision.stabilise import MotionRecord
from slung_vision.survey import MotionSurvey
from slung_vision.tracking import FrameMeasurement
from slung_vision.video import Truncation

#: A track whose centroid stays within this many pixels over the window is static [px].
STATIC_TOLERANCE_PX: float = 1.0

#: Share of the sampled frames with motion away from a static track that makes it a
#: lock rather than a load at rest [-]. A hand crossing once moves in fewer.
MOTION_ELSEWHERE_FRACTION: float = 0.25

#: Confidence of the frames of a static lock is multiplied by this [-].
STATIC_LOCK_CONFIDENCE_FACTOR: float = 0.1

#: Percentiles of the confidence in the report.
CONFIDENCE_PERCENTILES: tuple[int, ...] = (5, 25, 50, 75, 95)

#: Share of the frames lost above which the report raises ``lost_frames`` [-].
LOST_FLAG_FRACTION: float = 0.10

#: A run whose tracked angles stay within this (p5 to p95) raises ``constant_angle``:
#: the confidence then only says that a steady blob was found [deg].
CONSTANT_ANGLE_DEG: float = 0.5

#: Least tracked frames for the constant-angle check [-].
CONSTANT_ANGLE_MIN_FRAMES: int = 10

#: The flags that put the reported angles in doubt: ``slung-track --strict`` exits
#: with :data:`~slung_vision.errors.EXIT_FLAGGED` when one is raised. (``frames_at_edge``
#: is not one: the load leaving the view loses frames but biases none.)
STRICT_FLAGS: tuple[str, ...] = ('static_lock', 'lost_frames', 'constant_angle', 'truncated',
                                 'camera_motion_failed')


@dataclass(frozen=True)
class QualityReport:
    """The quality of one tracked run.

    Attributes
    ----------
    frames, tracked, lost : int
        Frames analysed, tracked and lost [-].
    lost_at_edge : int
        Lost frames with a candidate too close to the frame edge to be measured [-].
    occluded : int
        Lost frames marked occluded: the swing fitted before predicts the load [-].
    gate_refused : int
        Re-sightings refused as the load, too far from the prediction [-].
    confidence_percentiles : dict
        Confidence of the tracked frames at :data:`CONFIDENCE_PERCENTILES` (NaN if none).
    pivot_residual_px : float
        RMS residual of the pivot calibration [px]; NaN when the pivot was given.
    detector, detector_reason : str
        The detector tracked with and why it was chosen.
    static_lock : str
        What the static-lock guard found ('' when nothing).
    truncation : str
        The truncation line ('' for a whole video).
    lost_frames : str
        What the lost-frames check found ('' when at most :data:`LOST_FLAG_FRACTION`).
    constant_angle : str
        What the constant-angle check found ('' when the angle varies).
    camera_motion : str
        The camera's motion against the first frame (largest and p95 magnitude, frames
        where it could not be estimated), or why it was not followed ('' when
        stabilisation is off).
    flags : tuple of str
        ``'static_lock'``, ``'lost_frames'``, ``'constant_angle'``, ``'truncated'``,
        ``'camera_motion_failed'``, ``'frames_at_edge'``.
    """

    frames: int
    tracked: int
    lost: int
    lost_at_edge: int
    confidence_percentiles: dict[str, float]
    pivot_residual_px: float
    detector: str
    detector_reason: str
    static_lock: str = ''
    truncation: str = ''
    lost_frames: str = ''
    constant_angle: str = ''
    camera_motion: str = ''
    occluded: int = 0
    gate_refused: int = 0
    flags: tuple[str, ...] = field(default_factory=tuple)

    @property
    def doubts(self) -> tuple[str, ...]:
        """The raised flags that put the angles in doubt (:data:`STRICT_FLAGS`)."""
        return tuple(flag for flag in self.flags if flag in STRICT_FLAGS)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN as None)."""
        data = asdict(self)
        data['flags'] = list(self.flags)
        data['pivot_residual_px'] = None if math.isnan(self.pivot_residual_px) \
            else self.pivot_residual_px
        data['confidence_percentiles'] = {k: None if math.isnan(v) else v
                                          for k, v in self.confidence_percentiles.items()}
        return data

    def flat_values(self) -> dict[str, Any]:
        """Key/values for a DiagnosticStatus."""
        values: dict[str, Any] = {'frames': self.frames, 'tracked': self.tracked,
                                  'lost': self.lost, 'lost_at_edge': self.lost_at_edge,
                                  'occluded': self.occluded, 'gate_refused': self.gate_refused}
        values.update({f'confidence_{k}': v for k, v in self.confidence_percentiles.items()})
        values.update({'pivot_residual_px': self.pivot_residual_px, 'detector': self.detector,
                       'detector_reason': self.detector_reason,
                       'flags': ','.join(self.flags) or 'none',
                       'static_lock': self.static_lock, 'truncation': self.truncation,
                       'lost_frames': self.lost_frames, 'constant_angle': self.constant_angle,
                       'camera_motion': self.camera_motion})
        return values

    def lines(self) -> list[str]:
        """The report for people, a few lines."""
        p = self.confidence_percentiles
        counts = (f'{self.frames} frames: {self.tracked} tracked, {self.lost} lost '
                  f'({self.lost_at_edge} at the frame edge, {self.occluded} occluded: '
                  f'predicted, not measured; {self.gate_refused} re-sightings refused by the '
                  f'gate); confidence p5 {p["p5"]:.2f}, p50 {p["p50"]:.2f}, '
                  f'p95 {p["p95"]:.2f}')
        out = [counts, f'detector: {self.detector} ({self.detector_reason})']
        if not math.isnan(self.pivot_residual_px):
            out.append(f'pivot fit residual {self.pivot_residual_px:.3f} px')
        if self.camera_motion:
            out.append(('WARNING: ' if 'camera_motion_failed' in self.flags else '')
                       + self.camera_motion)
        for text in (self.static_lock, self.lost_frames, self.constant_angle, self.truncation):
            if text:
                out.append(f'WARNING: {text}')
        out.append(f'flags: {", ".join(self.flags) or "none"}')
        return out


class TrackQuality:
    """Watches a run's measurements: counts, confidences, and the static-lock guard.

    Parameters
    ----------
    survey : MotionSurvey
        Where things move in the video (:func:`slung_vision.autodetect.survey_motion`).
    window_frames : int
        Frames over which a centroid that does not move is a static lock (several
        expected periods of the swing).
    """

    def __init__(self, survey: MotionSurvey, window_frames: int) -> None:
        self.survey = survey
        self.window_frames = max(2, int(window_frames))
        self._recent: deque[tuple[int, float, float]] = deque(maxlen=self.window_frames)
        self._all_tracked: list[tuple[int, float, float]] = []
        self.frames = 0
        self.lost_at_edge = 0
        self.confidences: list[float] = []
        self.locked_from: int | None = None   # first frame index of the static lock
        self.found_at: int | None = None      # frame at which observe() found it
        self.lock_centre: tuple[float, float] | None = None
        self.lock_text = ''
        self._angles_deg: list[float] = []
        self._camera_magnitudes: list[float] = []
        self._camera_failed: list[int] = []
        #: Why the camera's motion is not followed ('' when it is, or stabilisation is off).
        self.camera_unavailable = ''
        self.occluded = 0
        #: Re-sightings the occlusion gate refused (set by the session) [-].
        self.gate_refused = 0

    def observe(self, measurement: FrameMeasurement, at_edge: bool = False) -> FrameMeasurement:
        """Count a frame; return it with its confidence lowered when in a static lock."""
        self.frames += 1
        if measurement.lost:
            self.lost_at_edge += at_edge
            self.occluded += measurement.occluded
            return measurement
        point = (measurement.frame_index, measurement.centroid_u_px, measurement.centroid_v_px)
        self._recent.append(point)
        if len(self._all_tracked) < 100000:
            self._all_tracked.append(point)
        if self.locked_from is None and len(self._recent) == self.window_frames \
                and self._check(list(self._recent),
                                f'over the last {self.window_frames} tracked frames'):
            self.found_at = measurement.frame_index
        if self.locked_from is not None and self.lock_centre is not None and math.hypot(
                point[1] - self.lock_centre[0],
                point[2] - self.lock_centre[1]) <= 3.0 * STATIC_TOLERANCE_PX:
            measurement = replace(measurement, confidence=measurement.confidence
                                  * STATIC_LOCK_CONFIDENCE_FACTOR)
        self.confidences.append(measurement.confidence)
        angle = measurement.swing_angle_rad if math.isfinite(measurement.swing_angle_rad) \
            else measurement.trailing_angle_rad
        if math.isfinite(angle) and len(self._angles_deg) < 100000:
            self._angles_deg.append(math.degrees(angle))
        return measurement

    def observe_camera(self, record: MotionRecord) -> None:
        """Count one frame's camera motion."""
        if record.estimated:
            self._camera_magnitudes.append(record.magnitude_px)
        elif len(self._camera_failed) < 100000:
            self._camera_failed.append(record.frame_index)

    def _camera_text(self) -> str:
        if self.camera_unavailable:
            return (f'camera motion not followed: {self.camera_unavailable}; the angles '
                    'assume a fixed camera')
        if not self._camera_magnitudes and not self._camera_failed:
            return ''
        magnitudes = np.array(self._camera_magnitudes) if self._camera_magnitudes \
            else np.zeros(1)
        failed = self._camera_failed
        text = (f'camera motion against the first frame: up to {magnitudes.max():.1f} px '
                f'(p95 {np.percentile(magnitudes, 95):.1f} px); estimated in every frame')
        if failed:
            listed = ', '.join(str(k) for k in failed[:10]) + (', ...' if len(failed) > 10
                                                                else '')
            text = text.replace('estimated in every frame',
                                f'not estimated in {len(failed)} frames ({listed}), lost')
        return text

    def _static(self, points: list[tuple[int, float, float]]) -> tuple[float, float] | None:
        """Median centroid when 90 % of the points stay within the tolerance of it, else
        None (a load passing over the patch may pull a few frames off it)."""
        u = np.array([p[1] for p in points])
        v = np.array([p[2] for p in points])
        centre = float(np.median(u)), float(np.median(v))
        if np.percentile(np.hypot(u - centre[0], v - centre[1]), 90) > STATIC_TOLERANCE_PX:
            return None
        return centre

    def _check(self, points: list[tuple[int, float, float]], where: str) -> bool:
        """Look for a static lock over ``points``; True when one is found (and set)."""
        centre = self._static(points)
        if centre is None:
            return False
        blobs = [b for bs in self.survey.blobs for b in bs]
        size = math.sqrt(float(np.median([b.area_px for b in blobs]))) if blobs else 10.0
        fraction = self.survey.motion_away_fraction(centre[0], centre[1], max(10.0, size))
        if fraction < MOTION_ELSEWHERE_FRACTION:
            return False   # nothing else moves: a load at rest
        self.locked_from = points[0][0]
        self.lock_centre = centre
        self.lock_text = (f'static lock: the tracked centroid stays within '
                          f'{STATIC_TOLERANCE_PX:g} px of ({centre[0]:.1f}, {centre[1]:.1f}) '
                          f'{where} (from frame {points[0][0]}) while something moves elsewhere '
                          f'in {fraction:.0%} of the sampled frames: the tracker is likely '
                          f'locked onto the background; '
                          f'confidence x{STATIC_LOCK_CONFIDENCE_FACTOR:g}')
        return True

    def finish(self) -> None:
        """At the end: a video shorter than the window is judged over all its frames."""
        if self.locked_from is None and len(self._all_tracked) >= 10 \
                and len(self._all_tracked) < self.window_frames:
            self._check(self._all_tracked, 'over the whole video')

    def apply_lock(self, measurements: list[FrameMeasurement]) -> list[FrameMeasurement]:
        """Lower the confidence of the lock's frames before it was found (offline use)."""
        if self.locked_from is None:
            return measurements
        end = self.found_at if self.found_at is not None else math.inf
        u, v = self.lock_centre if self.lock_centre is not None else (math.nan, math.nan)
        out = [replace(m, confidence=m.confidence * STATIC_LOCK_CONFIDENCE_FACTOR)
               if not m.lost and self.locked_from <= m.frame_index < end
               and math.hypot(m.centroid_u_px - u, m.centroid_v_px - v) <= 3.0 * STATIC_TOLERANCE_PX
               else m for m in measurements]
        self.confidences = [m.confidence for m in out if not m.lost]
        return out

    def report(self, detector: str, reason: str, pivot_residual_px: float,
               truncation: Truncation | None) -> QualityReport:
        """The quality report of the frames observed so far."""
        confidences = np.array(self.confidences)
        tracked = int(confidences.size)
        percentiles = {f'p{q}': float(np.percentile(confidences, q)) if tracked else math.nan
                       for q in CONFIDENCE_PERCENTILES}
        lost = self.frames - tracked
        lost_text = ''
        if self.frames and lost > LOST_FLAG_FRACTION * self.frames:
            lost_text = (f'lost frames: {lost} of {self.frames} ({lost / self.frames:.0%}) '
                         f'lost, more than {LOST_FLAG_FRACTION:.0%}; the angles of the rest '
                         'may be those of what the detector could see')
        constant_text = self._constant_angle_text(percentiles['p50'])
        flags = []
        if self.lock_text:
            flags.append('static_lock')
        if lost_text:
            flags.append('lost_frames')
        if constant_text:
            flags.append('constant_angle')
        if truncation is not None:
            flags.append('truncated')
        if self._camera_failed:
            flags.append('camera_motion_failed')
        if self.lost_at_edge:
            flags.append('frames_at_edge')
        return QualityReport(self.frames, tracked, lost, self.lost_at_edge,
                             percentiles, pivot_residual_px, detector, reason, self.lock_text,
                             truncation.describe() if truncation is not None else '',
                             lost_text, constant_text, self._camera_text(), self.occluded,
                             self.gate_refused, tuple(flags))

    def _constant_angle_text(self, median_confidence: float) -> str:
        """The constant-angle line, or '' when the tracked angle varies."""
        if len(self._angles_deg) < CONSTANT_ANGLE_MIN_FRAMES:
            return ''
        low, high = np.percentile(self._angles_deg, [5, 95])
        if high - low >= CONSTANT_ANGLE_DEG:
            return ''
        return (f'constant angle: the angle stays within {high - low:.2f} deg (p5 to p95, '
                f'about {0.5 * (low + high):.1f} deg) over {len(self._angles_deg)} tracked '
                f'frames; the median confidence {median_confidence:.2f} says only that a '
                'steady blob was found, not that it is the load (a load at rest, or a '
                'static object)')
