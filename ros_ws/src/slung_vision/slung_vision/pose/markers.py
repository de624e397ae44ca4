"""The box's pose from the ArUco/AprilTag markers on it, seen by one calibrated camera.

Pure numpy/OpenCV; no rclpy. Each frame: detect the layout's markers (subpixel
corners), drop those too small or seen edge-on, solve one PnP over all kept corners,
refine it (Levenberg-Marquardt), gate its RMS reprojection error, check it against the
sling (the box centre on the sphere |c| = l about the pivot, the box's z axis along the
sling), and turn it into the tunnel frame with the camera's pose.

A single marker (a plane square) has two poses that fit its corners nearly equally
(IPPE_SQUARE gives both): the estimator keeps the one that fits and hangs on the sling;
if both do, the one near the previous frame's pose; if that does not decide either it
refuses the frame (INCONSISTENT) instead of guessing. Several markers are solved with
SQPNP and every marker's IPPE poses as starts, and the best refined fit is kept (the
previous pose alone when it refines to a clear fit). With a recent pose the markers are
looked for in a window around the box's projection at it (the whole frame when that
fails; :mod:`.marker_window`): ~2 ms a 640 x 480 frame against ~6-9 over the whole frame
with every start.

Corners: ArUco's subpixel corners are biased by ~0.3 px (up to 1 px oblique) on a clean
render; :func:`.corners.refine_corners` re-finds each edge (50 % crossings, a line fit in
the undistorted image) and intersects them: ~0.05 px.

Roll and pitch: of the three ways tried against rendered truth (free-yaw run, axial and
side cameras at 1.2 m, 640 x 480, 10 cm markers; tests/vision/test_pose_markers.py), the
free 6-DOF pose's rotation (:func:`pose_from_rotation`) is poor for the angle that tilts
the markers out of the image plane (pitch 0.24 deg RMS from the axial camera, roll 0.19
from the side one), its centre (:func:`swing_pitch_from_centre`) is ~0.05 deg on both,
and a second fit of the three angles alone with the box hanging on the sling (centre at
R (0, 0, -l); ``RollPitchSource.SLING``, the default; :mod:`.sling_fit`) is best on every
angle: roll 0.02-0.03, pitch 0.02, yaw 0.08-0.12 deg RMS against the free pose's yaw
0.29. It relies on the camera's pose in the tunnel and on l: a pose that fits the
markers but not on the sling is INCONSISTENT. Yaw comes from the same fit, unambiguous.
No filter here (see :mod:`.filter`).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics, CameraPose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.corners import refine_corners
from slung_vision.pose.kinematics import (
    BoxPose,
    box_rotation,
    pose_from_rotation,
    swing_pitch_from_centre,
)
from slung_vision.pose.layout import FACE_AXES, MarkerLayout, MarkerSpec
from slung_vision.pose.marker_window import ImageWindow, MarkerWindow, PoseMemory, window_grey
from slung_vision.pose.sling_fit import fit_on_sling


class RollPitchSource(enum.Enum):
    """Where roll and pitch are taken from."""

    #: The box rotation's z axis (:func:`pose_from_rotation`).
    ROTATION = 'rotation'
    #: The box centre's direction from the pivot (:func:`swing_pitch_from_centre`).
    CENTRE = 'centre'
    #: A second fit of the three angles alone, the box hanging on the sling (centre at
    #: R (0, 0, -l)); yaw from the same fit.
    SLING = 'sling'


@dataclass(frozen=True)
class MarkerPoseConfig:
    """What :class:`MarkerPoseEstimator` needs.

    Attributes
    ----------
    layout, intrinsics, camera_pose
        The markers on the box, the camera's lens and its pose in the tunnel.
    centre_distance_m : float
        l, pivot to box centre [m].
    reprojection_gate_px : float
        Largest RMS reprojection error of a pose that is kept [px].
    edge_on_limit_deg : float
        A marker whose face normal is further than this from the line of sight is dropped.
    min_marker_side_px : float
        A marker whose shortest detected side is shorter is dropped [px].
    sphere_tolerance_m : float
        Largest ||c| - l| of the box centre c before the pose is INCONSISTENT [m].
    sling_axis_tolerance_deg : float
        Largest angle between the box's z axis and the sling (pivot to centre, reversed).
    distinct_pose_deg : float
        Two fitting poses further apart than this (rotation angle) are an ambiguity.
    max_step_deg : float
        A pose this close to the previous frame's is "near" it (ambiguity resolution).
    memory_frames : int
        The previous pose is used to resolve an ambiguity for this many frames.
    roll_pitch_from : RollPitchSource
        The final fit: the three angles on the sling (default), or the free pose with
        roll and pitch from its rotation or from its centre.
    """

    layout: MarkerLayout
    intrinsics: CameraIntrinsics
    camera_pose: CameraPose
    centre_distance_m: float
    reprojection_gate_px: float = 2.0
    edge_on_limit_deg: float = 75.0
    min_marker_side_px: float = 8.0
    sphere_tolerance_m: float = 0.02
    sling_axis_tolerance_deg: float = 8.0
    distinct_pose_deg: float = 3.0
    max_step_deg: float = 6.0
    memory_frames: int = 3
    roll_pitch_from: RollPitchSource = RollPitchSource.SLING

    def __post_init__(self) -> None:
        positive = ('centre_distance_m', 'reprojection_gate_px', 'min_marker_side_px',
                    'sphere_tolerance_m', 'sling_axis_tolerance_deg', 'distinct_pose_deg',
                    'max_step_deg')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'marker pose {name}={value!r} must be positive')
        if not 0.0 < self.edge_on_limit_deg < 90.0:
            raise SlungVisionError(f'marker pose edge_on_limit_deg={self.edge_on_limit_deg!r} '
                                   'must lie in (0, 90)')
        if int(self.memory_frames) != self.memory_frames or self.memory_frames < 0:
            raise SlungVisionError(f'marker pose memory_frames={self.memory_frames!r} must be '
                                   'a non-negative integer')


class _Candidate(NamedTuple):
    """A pose of the box in the camera frame and how it fits."""

    rvec: np.ndarray
    tvec: np.ndarray
    error_px: float


class _Tunnel(NamedTuple):
    """A candidate in the tunnel frame."""

    rotation: np.ndarray
    centre_m: np.ndarray
    error_px: float


#: Refined free poses this close (rotation [deg], centre [m]) are one.
_SAME_POSE_DEG, _SAME_CENTRE_M = 1e-3, 1e-6
#: A start this close to a refined pose (rotation [deg], centre [m]) converges to it.
_NEAR_START_DEG, _NEAR_START_M = 2.0, 0.01


def _marker_to_body(marker: MarkerSpec, layout: MarkerLayout) -> tuple[np.ndarray, np.ndarray]:
    """(M, centre): a point p in the marker's frame (x right, y up, z out of the face,
    origin at its centre; IPPE_SQUARE's frame) is at M @ p + centre in the body frame."""
    normal, right, up = (np.asarray(v, dtype=float) for v in FACE_AXES[marker.face])
    corners = layout.corners_body_m(marker)
    return np.column_stack([right, up, normal]), corners.mean(axis=0)


