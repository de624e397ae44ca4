"""Track ArUco markers through a video, each marker's 6-DOF pose frame to frame.

Pure numpy/OpenCV; no rclpy. For footage that is not of the tunnel box (a public clip of
markers, a moving camera or a moving sheet): each frame the markers of one dictionary
are detected, their corners re-found from the edges (:func:`.corners.refine_corners`)
and each marker solved alone with IPPE_SQUARE. Of its two solutions (a plane square's
mirror ambiguity) the one that fits its corners clearly better is kept; if neither does,
the one nearer the marker's rotation in the previous frame, when it is clearly nearer
(a flip avoided, if that is the one that fits slightly worse). Otherwise -- no previous
rotation, or both as near it, as near face-on where the two branches meet -- the
lower-error one is kept and the marker flagged AMBIGUOUS.

Marker size: with a known side [m] the translation is metric; with an assumed one it is
relative (scaled by true/assumed size) and the rotation is unaffected. Intrinsics: given,
or :func:`assumed_intrinsics` (principal point at the centre, focal length from an
assumed horizontal field of view, no distortion) -- then the rotation carries that error.

Jumps: a frame-to-frame rotation change above ``max(jump_floor_deg, jump_factor * p95)``
of the track's own changes (:func:`summarize`).
"""
from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics
from slung_vision.errors import SlungVisionError
from slung_vision.pose.corners import refine_corners


class TrackFlag(enum.IntFlag):
    """What happened to a marker in a frame."""

    NONE = 0
    #: The marker was seen before (within memory) and is not found now.
    LOST = 1
    #: Both IPPE solutions fit and neither their errors nor continuity (no previous
    #: rotation, or both about as near it) decided: the lower-error one was kept.
    AMBIGUOUS = 2
    #: The rotation changed by more than the jump threshold since the previous frame.
    JUMP = 4
    #: Continuity kept the solution that fits slightly worse: the lower-error one was
    #: further than ``continuity_margin_deg`` beyond it from the previous rotation.
    FLIP_AVOIDED = 8
    #: The edge refinement failed; ArUco's subpixel corners were used.
    UNREFINED = 16


@dataclass(frozen=True)
class TrackConfig:
    """What :class:`MarkerTracker` needs.

    Attributes
    ----------
    dictionary : str
        The cv2.aruco dictionary name, e.g. ``'DICT_6X6_1000'``.
    marker_size_m : float
        The black square's side [m]; an assumed 1.0 makes the translation relative.
    marker_ids : frozenset[int] | None
        The ids to track; None tracks every id of the dictionary seen.
    clear_error_ratio : float
        The two IPPE solutions "differ clearly" when the worse one's RMS error is this
        many times the better one's and above ``clear_error_floor_px``.
    clear_error_floor_px : float
        Below this RMS error [px] both solutions fit (noise level), whatever the ratio.
    continuity_margin_deg : float
        Continuity overrules the lower-error solution only if that one is this much
        further from the previous rotation than the other; within it (the two branches
        close, near face-on) the lower-error one is kept and the marker flagged AMBIGUOUS.
    memory_frames : int
        The previous rotation is used for continuity if seen this many frames back.
    jump_factor, jump_floor_deg : float
        A change above ``max(jump_floor_deg, jump_factor * p95)`` is a jump.
    min_side_px : float
        Markers with a shorter side are ignored [px].
    """

    dictionary: str
    marker_size_m: float = 1.0
    marker_ids: frozenset[int] | None = None
    clear_error_ratio: float = 3.0
    clear_error_floor_px: float = 0.5
    continuity_margin_deg: float = 5.0
    memory_frames: int = 5
    jump_factor: float = 3.0
    jump_floor_deg: float = 2.0
    min_side_px: float = 8.0

    def __post_init__(self) -> None:
        if not hasattr(cv2.aruco, self.dictionary) or not self.dictionary.startswith('DICT_'):
            raise SlungVisionError(f'marker track: unknown ArUco dictionary {self.dictionary!r}')
        for name in ('marker_size_m', 'clear_error_ratio', 'clear_error_floor_px',
                     'continuity_margin_deg', 'jump_factor', 'jump_floor_deg', 'min_side_px'):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'marker track {name}={value!r} must be positive')
        if int(self.memory_frames) != self.memory_frames or self.memory_frames < 1:
            raise SlungVisionError(f'marker track memory_frames={self.memory_frames!r} must '
                                   'be a positive integer')


