"""Where to look for the box's markers: a window of the frame about the box's projection.

Pure numpy/OpenCV; no rclpy. From the last pose kept (:class:`PoseMemory`) the box's
projection is grown by how far it may move and a guard, and the markers are looked for
in that window alone (grey conversion and ArUco's perimeter limits for the window); the
window's pose is kept only if it is OK and the box at it lies inside the window, else
the memory is put back and the whole frame is measured. Used by
:class:`.markers.MarkerPoseEstimator`: ~2 ms a 640 x 480 frame against ~6-9 whole.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraPose
from slung_vision.pose.base import PoseMeasurement, PoseStatus
from slung_vision.pose.layout import MarkerLayout

#: A window's pose is kept only if the box lies this far inside its edges (but the
#: image's): ArUco's adaptive threshold (largest window 23 px) differs near them [px].
_WINDOW_GUARD_PX = 12
#: How far the box may move a frame: a fraction of its projected size, at least [px].
_WINDOW_STEP_FRACTION, _WINDOW_STEP_PX = 0.2, 16.0
#: A window larger than this fraction of the frame is not worth it: the whole frame.
_WINDOW_MAX_FRACTION = 0.5


class ImageWindow(NamedTuple):
    """A region of the image [px]: columns x0 <= u < x1, rows y0 <= v < y1."""

    x0: int
    y0: int
    x1: int
    y1: int


class WindowImage(NamedTuple):
    """A window of a frame in grey, and where its first pixel is in the frame [px]."""

    grey: np.ndarray
    x0: int
    y0: int


class RecentPose(NamedTuple):
    """A snapshot of :class:`PoseMemory`."""

    rotation: np.ndarray | None
    frame_index: int


@dataclass
class PoseMemory:
    """The last pose kept: its body -> tunnel rotation (None before any) and frame."""

    rotation: np.ndarray | None = None
    frame_index: int = -(10 ** 9)

    def recent(self, frame_index: int, memory_frames: int) -> np.ndarray | None:
        """The rotation if it is at most ``memory_frames`` before ``frame_index``."""
        if self.rotation is not None and frame_index - self.frame_index <= memory_frames:
            return self.rotation
        return None

    def remember(self, rotation: np.ndarray, frame_index: int) -> None:
        """Keep ``rotation`` as the pose of ``frame_index``."""
        self.rotation, self.frame_index = rotation, frame_index

    def snapshot(self) -> RecentPose:
        """What the memory holds now (for :meth:`restore`)."""
        return RecentPose(self.rotation, self.frame_index)

    def restore(self, snapshot: RecentPose) -> None:
        """Put back what :meth:`snapshot` returned."""
        self.rotation, self.frame_index = snapshot.rotation, snapshot.frame_index


#: Detects the layout's markers in a frame, or in a window of it: id -> (4, 2) [px].
DetectMarkers = Callable[[np.ndarray, ImageWindow | None], dict[int, np.ndarray]]
#: The pose from detected corners in a frame (of that index).
MeasureCorners = Callable[[dict[int, np.ndarray], int], PoseMeasurement]


def window_grey(frame: np.ndarray, window: ImageWindow | None) -> WindowImage:
    """``frame``'s ``window`` (None: the whole frame), converted to grey alone."""
    x0, y0, x1, y1 = window if window is not None else (0, 0, frame.shape[1],
                                                        frame.shape[0])
    grey = frame[y0:y1, x0:x1]
    if grey.ndim == 3:
        grey = cv2.cvtColor(grey, cv2.COLOR_BGR2GRAY)
    return WindowImage(grey, x0, y0)


def box_corners_body_m(layout: MarkerLayout) -> np.ndarray:
    """The box's eight corners in the body frame [m], shape (8, 3)."""
    half_m = 0.5 * np.array([layout.box_length_m, layout.box_width_m, layout.box_height_m])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                     dtype=float)
    corners_m: np.ndarray = half_m * signs
    return corners_m