def _rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation a^T b [deg]."""
    cosine = 0.5 * (float(np.trace(a.T @ b)) - 1.0)
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))


class MarkerPoseEstimator:
    """The box's pose from its markers (:class:`~slung_vision.pose.base.PoseEstimator`)."""

    def __init__(self, config: MarkerPoseConfig) -> None:
        self._config = config
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # Markers on adjacent faces have corners a few pixels apart: the default distance
        # rate (0.125 of the perimeter) drops one of them as a duplicate (on a rendered
        # free-yaw run, the downstream face's marker in 6 of 181 frames).
        params.minMarkerDistanceRate = 0.01
        self._detector = cv2.aruco.ArucoDetector(config.layout.aruco_dictionary(), params)
        layout = config.layout
        self._markers = {m.marker_id: m for m in config.layout.markers}
        self._corners_body = {i: layout.corners_body_m(m) for i, m in self._markers.items()}
        self._to_body = {i: _marker_to_body(m, layout) for i, m in self._markers.items()}
        self._cells = int(config.layout.aruco_dictionary().markerSize) + 2
        self._camera_matrix = config.intrinsics.camera_matrix
        self._distortion = config.intrinsics.distortion_vector
        self._memory = PoseMemory()
        self._window = MarkerWindow(layout, self._camera_matrix, self._distortion,
                                    config.camera_pose, config.centre_distance_m,
                                    config.memory_frames, params)

    @property
    def config(self) -> MarkerPoseConfig:
        """The configuration."""
        return self._config

    @property
    def delay_frames(self) -> float:
        """No filter: 0 frames."""
        return 0.0

    @property
    def yaw_ambiguity(self) -> YawAmbiguity:
        """Markers give the yaw itself."""
        return YawAmbiguity.UNAMBIGUOUS

    @property
    def measures_swing(self) -> bool:
        """Markers give the swing (roll) too."""
        return True

    def _checked(self, image: np.ndarray) -> np.ndarray:
        """``image`` (grey or BGR), checked against the camera's size."""
        frame = np.asarray(image)
        if frame.ndim not in (2, 3) or frame.shape[:2] != (self._config.intrinsics.height_px,
                                                           self._config.intrinsics.width_px):
            raise SlungVisionError(
                f'marker pose: image of shape {frame.shape} is not the camera\'s '
                f'{self._config.intrinsics.width_px} x {self._config.intrinsics.height_px}')
        return frame

    def detect(self, image: np.ndarray) -> dict[int, np.ndarray]:
        """The layout's markers in ``image`` (the whole frame): id -> corners [px],
        shape (4, 2)."""
        return self._detect_in(self._checked(image), None)

    def _detect_in(self, frame: np.ndarray, window: ImageWindow | None
                   ) -> dict[int, np.ndarray]:
        """The layout's markers in ``frame``, or in its ``window`` alone (converted to
        grey alone); corners in the frame."""
        grey, x0, y0 = window_grey(frame, window)
        detector = (self._detector if window is None
                    else self._window.detector(frame.shape, window))
        corners, ids, _ = detector.detectMarkers(grey)
        found: dict[int, np.ndarray] = {}
        if ids is None or len(ids) == 0:
            return found
        for quad, marker_id in zip(corners, np.asarray(ids).reshape(-1)):
            if int(marker_id) in self._markers and int(marker_id) not in found:
                quad_px = np.asarray(quad, dtype=float).reshape(4, 2) + np.array([x0, y0])
                refined = refine_corners(grey, quad_px, self._cells, self._config.intrinsics,
                                         origin_px=(x0, y0))
                found[int(marker_id)] = quad_px if refined is None else refined
        return found

    def measure(self, image: np.ndarray, frame_index: int) -> PoseMeasurement:
        """The box's pose in one frame, or why there is none.

        With a recent pose the markers are looked for in a window around the box's
        projection at that pose; the window's pose is kept only if it is OK and the box
        at it lies inside the window (so every marker the whole frame shows is in it),
        else the frame is measured again over the whole image."""
        return self._window.measure(self._checked(image), frame_index, self._memory,
                                    self._detect_in, self.measure_corners)

    def measure_corners(self, detected: dict[int, np.ndarray], frame_index: int
                        ) -> PoseMeasurement:
        """The pose from detected marker corners (id -> (4, 2) px), or why there is none."""
        cfg = self._config
        if not detected:
            return PoseMeasurement.lost(PoseStatus.NO_MARKERS, 'no marker of the layout found')
        kept: dict[int, tuple[np.ndarray, list[_Candidate]]] = {}
        small, edge_on = [], []
        for marker_id, quad in sorted(detected.items()):
            sides = np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)
            if float(sides.min()) < cfg.min_marker_side_px:
                small.append(marker_id)
                continue
            candidates, obliquity_deg = self._single_marker(self._markers[marker_id], quad)
            if obliquity_deg > cfg.edge_on_limit_deg:
                edge_on.append(marker_id)
                continue
            kept[marker_id] = (quad, candidates)
        if not kept:
            if edge_on:
                return PoseMeasurement.lost(
                    PoseStatus.EDGE_ON, f'markers {edge_on} seen edge-on (more than '
                    f'{cfg.edge_on_limit_deg:g} deg from face-on)')
            return PoseMeasurement.lost(PoseStatus.NO_MARKERS, f'markers {small} smaller '
                                        f'than {cfg.min_marker_side_px:g} px')
        object_m = np.vstack([self._corners_body[i] for i in kept])
        image_px = np.vstack([kept[i][0] for i in kept])
        refined = self._refined_starts(kept, object_m, image_px, frame_index)
        if cfg.roll_pitch_from is RollPitchSource.SLING:
            free = [p for p in refined if p.error_px <= cfg.reprojection_gate_px]
            hanging = [self._sling_fit(p, object_m, image_px) for p in _distinct(free)
                       if not self._on_sling(p, check_axis=False)]
            if hanging and min(p.error_px for p in hanging) > cfg.reprojection_gate_px:
                return PoseMeasurement.lost(
                    PoseStatus.INCONSISTENT, f'the markers fit a free pose '
                    f'({min(p.error_px for p in free):.2f} px) but not on the sling '
                    f'({min(p.error_px for p in hanging):.2f} px): check the camera pose '
                    'and the sling length')
            refined = hanging or refined
        return self._choose(refined, frame_index, len(kept))

    def _refined_starts(self, kept: dict[int, tuple[np.ndarray, list[_Candidate]]],
                        object_m: np.ndarray, image_px: np.ndarray, frame_index: int
                        ) -> list[_Tunnel]:
        """The starts refined on all the corners (tunnel frame): the previous pose (alone
        if several markers and it fits clearly), SQPNP (several markers) and the IPPE
        poses but those near a refined pose (one marker: unless its twin is near too)."""
        cfg = self._config
        several = len(kept) > 1
        refined: list[_Tunnel] = []
        previous = self._memory.recent(frame_index, cfg.memory_frames)
        if previous is not None:
            refined.extend(self._to_tunnel(self._refine(c, object_m, image_px))
                           for c in self._previous_starts(previous))
        clear = any(p.error_px <= 0.5 * cfg.reprojection_gate_px
                    and not self._on_sling(p, check_axis=False) for p in refined)
        if several and clear:
            return refined
        starts: list[tuple[_Candidate, _Candidate | None]] = []
        if several:
            ok, rvec, tvec = cv2.solvePnP(object_m, image_px, self._camera_matrix,
                                          self._distortion, flags=cv2.SOLVEPNP_SQPNP)
            if ok:
                starts.append((_Candidate(rvec.reshape(3), tvec.reshape(3), math.inf), None))
        # One marker: its other IPPE pose (twin) stands for the other minimum.
        starts.extend((c, None if several else cands[1 - k] if len(cands) == 2 else None)
                      for _, cands in kept.values() for k, c in enumerate(cands))
        for start, twin in starts:
            if (several or twin is not None) and any(
                    self._near(start, p) and (twin is None or not self._near(twin, p))
                    for p in refined):
                continue
            refined.append(self._to_tunnel(self._refine(start, object_m, image_px)))
        return refined

    def _near(self, start: _Candidate, pose: _Tunnel) -> bool:
        """Whether a start (camera frame) is near a refined pose (tunnel frame)."""
        tunnel = self._to_tunnel(start)
        return (math.isfinite(pose.error_px) and _rotation_angle_deg(
            tunnel.rotation, pose.rotation) <= _NEAR_START_DEG and float(
            np.linalg.norm(tunnel.centre_m - pose.centre_m)) <= _NEAR_START_M)

    def _single_marker(self, marker: MarkerSpec, quad: np.ndarray
                       ) -> tuple[list[_Candidate], float]:
        """The marker's two IPPE poses as box poses in the camera frame, and the angle
        between the face normal and the line of sight of the better one [deg]."""
        half = 0.5 * marker.size_m
        square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                           [-half, -half, 0.0]])
        _, rvecs, tvecs, errors = cv2.solvePnPGeneric(
            square, quad, self._camera_matrix, self._distortion, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        to_body, centre_body = self._to_body[marker.marker_id]
        candidates: list[_Candidate] = []
        obliquity_deg = math.nan
        order = np.argsort(np.asarray(errors).reshape(-1))
        for index in order:
            r_cm, _ = cv2.Rodrigues(rvecs[index])
            t_cm = np.asarray(tvecs[index], dtype=float).reshape(3)
            if math.isnan(obliquity_deg):
                sight = t_cm / np.linalg.norm(t_cm)
                cosine = -float(r_cm[:, 2] @ sight)
                obliquity_deg = math.degrees(math.acos(min(1.0, max(-1.0, cosine))))
            r_cb = r_cm @ to_body.T  # body -> camera
            t_cb = t_cm - r_cb @ centre_body
            rvec, _ = cv2.Rodrigues(r_cb)
            candidates.append(_Candidate(rvec.reshape(3), t_cb, math.inf))
        return candidates, obliquity_deg

    def _previous_starts(self, rotation: np.ndarray) -> list[_Candidate]:
        """The previous frame's pose (body -> tunnel ``rotation``) as a start, on the
        sling."""
        centre = rotation @ np.array([0.0, 0.0, -self._config.centre_distance_m])
        cam = self._config.camera_pose
        r_cb = cam.rotation @ rotation
        t_cb = cam.rotation @ (centre - cam.position_m)
        rvec, _ = cv2.Rodrigues(r_cb)
        return [_Candidate(rvec.reshape(3), t_cb, math.inf)]

    def _refine(self, start: _Candidate, object_m: np.ndarray, image_px: np.ndarray
                ) -> _Candidate:
        rvec, tvec = cv2.solvePnPRefineLM(object_m, image_px, self._camera_matrix,
                                          self._distortion, start.rvec.reshape(3, 1).copy(),
                                          start.tvec.reshape(3, 1).copy())
        projected, _ = cv2.projectPoints(object_m, rvec, tvec, self._camera_matrix,
                                         self._distortion)
        residual = projected.reshape(-1, 2) - image_px
        error = math.sqrt(float(np.mean(np.sum(residual ** 2, axis=1))))
        return _Candidate(rvec.reshape(3), tvec.reshape(3), error)

    def _to_tunnel(self, candidate: _Candidate) -> _Tunnel:
        cam = self._config.camera_pose
        r_cb, _ = cv2.Rodrigues(candidate.rvec)
        rotation = cam.rotation.T @ r_cb
        centre = cam.rotation.T @ candidate.tvec + cam.position_m
        return _Tunnel(rotation, centre, candidate.error_px)

    def _sling_fit(self, start: _Tunnel, object_m: np.ndarray, image_px: np.ndarray
                   ) -> _Tunnel:
        """``start`` refitted with the box on the sling (:func:`.sling_fit.fit_on_sling`)."""
        fit = fit_on_sling(start.rotation, object_m, image_px, self._camera_matrix,
                           self._distortion, self._config.camera_pose,
                           self._config.centre_distance_m)
        return _Tunnel(fit.rotation, fit.centre_m, fit.error_px)

    def _on_sling(self, pose: _Tunnel, check_axis: bool = True) -> str:
        """'' if ``pose`` hangs on the sling (centre on the sphere, and if ``check_axis``
        the box's z axis along the sling), else why not."""
        cfg = self._config
        radius = float(np.linalg.norm(pose.centre_m))
        if abs(radius - cfg.centre_distance_m) > cfg.sphere_tolerance_m:
            return (f'box centre {radius:.4f} m from the pivot, not '
                    f'{cfg.centre_distance_m:.4f} +- {cfg.sphere_tolerance_m:g} m')
        if not check_axis:
            return ''
        sling_up = -pose.centre_m / radius
        cosine = float(pose.rotation[:, 2] @ sling_up)
        angle = math.degrees(math.acos(min(1.0, max(-1.0, cosine))))
        if angle > cfg.sling_axis_tolerance_deg:
            return f'box axis {angle:.1f} deg off the sling'
        return ''

    def _choose(self, poses: list[_Tunnel], frame_index: int, used: int) -> PoseMeasurement:
        cfg = self._config
        poses = [p for p in poses if math.isfinite(p.error_px)]
        if not poses:
            return PoseMeasurement.lost(PoseStatus.REPROJECTION_ERROR, 'PnP failed')
        fitting = [p for p in poses if p.error_px <= cfg.reprojection_gate_px]
        if not fitting:
            least = min(p.error_px for p in poses)
            return PoseMeasurement.lost(
                PoseStatus.REPROJECTION_ERROR, f'reprojection error {least:.2f} px above the '
                f'gate {cfg.reprojection_gate_px:g} px')
        plausible = [p for p in fitting if not self._on_sling(p)]
        if not plausible:
            best = min(fitting, key=lambda p: p.error_px)
            return PoseMeasurement.lost(PoseStatus.INCONSISTENT, self._on_sling(best))
        plausible.sort(key=lambda p: p.error_px)
        distinct = [plausible[0]]
        for pose in plausible[1:]:
            if all(_rotation_angle_deg(pose.rotation, d.rotation) > cfg.distinct_pose_deg
                   for d in distinct):
                distinct.append(pose)
        chosen = distinct[0]
        if len(distinct) > 1:
            previous = self._memory.recent(frame_index, cfg.memory_frames)
            near = [d for d in distinct if previous is not None and _rotation_angle_deg(
                d.rotation, previous) <= cfg.max_step_deg]
            if len(near) != 1:
                return PoseMeasurement.lost(
                    PoseStatus.INCONSISTENT, f'{len(distinct)} poses fit the markers '
                    'and hang on the sling (marker pose ambiguity); refused')
            chosen = near[0]
        self._memory.remember(chosen.rotation, frame_index)
        angles = pose_from_rotation(chosen.rotation)  # SLING: its own centre agrees
        roll, pitch = angles.roll_rad, angles.pitch_rad
        if cfg.roll_pitch_from is RollPitchSource.CENTRE:
            roll, pitch = swing_pitch_from_centre(chosen.centre_m)
        return PoseMeasurement(status=PoseStatus.OK, roll_rad=roll, pitch_rad=pitch,
                               yaw_rad=angles.yaw_rad, yaw_ambiguity=YawAmbiguity.UNAMBIGUOUS,
                               reprojection_error_px=chosen.error_px, markers_used=used)


def _distinct(poses: list[_Tunnel]) -> list[_Tunnel]:
    """``poses`` without repeats (the same refined pose from several starts), the best
    fitting of each kept, by error."""
    kept: list[_Tunnel] = []
    for pose in sorted(poses, key=lambda p: p.error_px):
        if not any(float(np.linalg.norm(pose.centre_m - k.centre_m)) <= _SAME_CENTRE_M
                   and _rotation_angle_deg(pose.rotation, k.rotation) <= _SAME_POSE_DEG
                   for k in kept):
            kept.append(pose)
    return kept


def marker_obliquity_deg(layout: MarkerLayout, marker: MarkerSpec, pose: BoxPose,
                         centre_distance_m: float, camera_pose: CameraPose) -> float:
    """The angle between ``marker``'s face normal and the line of sight to its centre at
    the box pose ``pose`` [deg]: 0 face-on, 90 edge-on, above 90 facing away."""
    rotation = box_rotation(pose)
    centre = rotation @ np.array([0.0, 0.0, -centre_distance_m])
    to_body, centre_body = _marker_to_body(marker, layout)
    marker_centre = centre + rotation @ centre_body
    normal = rotation @ to_body[:, 2]
    sight = camera_pose.position_m - marker_centre
    cosine = float(normal @ sight) / float(np.linalg.norm(sight))
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))