class MarkerObservation(NamedTuple):
    """One marker's pose in one frame (camera frame: x right, y down, z forward)."""

    marker_id: int
    #: The four corners used [px], shape (4, 2), ArUco order.
    corners_px: np.ndarray
    #: Rotation marker -> camera, shape (3, 3).
    rotation: np.ndarray
    #: The marker centre in the camera frame [m, or relative], shape (3,).
    translation_m: np.ndarray
    #: RMS reprojection error of the chosen solution over the four corners [px].
    error_px: float
    #: The other IPPE solution's RMS error [px].
    other_error_px: float
    #: Rotation change since the marker's previous pose [deg]; nan if none in memory.
    step_deg: float
    flags: TrackFlag


class TrackFrame(NamedTuple):
    """One frame of the track."""

    frame_index: int
    #: Ids of the dictionary detected (tracked or not), sorted.
    ids_seen: tuple[int, ...]
    observations: tuple[MarkerObservation, ...]
    #: Ids lost this frame (seen within memory, not now).
    lost_ids: tuple[int, ...]

    @property
    def flags(self) -> TrackFlag:
        """The union of the observations' flags, LOST if a marker was lost."""
        out = TrackFlag.LOST if self.lost_ids else TrackFlag.NONE
        for obs in self.observations:
            out |= obs.flags
        return out


class TrackSummary(NamedTuple):
    """How consistent a track is."""

    frames: int
    frames_with_pose: int
    observations: int
    error_p50_px: float
    error_p95_px: float
    error_max_px: float
    step_p50_deg: float
    step_p95_deg: float
    step_max_deg: float
    #: The jump threshold used: max(jump_floor_deg, jump_factor * step_p95_deg).
    jump_threshold_deg: float
    jumps: int
    ambiguous: int
    flips_avoided: int
    lost_events: int


