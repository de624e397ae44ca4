"""The camera's motion against a reference frame, from background features.

Pure numpy/OpenCV; no rclpy. Features (Shi-Tomasi corners) are picked once on the
reference frame, on a grid shrunk to about 240 px; each frame, pyramidal Lucas-Kanade
follows them from the reference (started from where the last frame's motion puts
them) and a RANSAC similarity (``estimateAffinePartial2D``) through the followed
points gives the motion, leaving out the points on whatever moves on its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

#: Least trackable features on the reference frame for the motion to be estimated [-]:
#: fewer (a plain background) and the camera is taken as fixed, said in the report.
MIN_FEATURES: int = 20

#: Features picked on the reference frame, at most [-] (spread over it: at least a
#: twentieth of the grid's smaller side apart, so people walking by cover few).
MAX_FEATURES: int = 80

#: Least RANSAC inliers, as a share of the features followed, for a frame's motion to
#: count as estimated [-] ...
MIN_INLIER_FRACTION: float = 0.3

#: ... and as a number [-].
MIN_INLIERS: int = 12

#: The inliers must reach over at least this share of the frame's width or height [-]:
#: points on one object (the load itself, on a plain background) do not fix the camera.
MIN_INLIER_EXTENT: float = 0.4

#: Share of the sampled frames (:meth:`CameraStabiliser.check`) whose motion must be
#: estimated for the camera's motion to be followed at all [-].
MIN_ESTIMATED_SAMPLES: float = 0.5

#: A feature is kept for the tracking pass when, over the sampled frames, it came back
#: to itself (forward-backward error below :data:`MAX_ROUND_TRIP_PX`) and agreed with
#: the camera's motion in at least this share of them [-]: the load's corners (they
#: move on their own) and the corners of sensor noise (they cannot be followed) go.
MIN_STABLE_SHARE: float = 0.7

#: Largest forward-backward error of a followed feature [grid px].
MAX_ROUND_TRIP_PX: float = 0.5

#: RANSAC's reprojection threshold on the survey grid [grid px].
RANSAC_THRESHOLD_PX: float = 1.0

#: Motion below which a frame is treated as the reference itself (no warp) [px].
NEGLIGIBLE_MOTION_PX: float = 0.02

#: Lucas-Kanade window [grid px] and pyramid levels above the base [-]: started from
#: the last frame's motion, they follow a shake of up to about 20 grid px per frame.
LK_WINDOW_PX: int = 11
LK_LEVELS: int = 2


class CameraMotion(NamedTuple):
    """The camera's motion of one frame against the reference (full-size pixels).

    Attributes
    ----------
    reference_to_frame : numpy.ndarray
        2x3 affine matrix: a reference pixel (u, v, 1) to where it is in this frame.
    frame_to_reference : numpy.ndarray
        Its inverse, 2x3.
    magnitude_px : float
        Largest displacement of the frame's four corners [px].
    estimated : bool
        False when the motion could not be estimated (too few background points
        followed); the matrices are then the last good ones.
    inliers : int
        RANSAC inliers [-].
    """

    reference_to_frame: np.ndarray
    frame_to_reference: np.ndarray
    magnitude_px: float
    estimated: bool
    inliers: int

    @property
    def negligible(self) -> bool:
        """True when the frame is the reference for all purposes (no warp needed)."""
        return self.magnitude_px < NEGLIGIBLE_MOTION_PX

    def to_reference(self, u_px: float, v_px: float) -> tuple[float, float]:
        """A frame pixel in reference coordinates [px]."""
        m = self.frame_to_reference
        return (float(m[0, 0] * u_px + m[0, 1] * v_px + m[0, 2]),
                float(m[1, 0] * u_px + m[1, 1] * v_px + m[1, 2]))

    def to_frame(self, u_px: float, v_px: float) -> tuple[float, float]:
        """A reference pixel in this frame's coordinates [px]."""
        m = self.reference_to_frame
        return (float(m[0, 0] * u_px + m[0, 1] * v_px + m[0, 2]),
                float(m[1, 0] * u_px + m[1, 1] * v_px + m[1, 2]))

    @property
    def roll_rad(self) -> float:
        """Rotation of the frame against the reference [rad]."""
        m = self.reference_to_frame
        return math.atan2(float(m[1, 0]), float(m[0, 0]))


IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def still_camera() -> CameraMotion:
    """The motion of the reference frame itself."""
    return CameraMotion(IDENTITY.copy(), IDENTITY.copy(), 0.0, True, 0)