class MarkerWindow:
    """The window about the box at the last pose, and its ArUco detector.

    ``params`` are the whole frame's detector parameters: the window's detector takes
    them with the perimeter limits (rates of the image's larger side) rescaled so that
    they stand for the same pixels."""

    def __init__(self, layout: MarkerLayout, camera_matrix: np.ndarray,
                 distortion: np.ndarray, camera_pose: CameraPose, centre_distance_m: float,
                 memory_frames: int, params: cv2.aruco.DetectorParameters) -> None:
        self._camera_matrix = camera_matrix
        self._distortion = distortion
        self._camera_pose = camera_pose
        self._centre_distance_m = centre_distance_m
        self._memory_frames = memory_frames
        self._box_corners_body = box_corners_body_m(layout)
        self._perimeter_rates = (params.minMarkerPerimeterRate, params.maxMarkerPerimeterRate)
        self._detector = cv2.aruco.ArucoDetector(layout.aruco_dictionary(), params)
        self._params = self._detector.getDetectorParameters()

    def detector(self, shape: tuple[int, ...], window: ImageWindow) -> cv2.aruco.ArucoDetector:
        """The detector for ``window`` of a frame of ``shape``: the whole frame's
        perimeter limits in pixels."""
        scale = max(shape[:2]) / max(window.x1 - window.x0, window.y1 - window.y0)
        low, high = self._perimeter_rates
        self._params.minMarkerPerimeterRate = low * scale
        self._params.maxMarkerPerimeterRate = high * scale
        self._detector.setDetectorParameters(self._params)
        return self._detector

    def box_window(self, rotation: np.ndarray) -> ImageWindow:
        """The bounding box [px] of the box's corners at ``rotation`` (on the sling)."""
        points = (self._box_corners_body - [0.0, 0.0, self._centre_distance_m]) @ rotation.T
        projected, _ = cv2.projectPoints(points, *self._camera_pose.rvec_tvec,
                                         self._camera_matrix, self._distortion)
        uv = projected.reshape(-1, 2)
        low, high = np.floor(uv.min(axis=0)), np.ceil(uv.max(axis=0)) + 1.0
        return ImageWindow(int(low[0]), int(low[1]), int(high[0]), int(high[1]))

    def predict(self, memory: PoseMemory, shape: tuple[int, ...], frame_index: int
                ) -> ImageWindow | None:
        """Where to look for the markers: the box at the last pose, grown by how far
        it may move and the guard, clipped to the image; None for the whole frame."""
        gap = frame_index - memory.frame_index
        if memory.rotation is None or not 0 < gap <= self._memory_frames:
            return None
        box, (height, width) = self.box_window(memory.rotation), shape[:2]
        size_px = max(box.x1 - box.x0, box.y1 - box.y0)
        margin = _WINDOW_GUARD_PX + math.ceil(
            gap * max(_WINDOW_STEP_PX, _WINDOW_STEP_FRACTION * size_px))
        window = ImageWindow(max(0, box.x0 - margin), max(0, box.y0 - margin),
                             min(width, box.x1 + margin), min(height, box.y1 + margin))
        sides = (window.x1 - window.x0, window.y1 - window.y0)
        if min(sides) <= 0 or sides[0] * sides[1] > _WINDOW_MAX_FRACTION * width * height:
            return None
        return window

    def box_inside(self, window: ImageWindow, rotation: np.ndarray, shape: tuple[int, ...]
                   ) -> bool:
        """Whether the box at ``rotation`` lies inside ``window`` by the guard (on the
        sides that are not the image's edge)."""
        box, (height, width), guard = self.box_window(rotation), shape[:2], _WINDOW_GUARD_PX
        return ((window.x0 == 0 or box.x0 >= window.x0 + guard)
                and (window.y0 == 0 or box.y0 >= window.y0 + guard)
                and (window.x1 == width or box.x1 <= window.x1 - guard)
                and (window.y1 == height or box.y1 <= window.y1 - guard))

    def measure(self, frame: np.ndarray, frame_index: int, memory: PoseMemory,
                detect: DetectMarkers, measure_corners: MeasureCorners) -> PoseMeasurement:
        """The pose in ``frame``: in the predicted window if the memory is recent and
        the window's pose is OK with the box at it inside the window (so every marker
        the whole frame shows is in it), else (the memory put back) over the whole
        frame. ``measure_corners`` updates ``memory``."""
        window = self.predict(memory, frame.shape, frame_index)
        if window is not None:
            state = memory.snapshot()
            found = detect(frame, window)
            if found:
                pose = measure_corners(found, frame_index)
                if pose.status is PoseStatus.OK:
                    assert memory.rotation is not None  # an OK pose is remembered
                    if self.box_inside(window, memory.rotation, frame.shape):
                        return pose
            memory.restore(state)
        return measure_corners(detect(frame, None), frame_index)