def assumed_intrinsics(width_px: int, height_px: int, horizontal_fov_deg: float
                       ) -> CameraIntrinsics:
    """Intrinsics for footage without calibration: principal point at the image centre,
    square pixels, focal length from an assumed horizontal field of view, no distortion."""
    return CameraIntrinsics.ideal(width_px, height_px, horizontal_fov_deg)


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation a^T b [deg]."""
    cosine = 0.5 * (float(np.trace(a.T @ b)) - 1.0)
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))


class _Solution(NamedTuple):
    rotation: np.ndarray
    translation_m: np.ndarray
    error_px: float


class MarkerTracker:
    """Frame-by-frame marker poses with IPPE disambiguation by continuity."""

    def __init__(self, config: TrackConfig, intrinsics: CameraIntrinsics) -> None:
        self._config = config
        self._intrinsics = intrinsics
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, config.dictionary))
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self._cells = int(dictionary.markerSize) + 2
        half = 0.5 * config.marker_size_m
        self._square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                                 [-half, -half, 0.0]])
        self._previous: dict[int, tuple[int, np.ndarray]] = {}

    def update(self, image: np.ndarray, frame_index: int) -> TrackFrame:
        """Detect and solve the markers in one frame (BGR or grey)."""
        grey = np.asarray(image)
        if grey.ndim == 3:
            grey = cv2.cvtColor(grey, cv2.COLOR_BGR2GRAY)
        if grey.shape != (self._intrinsics.height_px, self._intrinsics.width_px):
            raise SlungVisionError(
                f'marker track: frame {frame_index} of shape {np.asarray(image).shape} is not '
                f'the camera\'s {self._intrinsics.width_px} x {self._intrinsics.height_px}')
        corners, ids, _ = self._detector.detectMarkers(grey)
        seen: dict[int, np.ndarray] = {}
        if ids is not None:
            for quad, marker_id in zip(corners, np.asarray(ids).reshape(-1)):
                key = int(marker_id)
                wanted = self._config.marker_ids is None or key in self._config.marker_ids
                if wanted and key not in seen:  # a duplicate id is ignored
                    seen[key] = np.asarray(quad, dtype=float).reshape(4, 2)
        observations = []
        for key, quad in sorted(seen.items()):
            sides = np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)
            if float(sides.min()) < self._config.min_side_px:
                continue
            observations.append(self._observe(grey, key, quad, frame_index))
        recent = [i for i, (f, _) in self._previous.items()
                  if 0 < frame_index - f <= self._config.memory_frames]
        kept = {o.marker_id for o in observations}
        lost = tuple(sorted(i for i in recent if i not in kept and
                            self._previous[i][0] == frame_index - 1))
        ids_seen = tuple(sorted(int(i) for i in np.asarray(ids).reshape(-1))) \
            if ids is not None else ()
        return TrackFrame(frame_index, ids_seen, tuple(observations), lost)

    def _solutions(self, quad: np.ndarray) -> list[_Solution]:
        k, dist = self._intrinsics.camera_matrix, self._intrinsics.distortion_vector
        _, rvecs, tvecs, _ = cv2.solvePnPGeneric(self._square, quad, k, dist,
                                                 flags=cv2.SOLVEPNP_IPPE_SQUARE)
        out = []
        for rvec, tvec in zip(rvecs, tvecs):
            projected, _ = cv2.projectPoints(self._square, rvec, tvec, k, dist)
            residual = projected.reshape(4, 2) - quad
            error = math.sqrt(float(np.mean(np.sum(residual ** 2, axis=1))))
            rotation, _ = cv2.Rodrigues(rvec)
            out.append(_Solution(rotation, np.asarray(tvec, dtype=float).reshape(3), error))
        out.sort(key=lambda s: s.error_px)
        return out

    def _observe(self, grey: np.ndarray, marker_id: int, quad: np.ndarray,
                 frame_index: int) -> MarkerObservation:
        cfg = self._config
        flags = TrackFlag.NONE
        refined = refine_corners(grey, quad, self._cells, self._intrinsics)
        if refined is None:
            flags |= TrackFlag.UNREFINED
        else:
            quad = refined
        solutions = self._solutions(quad)
        best = solutions[0]
        other_error = solutions[1].error_px if len(solutions) > 1 else math.inf
        clear = (other_error > cfg.clear_error_floor_px
                 and other_error > cfg.clear_error_ratio * best.error_px)
        previous = self._previous.get(marker_id)
        in_memory = (previous is not None
                     and 0 < frame_index - previous[0] <= cfg.memory_frames)
        index = 0
        step = math.nan
        if in_memory:
            assert previous is not None
            steps = [rotation_angle_deg(previous[1], s.rotation) for s in solutions]
            if not clear and len(steps) > 1:
                if steps[1] + cfg.continuity_margin_deg < steps[0]:
                    index = 1  # the lower-error solution would be a flip
                    flags |= TrackFlag.FLIP_AVOIDED
                elif steps[0] <= steps[1] + cfg.continuity_margin_deg \
                        and steps[1] <= steps[0] + cfg.continuity_margin_deg:
                    flags |= TrackFlag.AMBIGUOUS  # both as near: near face-on
            step = steps[index]
        elif not clear and len(solutions) > 1:
            flags |= TrackFlag.AMBIGUOUS
        chosen = solutions[index]
        other = [s.error_px for k, s in enumerate(solutions) if k != index]
        self._previous[marker_id] = (frame_index, chosen.rotation)
        return MarkerObservation(marker_id, quad, chosen.rotation, chosen.translation_m,
                                 chosen.error_px, other[0] if other else math.inf, step, flags)


def _percentiles(values: list[float]) -> tuple[float, float, float]:
    if not values:
        return math.nan, math.nan, math.nan
    data = np.asarray(values, dtype=float)
    return (float(np.percentile(data, 50)), float(np.percentile(data, 95)),
            float(data.max()))


def summarize(frames: list[TrackFrame], config: TrackConfig
              ) -> tuple[list[TrackFrame], TrackSummary]:
    """The frames with JUMP flags set, and the summary. The jump threshold is
    ``max(jump_floor_deg, jump_factor * p95)`` of all the track's rotation changes."""
    observations = [o for f in frames for o in f.observations]
    steps = [o.step_deg for o in observations if math.isfinite(o.step_deg)]
    step_p50, step_p95, step_max = _percentiles(steps)
    threshold = max(config.jump_floor_deg,
                    config.jump_factor * (step_p95 if math.isfinite(step_p95) else 0.0))
    flagged = []
    for frame in frames:
        obs = tuple(o._replace(flags=o.flags | TrackFlag.JUMP)
                    if math.isfinite(o.step_deg) and o.step_deg > threshold else o
                    for o in frame.observations)
        flagged.append(frame._replace(observations=obs))
    flagged_obs = [o for f in flagged for o in f.observations]
    err_p50, err_p95, err_max = _percentiles([o.error_px for o in observations])
    return flagged, TrackSummary(
        frames=len(frames),
        frames_with_pose=sum(1 for f in frames if f.observations),
        observations=len(observations),
        error_p50_px=err_p50, error_p95_px=err_p95, error_max_px=err_max,
        step_p50_deg=step_p50, step_p95_deg=step_p95, step_max_deg=step_max,
        jump_threshold_deg=threshold,
        jumps=sum(1 for o in flagged_obs if o.flags & TrackFlag.JUMP),
        ambiguous=sum(1 for o in observations if o.flags & TrackFlag.AMBIGUOUS),
        flips_avoided=sum(1 for o in observations if o.flags & TrackFlag.FLIP_AVOIDED),
        lost_events=sum(len(f.lost_ids) for f in frames))


