"""What every pose estimator gives for a frame, and what it must provide.

Pure numpy; no rclpy. The session runs one :class:`PoseEstimator` beside the swing
tracker when a pose configuration is given; the node and ``slung-track`` turn its
:class:`PoseMeasurement` into TrackedAngle's and LoadState's pose fields.
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple, Protocol

import numpy as np


class YawAmbiguity(enum.IntEnum):
    """What a yaw can say (LoadState's and TrackedAngle's ``YAW_*`` codes)."""

    #: The yaw itself (or NaN).
    UNAMBIGUOUS = 0
    #: Known modulo pi, given in [-pi/2, pi/2) (the planform from above or below).
    MODULO_HALF_TURN = 1
    #: |yaw| folded into [0, pi/2], sign unknown (the axial camera's apparent width).
    MAGNITUDE_ONLY = 2


class PoseStatus(enum.IntEnum):
    """How a frame's pose came out (TrackedAngle's ``POSE_*`` codes)."""

    NOT_MEASURED = 0
    OK = 1
    NO_MARKERS = 2
    EDGE_ON = 3
    REPROJECTION_ERROR = 4
    INCONSISTENT = 5
    YAW_AMBIGUOUS = 6
    NO_SILHOUETTE = 7


class PoseMeasurement(NamedTuple):
    """One frame's pose in the tunnel frame (:mod:`slung_vision.pose.kinematics`).

    Angles are NaN where this estimator does not measure them, and all are NaN unless
    ``status`` is OK; ``reason`` says in words why a frame has no pose.
    """

    status: PoseStatus
    roll_rad: float = math.nan
    pitch_rad: float = math.nan
    yaw_rad: float = math.nan
    yaw_ambiguity: YawAmbiguity = YawAmbiguity.UNAMBIGUOUS
    reprojection_error_px: float = math.nan
    markers_used: int = 0
    reason: str = ''

    @classmethod
    def lost(cls, status: PoseStatus, reason: str) -> PoseMeasurement:
        """A frame without a pose, and why."""
        return cls(status=status, reason=reason)


class PoseEstimator(Protocol):
    """A pose estimator must provide:

    1. ``measure(image, frame_index)``: the :class:`PoseMeasurement` of one frame, given
       as a BGR or grey ``numpy.ndarray`` of the camera's size; never a wrong pose: a
       frame it cannot measure is ``PoseMeasurement.lost`` with a status and reason;
    2. ``delay_frames``: how many frames the estimator's filter delays its output [-]
       (0 for no filter), so that a reader can align it with the swing;
    3. ``yaw_ambiguity``: what its yaws can say, the same for every frame;
    4. ``measures_swing``: whether its measurements carry the swing (roll); when not,
       the session runs the swing tracker beside it.
    """

    @property
    def delay_frames(self) -> float: ...

    @property
    def yaw_ambiguity(self) -> YawAmbiguity: ...

    @property
    def measures_swing(self) -> bool: ...

    def measure(self, image: np.ndarray, frame_index: int) -> PoseMeasurement: ...
