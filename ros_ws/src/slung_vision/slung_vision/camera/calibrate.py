"""The camera's intrinsics from pictures of a checkerboard or ChArUco board.

:func:`detect_board` finds the board's corners in one frame (``findChessboardCornersSB``,
falling back to ``findChessboardCorners`` + ``cornerSubPix``; ``CharucoDetector`` for a
ChArUco board); :func:`calibrate_frames` collects them over frames (images, or every
Nth frame of a video: :func:`iter_calibration_frames`), rejects the frames with too few
corners, and runs ``cv2.calibrateCamera`` (plumb-bob: k1 k2 p1 p2 k3). It refuses,
with one line, a calibration the frames do not support: too few usable views, views
all nearly parallel (the focal length is then unobservable), or a large RMS error.
No rclpy; ``slung-calibrate`` is the tool.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics
from slung_vision.camera.targets import BoardKind, BoardSpec, charuco_board, corner_points_m
from slung_vision.errors import SlungVisionError

#: File suffixes read as single images; anything else is read as a video.
IMAGE_SUFFIXES: tuple[str, ...] = ('.png', '.jpg', '.jpeg', '.bmp', '.tif', '.tiff', '.pgm',
                                   '.ppm')


class CalibrationLimits(NamedTuple):
    """When a calibration is refused.

    Attributes
    ----------
    min_views : int
        Fewest usable views [-].
    min_corners : int
        Fewest corners a ChArUco view needs to be used (a checkerboard view needs all) [-].
    min_normal_spread_deg : float
        Smallest angle between the most different board normals; below it the views are
        nearly parallel and the focal length is not observable [deg].
    max_rms_px : float
        Largest RMS reprojection error accepted [px].
    """

    min_views: int = 8
    min_corners: int = 8
    min_normal_spread_deg: float = 10.0
    max_rms_px: float = 1.0


#: The limits used when none are given.
DEFAULT_LIMITS = CalibrationLimits()


class BoardCorners(NamedTuple):
    """The corners of the board found in one frame: board points [m] (n, 3) and image
    points [px] (n, 2), in the same order."""

    object_points_m: np.ndarray
    image_points_px: np.ndarray


class RejectedFrame(NamedTuple):
    """A frame not used, and why."""

    label: str
    reason: str


class CalibrationResult(NamedTuple):
    """The outcome of a calibration.

    Attributes
    ----------
    intrinsics : CameraIntrinsics
        The calibrated camera.
    rms_reprojection_error_px : float
        RMS over all corners of all views used [px].
    views_used : tuple of str
        Labels of the frames used.
    per_view_errors_px : tuple of float
        RMS reprojection error of each view used, in the order of ``views_used`` [px].
    frames_rejected : tuple of RejectedFrame
        The frames not used, with the reason.
    normal_spread_deg : float
        The largest angle between two views' board normals [deg].
    """

    intrinsics: CameraIntrinsics
    rms_reprojection_error_px: float
    views_used: tuple[str, ...]
    per_view_errors_px: tuple[float, ...]
    frames_rejected: tuple[RejectedFrame, ...]
    normal_spread_deg: float


class CalibrationFrame(NamedTuple):
    """One frame offered to the calibration: a label (file, or file#frame) and image."""

    label: str
    image: np.ndarray


def _grey(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.ndim == 3 and image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    raise SlungVisionError(f'frame of shape {image.shape} is not a grey or colour image')


def _checkerboard(grey: np.ndarray, spec: BoardSpec) -> BoardCorners | str:
    pattern = spec.inner_corners
    found, corners = cv2.findChessboardCornersSB(
        grey, pattern, flags=cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        found, corners = cv2.findChessboardCorners(
            grey, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not found:
            return f'checkerboard of {pattern[0]}x{pattern[1]} inner corners not found'
        corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1), (
            cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4))
    return BoardCorners(corner_points_m(spec).astype(np.float32),
                        np.asarray(corners, dtype=np.float32).reshape(-1, 2))


def _charuco(grey: np.ndarray, spec: BoardSpec, min_corners: int) -> BoardCorners | str:
    board = charuco_board(spec)
    detector = cv2.aruco.CharucoDetector(board)
    corners, ids, _, _ = detector.detectBoard(grey)
    count = 0 if ids is None else len(ids)
    if count < min_corners:
        return f'{count} ChArUco corners found, fewer than {min_corners}'
    if board.checkCharucoCornersCollinear(ids):
        return f'the {count} ChArUco corners found lie on one line'
    object_points, image_points = board.matchImagePoints(  # type: ignore[call-overload]
        corners, ids)
    return BoardCorners(np.asarray(object_points, dtype=np.float32).reshape(-1, 3),
                        np.asarray(image_points, dtype=np.float32).reshape(-1, 2))


def detect_board(image: np.ndarray, spec: BoardSpec, min_corners: int = 8
                 ) -> BoardCorners | str:
    """The board's corners in one frame, or why none are usable (a one-line reason)."""
    spec.check()
    grey = _grey(image)
    if spec.kind is BoardKind.CHECKERBOARD:
        return _checkerboard(grey, spec)
    return _charuco(grey, spec, min_corners)


def iter_calibration_frames(paths: Sequence[str | Path], every: int = 1
                            ) -> Iterator[CalibrationFrame]:
    """The frames of images and videos: each image, and every ``every``-th frame of each
    video (from its first), labelled ``file`` or ``file#index``."""
    if every < 1:
        raise SlungVisionError(f'every={every!r} must be a whole number >= 1')
    for path in (Path(p) for p in paths):
        if path.suffix.lower() in IMAGE_SUFFIXES:
            if not path.is_file():
                raise SlungVisionError(f'image {str(path)!r} does not exist')
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if image is None:
                raise SlungVisionError(f'image {str(path)!r} cannot be decoded')
            yield CalibrationFrame(str(path), image)
            continue
        from slung_vision.video import iter_frames

        for frame in iter_frames(path, fps_fallback=30.0):
            if frame.index % every == 0:
                yield CalibrationFrame(f'{path}#{frame.index}', frame.image)


def normal_spread_deg(rvecs: Sequence[np.ndarray]) -> float:
    """The largest angle between two views' board normals (camera frame) [deg]."""
    normals = np.array([cv2.Rodrigues(np.asarray(r, dtype=float))[0][:, 2] for r in rvecs])
    cosines = np.clip(normals @ normals.T, -1.0, 1.0)
    return float(np.degrees(np.arccos(np.min(cosines))))


def calibrate_frames(frames: Iterable[CalibrationFrame], spec: BoardSpec,
                     limits: CalibrationLimits = DEFAULT_LIMITS) -> CalibrationResult:
    """Calibrate the camera from the board's views in ``frames``.

    Raises
    ------
    SlungVisionError
        One line: no frames, frames of different sizes, fewer than
        ``limits.min_views`` usable views, views nearly parallel, or an RMS error above
        ``limits.max_rms_px``.
    """
    spec.check()
    object_points: list[np.ndarray] = []
    image_points: list[np.ndarray] = []
    used: list[str] = []
    rejected: list[RejectedFrame] = []
    size: tuple[int, int] | None = None
    for frame in frames:
        height, width = frame.image.shape[:2]
        if size is None:
            size = (width, height)
        elif size != (width, height):
            raise SlungVisionError(f'frame {frame.label!r} is {width}x{height} px but the first '
                                   f'is {size[0]}x{size[1]}: one camera, one image size')
        corners = detect_board(frame.image, spec, limits.min_corners)
        if isinstance(corners, str):
            rejected.append(RejectedFrame(frame.label, corners))
            continue
        object_points.append(corners.object_points_m)
        image_points.append(corners.image_points_px.reshape(-1, 1, 2))
        used.append(frame.label)
    if size is None:
        raise SlungVisionError('no frames to calibrate from')
    if len(used) < limits.min_views:
        raise SlungVisionError(
            f'only {len(used)} usable views of the {spec.kind.value} ({spec.squares_x}x'
            f'{spec.squares_y} squares) in {len(used) + len(rejected)} frames; at least '
            f'{limits.min_views} are needed: give more frames, tilted and spread over the '
            'image')
    rms, k, distortion, rvecs, _tvecs, _, _, per_view = cv2.calibrateCameraExtended(
        object_points, image_points, size, None, None)  # type: ignore[call-overload]
    spread = normal_spread_deg(rvecs)
    if spread < limits.min_normal_spread_deg:
        raise SlungVisionError(
            f'the {len(used)} views are nearly parallel (board normals within {spread:.1f} deg, '
            f'under {limits.min_normal_spread_deg:g}): the focal length is not observable; '
            'tilt the board 30-45 deg in different directions')
    if not (math.isfinite(rms) and rms <= limits.max_rms_px):
        raise SlungVisionError(f'calibration RMS reprojection error {rms:.3f} px exceeds '
                               f'{limits.max_rms_px:g} px: blurred frames or a wrong --squares '
                               'or --square-m?')
    coefficients = np.asarray(distortion, dtype=float).reshape(-1)[:5]
    intrinsics = CameraIntrinsics(size[0], size[1], float(k[0, 0]), float(k[1, 1]),
                                  float(k[0, 2]), float(k[1, 2]),
                                  tuple(float(c) for c in coefficients))
    return CalibrationResult(intrinsics, float(rms), tuple(used),
                             tuple(float(e) for e in np.asarray(per_view).reshape(-1)),
                             tuple(rejected), spread)


__all__ = ['DEFAULT_LIMITS', 'IMAGE_SUFFIXES', 'BoardCorners', 'CalibrationFrame',
           'CalibrationLimits', 'CalibrationResult', 'RejectedFrame', 'calibrate_frames',
           'detect_board',
           'iter_calibration_frames', 'normal_spread_deg']