@dataclass(frozen=True)
class MotionRecord:
    """One frame's camera motion, for the report and ``<stem>_camera.csv``.

    Attributes
    ----------
    frame_index : int
        The frame [-].
    shift_u_px, shift_v_px : float
        Where the reference frame's centre is in this frame, minus where it was [px].
    roll_rad : float
        Rotation against the reference [rad].
    magnitude_px : float
        Largest displacement of the frame's corners [px].
    estimated : bool
        Whether the motion was estimated (else the frame is lost).
    """

    frame_index: int
    shift_u_px: float
    shift_v_px: float
    roll_rad: float
    magnitude_px: float
    estimated: bool


#: Columns of ``<stem>_camera.csv``.
MOTION_COLUMNS: tuple[str, ...] = ('frame_index', 'shift_u_px', 'shift_v_px', 'roll_rad',
                                   'magnitude_px', 'estimated')


def _grey(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image


def _as_3x3(matrix: np.ndarray) -> np.ndarray:
    return np.vstack([matrix, [0.0, 0.0, 1.0]])


class CameraStabiliser:
    """Estimates each frame's motion against a reference frame (see the module).

    Parameters
    ----------
    reference : numpy.ndarray
        The reference frame (BGR or grey uint8), normally the video's first frame.

    Attributes
    ----------
    available : bool
        False when the reference has fewer than :data:`MIN_FEATURES` features, or when
        :meth:`check` found that too few sampled frames can be estimated: every frame
        then gets the still camera.
    feature_count : int
        Features picked on the reference [-].
    unavailable_reason : str
        Why the motion is not followed ('' when it is).
    """

    def __init__(self, reference: np.ndarray) -> None:
        grey = _grey(reference)
        height, width = grey.shape
        self.size = (width, height)
        self.scale = max(1, min(width, height) // 240)
        small = self._small(grey)
        points = cv2.goodFeaturesToTrack(small, MAX_FEATURES, 0.001,
                                         max(7.0, min(small.shape) / 20.0), blockSize=7)
        self.points = (np.zeros((0, 1, 2), np.float32) if points is None
                       else points.astype(np.float32))
        self.feature_count = int(self.points.shape[0])
        self.available = self.feature_count >= MIN_FEATURES
        self.unavailable_reason = '' if self.available else (
            f'the first frame has {self.feature_count} trackable points, fewer than '
            f'{MIN_FEATURES} (a plain background)')
        self._reference = small
        self._last_small = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)
        self._last = still_camera()
        # Grid pixel i is the block of full pixels s i .. s i + s - 1: full = s g + (s - 1) / 2.
        s = float(self.scale)
        self._to_full = np.array([[s, 0.0, 0.5 * (s - 1.0)], [0.0, s, 0.5 * (s - 1.0)],
                                  [0.0, 0.0, 1.0]])
        self._to_grid = np.linalg.inv(self._to_full)
        corners = np.array([[0.0, 0.0, 1.0], [width - 1.0, 0.0, 1.0], [0.0, height - 1.0, 1.0],
                            [width - 1.0, height - 1.0, 1.0]])
        self._corners = corners.T

    def _small(self, grey: np.ndarray) -> np.ndarray:
        if self.scale == 1:
            return grey
        width, height = self.size
        return cv2.resize(grey, (width // self.scale, height // self.scale),
                          interpolation=cv2.INTER_AREA)

    def estimate(self, image: np.ndarray) -> CameraMotion:
        """The camera's motion in ``image`` against the reference (see :class:`CameraMotion`)."""
        if not self.available:
            return still_camera()
        return self._estimate(self._small(_grey(image)), self.points)[0]

    def _estimate(self, small: np.ndarray, points: np.ndarray, round_trip: bool = False
                  ) -> tuple[CameraMotion, np.ndarray]:
        """The motion from ``points`` of the reference followed into ``small``, and which
        of the points agree with it (bool, (n,))."""
        start = cv2.transform(points, self._last_small)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.01)
        window = (LK_WINDOW_PX, LK_WINDOW_PX)
        followed, status, _ = cv2.calcOpticalFlowPyrLK(
            self._reference, small, points, start.copy(), winSize=window, maxLevel=LK_LEVELS,
            flags=cv2.OPTFLOW_USE_INITIAL_FLOW, criteria=criteria)
        good = status.reshape(-1) == 1
        if round_trip:
            back, back_status, _ = cv2.calcOpticalFlowPyrLK(
                small, self._reference, followed, points.copy(), winSize=window,
                maxLevel=LK_LEVELS, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, criteria=criteria)
            trip = np.hypot(*(back - points).reshape(-1, 2).T)
            good &= (back_status.reshape(-1) == 1) & (trip < MAX_ROUND_TRIP_PX)
        agree = np.zeros(points.shape[0], bool)
        failed = CameraMotion(self._last.reference_to_frame, self._last.frame_to_reference,
                              self._last.magnitude_px, False, 0)
        if np.count_nonzero(good) < MIN_INLIERS:
            return failed, agree
        matrix, inlier_mask = cv2.estimateAffinePartial2D(
            points[good], followed[good], method=cv2.RANSAC,
            ransacReprojThreshold=RANSAC_THRESHOLD_PX, maxIters=500, confidence=0.995,
            refineIters=10)
        inliers = int(np.count_nonzero(inlier_mask)) if inlier_mask is not None else 0
        if matrix is None or inliers < max(MIN_INLIERS,
                                           MIN_INLIER_FRACTION * np.count_nonzero(good)):
            return failed, agree
        agree[np.flatnonzero(good)[inlier_mask.reshape(-1) == 1]] = True
        extent = np.ptp(points[agree].reshape(-1, 2), axis=0) / np.array(small.shape[::-1], float)
        if float(np.max(extent)) < MIN_INLIER_EXTENT:
            return failed, agree   # the points agree, but all on one object
        self._last_small = matrix.astype(np.float32)
        full = (self._to_full @ _as_3x3(matrix) @ self._to_grid)
        displaced = full[:2] @ self._corners - self._corners[:2]
        motion = CameraMotion(full[:2].copy(), np.linalg.inv(full)[:2].copy(),
                              float(np.max(np.hypot(displaced[0], displaced[1]))), True, inliers)
        self._last = motion
        return motion, agree

    def reset(self) -> None:
        """Forget the last frame's motion (before frames out of order, or a new pass)."""
        self._last_small = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)
        self._last = still_camera()

    def check(self, images: list[np.ndarray]) -> None:
        """Decide from frames spread over the video whether the motion can be followed,
        and keep only the features that follow it.

        Each sample's motion is estimated with a forward-backward check of every
        feature; the features that agreed with it in :data:`MIN_STABLE_SHARE` of the
        samples are kept. When fewer than :data:`MIN_FEATURES` are kept, or fewer than
        :data:`MIN_ESTIMATED_SAMPLES` of the samples were estimated (a plain
        background whose only corners are the load's and the noise's),
        :attr:`available` becomes False and the camera is taken as fixed.
        """
        if not self.available or not images:
            return
        agreed = np.zeros(self.points.shape[0], int)
        estimated = 0
        for image in images:
            motion, agree = self._estimate(self._small(_grey(image)), self.points,
                                           round_trip=True)
            estimated += motion.estimated
            agreed += agree
        self.reset()
        stable = agreed >= MIN_STABLE_SHARE * len(images)
        if estimated < MIN_ESTIMATED_SAMPLES * len(images):
            self.available = False
            self.unavailable_reason = (
                f'the camera motion could be estimated in {estimated} of {len(images)} '
                'sampled frames (too few background points that move together)')
        elif np.count_nonzero(stable) < MIN_FEATURES:
            self.available = False
            self.unavailable_reason = (
                f'{np.count_nonzero(stable)} of the first frame\'s {self.feature_count} '
                f'trackable points follow the camera over the sampled frames, fewer than '
                f'{MIN_FEATURES} (the others are on the load or in the noise)')
        else:
            self.points = self.points[stable]
            self.feature_count = int(self.points.shape[0])

    def record(self, frame_index: int, motion: CameraMotion) -> MotionRecord:
        """The report's row of one frame's motion."""
        width, height = self.size
        centre = (0.5 * (width - 1), 0.5 * (height - 1))
        u, v = motion.to_frame(*centre)
        return MotionRecord(frame_index, u - centre[0], v - centre[1], motion.roll_rad,
                            motion.magnitude_px, motion.estimated)


def align_to_reference(image: np.ndarray, motion: CameraMotion) -> np.ndarray:
    """The frame warped into the reference's coordinates (bilinear; the border replicated)."""
    if motion.negligible:
        return image
    height, width = image.shape[:2]
    return cv2.warpAffine(image, motion.frame_to_reference, (width, height),
                          flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