def track_frames(images: Iterable[np.ndarray], config: TrackConfig,
                 intrinsics: CameraIntrinsics) -> tuple[list[TrackFrame], TrackSummary]:
    """Track the markers through ``images`` (frame index = position) and summarize."""
    tracker = MarkerTracker(config, intrinsics)
    frames = [tracker.update(image, index) for index, image in enumerate(images)]
    return summarize(frames, config)


def read_video(path: str, max_frames: int | None = None, start_frame: int = 0
               ) -> Iterator[np.ndarray]:
    """The frames of a video file (BGR), from ``start_frame``, at most ``max_frames``."""
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise SlungVisionError(f'marker track: cannot open video {path!r}')
    try:
        count = 0
        index = 0
        while max_frames is None or count < max_frames:
            ok, frame = capture.read()
            if not ok:
                break
            if index >= start_frame:
                count += 1
                yield frame
            index += 1
        if count == 0:
            raise SlungVisionError(f'marker track: no frames read from {path!r}')
    finally:
        capture.release()


def normal_spread_deg(frame: TrackFrame) -> float:
    """The largest angle between two markers' face normals in ``frame`` [deg]; nan with
    fewer than two markers. For markers on one flat sheet this is a check of the poses
    (and of the intrinsics) that needs no ground truth: it should be near 0."""
    normals = [o.rotation[:, 2] for o in frame.observations]
    if len(normals) < 2:
        return math.nan
    return max(math.degrees(math.acos(min(1.0, max(-1.0, float(a @ b)))))
               for k, a in enumerate(normals) for b in normals[k + 1:])
