"""The pinhole camera with lens distortion, and where it stands in the tunnel.

Pure numpy/OpenCV; no rclpy. :class:`CameraIntrinsics` is OpenCV's model (focal
lengths, principal point, the plumb-bob distortion k1, k2, p1, p2, k3), read from and
written to a YAML file in OpenCV's FileStorage layout or ROS ``camera_info`` layout
(:mod:`.camera_file`). :class:`CameraPose` is the camera's pose in the tunnel frame
(REP 103: x downstream, y toward the port wall, z up, origin at the sling pivot), with
the three views a tunnel uses (:func:`view_pose`). The renderer projects with
:func:`project_points` and the pose estimator inverts the same model.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import cast

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError

#: Distortion coefficients of the plumb-bob model, in OpenCV's order.
DISTORTION_NAMES: tuple[str, ...] = ('k1', 'k2', 'p1', 'p2', 'k3')


@dataclass(frozen=True)
class CameraIntrinsics:
    """A calibrated pinhole camera with plumb-bob distortion (OpenCV's model).

    Pixel centres are at integer coordinates (OpenCV's convention): pixel (0, 0) covers
    [-1/2, 1/2] in u and v.

    Attributes
    ----------
    width_px, height_px : int
        Image size [px].
    fx_px, fy_px : float
        Focal lengths [px].
    cx_px, cy_px : float
        Principal point [px].
    distortion : tuple of float
        (k1, k2, p1, p2, k3) [-]; all zero for an ideal lens.
    """

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ('width_px', 'height_px'):
            value = getattr(self, name)
            if int(value) != value or not 16 <= value <= 16384:
                raise SlungVisionError(f'camera {name}={value!r} must be an integer in '
                                       '[16, 16384]')
        for name in ('fx_px', 'fy_px'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'camera {name}={value!r} must be a positive focal '
                                       'length in pixels')
        for name in ('cx_px', 'cy_px'):
            if not math.isfinite(getattr(self, name)):
                raise SlungVisionError(f'camera {name}={getattr(self, name)!r} must be finite')
        if len(self.distortion) != len(DISTORTION_NAMES) or not all(
                math.isfinite(k) for k in self.distortion):
            raise SlungVisionError(f'camera distortion={self.distortion!r} must be five finite '
                                   f'coefficients {DISTORTION_NAMES}')

    @property
    def camera_matrix(self) -> np.ndarray:
        """The 3 x 3 matrix K [px]."""
        return np.array([[self.fx_px, 0.0, self.cx_px],
                         [0.0, self.fy_px, self.cy_px],
                         [0.0, 0.0, 1.0]])

    @property
    def distortion_vector(self) -> np.ndarray:
        """(k1, k2, p1, p2, k3) as OpenCV takes them, shape (5,)."""
        return np.asarray(self.distortion, dtype=float)

    @classmethod
    def ideal(cls, width_px: int, height_px: int, horizontal_fov_deg: float
              ) -> CameraIntrinsics:
        """A distortion-free camera with square pixels, centred principal point and the
        given horizontal field of view."""
        if not 1.0 <= horizontal_fov_deg <= 170.0:
            raise SlungVisionError(f'horizontal_fov_deg={horizontal_fov_deg!r} must lie in '
                                   '[1, 170]')
        focal = 0.5 * width_px / math.tan(math.radians(0.5 * horizontal_fov_deg))
        return cls(width_px, height_px, focal, focal, 0.5 * (width_px - 1),
                   0.5 * (height_px - 1))


class TunnelView(enum.Enum):
    """The views a tunnel camera usually has of the load."""

    #: On the tunnel axis downstream of the load, looking upstream (-x): image right is
    #: tunnel +y, as in the 2-D looks (``image_sign`` +1).
    AXIAL = 'axial'
    #: In the starboard (-y) wall, looking across the stream toward +y.
    SIDE = 'side'
    #: In the ceiling above the pivot, looking down (-z).
    TOP = 'top'
    #: In the floor below the load, looking up (+z).
    BOTTOM = 'bottom'


@dataclass(frozen=True)
class CameraPose:
    """Where the camera is in the tunnel frame and how it is turned.

    Attributes
    ----------
    rotation : numpy.ndarray
        R, shape (3, 3): a point p in the tunnel frame is at ``R @ (p - position_m)`` in
        the camera's optical frame (x right, y down, z along the view).
    position_m : numpy.ndarray
        The camera's optical centre in the tunnel frame [m], shape (3,).
    """

    rotation: np.ndarray = field(repr=False)
    position_m: np.ndarray

    def __post_init__(self) -> None:
        rotation = np.asarray(self.rotation, dtype=float)
        position = np.asarray(self.position_m, dtype=float)
        if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3),
                                                       atol=1e-9) \
                or not np.isclose(np.linalg.det(rotation), 1.0, atol=1e-9):
            raise SlungVisionError('camera rotation must be a proper 3 x 3 rotation matrix')
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise SlungVisionError(f'camera position_m={self.position_m!r} must be three '
                                   'finite numbers')
        object.__setattr__(self, 'rotation', rotation)
        object.__setattr__(self, 'position_m', position)

    @classmethod
    def look_at(cls, position_m: np.ndarray | tuple[float, float, float],
                target_m: np.ndarray | tuple[float, float, float],
                up: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 1.0)) -> CameraPose:
        """A camera at ``position_m`` looking at ``target_m``, with ``up`` (tunnel frame)
        appearing up in the image (image -v)."""
        position = np.asarray(position_m, dtype=float)
        forward = np.asarray(target_m, dtype=float) - position
        norm = float(np.linalg.norm(forward))
        if norm == 0.0:
            raise SlungVisionError('camera target_m must differ from its position_m')
        forward /= norm
        up_vector = np.asarray(up, dtype=float)
        right = np.cross(forward, up_vector)
        if float(np.linalg.norm(right)) < 1e-9:
            raise SlungVisionError('camera up must not lie along its line of sight')
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return cls(np.vstack([right, down, forward]), position)

    @property
    def rvec_tvec(self) -> tuple[np.ndarray, np.ndarray]:
        """The pose as OpenCV's (rvec, tvec): tunnel frame to camera frame."""
        rvec, _ = cv2.Rodrigues(self.rotation)
        return rvec.reshape(3), -self.rotation @ self.position_m

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """Points in the tunnel frame, shape (n, 3), in the camera frame."""
        return cast(np.ndarray,
                    (np.asarray(points_m, dtype=float) - self.position_m) @ self.rotation.T)


def view_pose(view: TunnelView, distance_m: float, target_m: np.ndarray | tuple[
        float, float, float] = (0.0, 0.0, 0.0)) -> CameraPose:
    """The camera of ``view`` at ``distance_m`` from ``target_m`` (the load's rest
    position, say), looking at it.

    Image up is tunnel +z for the axial and side cameras and downstream (+x) for the top
    and bottom ones. Image right is tunnel +y for the axial camera (downstream of the
    load, looking upstream), downstream (+x) for the side camera (in the starboard wall,
    looking toward +y), -y for the top camera and +y for the bottom one.
    """
    if not (math.isfinite(distance_m) and distance_m > 0.0):
        raise SlungVisionError(f'distance_m={distance_m!r} must be positive')
    target = np.asarray(target_m, dtype=float)
    if view is TunnelView.AXIAL:
        return CameraPose.look_at(target + np.array([distance_m, 0.0, 0.0]), target)
    if view is TunnelView.SIDE:
        return CameraPose.look_at(target - np.array([0.0, distance_m, 0.0]), target)
    if view is TunnelView.TOP:
        return CameraPose.look_at(target + np.array([0.0, 0.0, distance_m]), target,
                                  up=(1.0, 0.0, 0.0))
    return CameraPose.look_at(target - np.array([0.0, 0.0, distance_m]), target,
                              up=(1.0, 0.0, 0.0))


def project_points(points_m: np.ndarray, intrinsics: CameraIntrinsics,
                   pose: CameraPose) -> np.ndarray:
    """Image positions [px] of tunnel-frame points [m], shape (n, 3) -> (n, 2), through
    the lens's distortion. A point at or behind the camera's plane is NaN."""
    points = np.asarray(points_m, dtype=float).reshape(-1, 3)
    depth = pose.to_camera(points)[:, 2]
    rvec, tvec = pose.rvec_tvec
    image, _ = cv2.projectPoints(points, rvec, tvec, intrinsics.camera_matrix,
                                 intrinsics.distortion_vector)
    image = image.reshape(-1, 2)
    image[depth <= 1e-9] = np.nan
    return image
