"""Yaw (modulo a half turn) and swing from the box's planform, seen from above or below.

Pure numpy/OpenCV; no rclpy. A ceiling or floor camera (TunnelView.TOP/BOTTOM) sees the
box's planform, an L x W rectangle (plus a sliver of the side faces in perspective):
its orientation is the yaw modulo pi (the box is symmetric under a half turn), and its
position the swing. The estimator:

1. finds the silhouette (:mod:`.silhouette`), gated on the area range the box can have
   at the sling's length in this view;
2. starts the swing and pitch from the ray through the (undistorted) centroid met with
   the sphere |c| = l about the pivot, and the yaw from the silhouette's major axis
   carried onto the horizontal plane through that point;
3. refines (yaw, roll, pitch) by Gauss-Newton so that the projected box's convex hull
   has the silhouette's centroid and second moments (exact perspective, lens distortion
   through :func:`project_points`);
4. refuses (INCONSISTENT) a fit whose hull overlaps the silhouette by less than
   :data:`MIN_OVERLAP` (intersection over union): clutter of the right area is no box.

It reports yaw (``wrap_half_turn``, YAW_MODULO_HALF_TURN) and roll; pitch is fitted
(it moves the centroid) but reported NaN, as the brief for issue 21 asks. It fails when
the planform is near-square (L close to W: the orientation is lost in the noise), when
the box is cut by the frame's edge, and when the sling or a support covers much of it.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics, CameraPose, project_points
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.kinematics import BoxPose, box_rotation, wrap_half_turn
from slung_vision.pose.silhouette import (
    ImageMoments,
    SilhouetteFinder,
    polygon_moments,
    to_grey,
)

#: Least intersection over union of the fitted box's hull and the silhouette [-].
MIN_OVERLAP: float = 0.95

#: Gauss-Newton iterations of the fit.
FIT_ITERATIONS: int = 8

#: Largest swing (and pitch) the area gate allows for [rad].
MAX_SWING_RAD: float = math.radians(30.0)


class BoxGeometry(NamedTuple):
    """The box's size and the sling's length [m]."""

    length_m: float
    width_m: float
    height_m: float
    centre_distance_m: float


def check_geometry(box_length_m: float, box_width_m: float, box_height_m: float,
                   centre_distance_m: float) -> BoxGeometry:
    """The box geometry, checked: all positive and finite."""
    geometry = BoxGeometry(box_length_m, box_width_m, box_height_m, centre_distance_m)
    names = ('box_length_m', 'box_width_m', 'box_height_m', 'centre_distance_m')
    for name, value in zip(names, geometry):
        if not (math.isfinite(value) and value > 0.0):
            raise SlungVisionError(f'{name}={value!r} must be a positive length in metres')
    return geometry


def box_corners_m(pose: BoxPose, geometry: BoxGeometry) -> np.ndarray:
    """The box's 8 corners in the tunnel frame [m], shape (8, 3); corner i has body
    signs (x, y, z) from bits 2, 1, 0 of i (set: +)."""
    half = 0.5 * np.array([geometry.length_m, geometry.width_m, geometry.height_m])
    signs = np.array([[1 if i & 4 else -1, 1 if i & 2 else -1, 1 if i & 1 else -1]
                      for i in range(8)], dtype=float)
    rotation = box_rotation(pose)
    centre = rotation @ np.array([0.0, 0.0, -geometry.centre_distance_m])
    return np.asarray(centre + (signs * half) @ rotation.T, dtype=float)


def centroid_ray_m(intrinsics: CameraIntrinsics, camera_pose: CameraPose, u_px: float,
                   v_px: float) -> tuple[np.ndarray, np.ndarray]:
    """(origin, unit direction) in the tunnel frame of the ray through an image point,
    undistorted."""
    point = np.array([[[u_px, v_px]]], dtype=np.float64)
    normalised = cv2.undistortPoints(point, intrinsics.camera_matrix,
                                     intrinsics.distortion_vector).reshape(2)
    direction = camera_pose.rotation.T @ np.array([normalised[0], normalised[1], 1.0])
    return camera_pose.position_m.copy(), direction / np.linalg.norm(direction)


def sphere_point_m(origin: np.ndarray, direction: np.ndarray, radius_m: float
                   ) -> np.ndarray | None:
    """Where a ray meets the sphere |p| = radius below the pivot (the lower of the two
    points), or None when it misses."""
    b = float(origin @ direction)
    c = float(origin @ origin) - radius_m ** 2
    disc = b * b - c
    if disc < 0.0:
        return None
    roots = (-b - math.sqrt(disc), -b + math.sqrt(disc))
    points = [origin + t * direction for t in roots if t > 0.0]
    if not points:
        return None
    return min(points, key=lambda p: float(p[2]))


def predicted_moments(pose: BoxPose, geometry: BoxGeometry, intrinsics: CameraIntrinsics,
                      camera_pose: CameraPose) -> ImageMoments:
    """The moments of the box's projected convex hull at ``pose``."""
    image = project_points(box_corners_m(pose, geometry), intrinsics, camera_pose)
    if not np.all(np.isfinite(image)):
        return ImageMoments(0.0, math.nan, math.nan, math.nan, math.nan, math.nan)
    return polygon_moments(image)


def area_range_px(geometry: BoxGeometry, intrinsics: CameraIntrinsics,
                  camera_pose: CameraPose) -> tuple[float, float]:
    """The least and largest silhouette area [px^2] over yaw and swing to
    :data:`MAX_SWING_RAD`, widened by half and 60 % for the mask's edges and the pitch."""
    areas = []
    for yaw_deg in range(0, 180, 15):
        for roll in (-MAX_SWING_RAD, 0.0, MAX_SWING_RAD):
            for pitch in (-MAX_SWING_RAD, 0.0, MAX_SWING_RAD):
                pose = BoxPose(roll, pitch, math.radians(yaw_deg))
                area = predicted_moments(pose, geometry, intrinsics, camera_pose).area_px
                if area > 0.0:
                    areas.append(area)
    if not areas:
        raise SlungVisionError('the camera does not see the box at the sling\'s geometry')
    return 0.5 * min(areas), 1.6 * max(areas)


def shape_residual(observed: ImageMoments, predicted: ImageMoments) -> np.ndarray:
    """Centroid and anisotropy differences [px]: du, dv and the two components of the
    second moments' deviatoric part over the observed size (insensitive to the mask's
    edge dilation, which adds to uu and vv alike)."""
    size = math.sqrt(max(observed.uu_px2 + observed.vv_px2, 1e-9))
    return np.array([
        observed.u_px - predicted.u_px,
        observed.v_px - predicted.v_px,
        ((observed.uu_px2 - observed.vv_px2) - (predicted.uu_px2 - predicted.vv_px2)) / size,
        2.0 * (observed.uv_px2 - predicted.uv_px2) / size,
    ])


def overlap(mask: np.ndarray, pose: BoxPose, geometry: BoxGeometry,
            intrinsics: CameraIntrinsics, camera_pose: CameraPose) -> float:
    """Intersection over union of the silhouette and the fitted box's hull [-]."""
    image = project_points(box_corners_m(pose, geometry), intrinsics, camera_pose)
    if not np.all(np.isfinite(image)):
        return 0.0
    hull = cv2.convexHull(np.round(image * 16.0).astype(np.int32).reshape(-1, 1, 2))
    predicted = np.zeros_like(mask)
    cv2.fillConvexPoly(predicted, hull, 255, lineType=cv2.LINE_8, shift=4)
    inside = mask > 0
    drawn = predicted > 0
    union = float(np.count_nonzero(inside | drawn))
    return float(np.count_nonzero(inside & drawn)) / union if union else 0.0


class SilhouetteEstimator:
    """What the silhouette's estimators share: the camera, the box on its sling, the
    silhouette finder gated on the areas the box can have in this view, no filter, and
    the swing from the silhouette's place. A subclass must provide:

    1. ``yaw_ambiguity``: what its yaws can say;
    2. ``measure(image, frame_index)``: the pose (``pose.base.PoseEstimator``).
    """

    def __init__(self, intrinsics: CameraIntrinsics, camera_pose: CameraPose,
                 box_length_m: float, box_width_m: float, box_height_m: float,
                 centre_distance_m: float, background: np.ndarray | None = None) -> None:
        self.intrinsics = intrinsics
        self.camera_pose = camera_pose
        self.geometry = check_geometry(box_length_m, box_width_m, box_height_m,
                                       centre_distance_m)
        if background is not None and np.asarray(background).shape[:2] != (
                intrinsics.height_px, intrinsics.width_px):
            raise SlungVisionError('background image must be the camera\'s '
                                   f'{intrinsics.width_px}x{intrinsics.height_px} px')
        self.background = None if background is None else to_grey(background)
        min_area, max_area = area_range_px(self.geometry, intrinsics, camera_pose)
        self.finder = SilhouetteFinder(background, min_area, max_area)

    @property
    def delay_frames(self) -> float:
        return 0.0

    @property
    def measures_swing(self) -> bool:
        """The swing comes from the silhouette's place (the session needs no swing tracker)."""
        return True


class PlanformYawEstimator(SilhouetteEstimator):
    """Yaw modulo pi and swing from a top or bottom camera (see the module docstring)."""

    @property
    def yaw_ambiguity(self) -> YawAmbiguity:
        return YawAmbiguity.MODULO_HALF_TURN

    def initial_pose(self, observed: ImageMoments) -> BoxPose | None:
        """Swing and pitch from the centroid's ray, yaw from the major axis."""
        origin, direction = centroid_ray_m(self.intrinsics, self.camera_pose,
                                           observed.u_px, observed.v_px)
        centre = sphere_point_m(origin, direction, self.geometry.centre_distance_m)
        if centre is None:
            return None
        x, y, z = (float(c) for c in centre)
        roll, pitch = math.atan2(y, -z), math.atan2(x, math.hypot(y, z))
        theta = observed.orientation_rad
        step_px = 10.0
        ends = []
        for sign in (-1.0, 1.0):
            o, d = centroid_ray_m(self.intrinsics, self.camera_pose,
                                  observed.u_px + sign * step_px * math.cos(theta),
                                  observed.v_px + sign * step_px * math.sin(theta))
            if abs(d[2]) < 1e-9:
                return None
            ends.append(o + ((z - o[2]) / d[2]) * d)
        axis = ends[1] - ends[0]
        return BoxPose(roll, pitch, math.atan2(float(axis[1]), float(axis[0])))

    def fit(self, observed: ImageMoments, start: BoxPose) -> BoxPose:
        """Gauss-Newton on (yaw, roll, pitch) against the silhouette's moments."""
        params = np.array([start.yaw_rad, start.roll_rad, start.pitch_rad])

        def residual(p: np.ndarray) -> np.ndarray:
            pose = BoxPose(float(p[1]), float(p[2]), float(p[0]))
            return shape_residual(observed, predicted_moments(
                pose, self.geometry, self.intrinsics, self.camera_pose))

        step = 1e-4
        for _ in range(FIT_ITERATIONS):
            r0 = residual(params)
            if not np.all(np.isfinite(r0)):
                break
            jacobian = np.empty((r0.size, 3))
            for k in range(3):
                shifted = params.copy()
                shifted[k] += step
                jacobian[:, k] = (residual(shifted) - r0) / step
            delta, *_ = np.linalg.lstsq(jacobian, -r0, rcond=None)
            delta = np.clip(delta, -0.2, 0.2)
            params = params + delta
            if float(np.max(np.abs(delta))) < 1e-7:
                break
        return BoxPose(float(params[1]), float(params[2]), float(params[0]))

    def measure(self, image: np.ndarray, frame_index: int) -> PoseMeasurement:
        """The yaw (modulo pi) and swing of one frame, or why not."""
        search = self.finder.find(image)
        if search.silhouette is None:
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE, search.reason)
        observed = search.silhouette.moments
        start = self.initial_pose(observed)
        if start is None:
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE,
                                        'the centroid\'s ray misses the sling\'s sphere')
        pose = self.fit(observed, start)
        if not all(math.isfinite(a) for a in pose) or max(
                abs(pose.roll_rad), abs(pose.pitch_rad)) > 2.0 * MAX_SWING_RAD:
            return PoseMeasurement.lost(PoseStatus.INCONSISTENT, 'the box fit diverged')
        fit_overlap = overlap(search.silhouette.mask, pose, self.geometry, self.intrinsics,
                              self.camera_pose)
        if fit_overlap < MIN_OVERLAP:
            return PoseMeasurement.lost(PoseStatus.INCONSISTENT,
                                        f'the fitted box overlaps the silhouette by '
                                        f'{fit_overlap:.2f} < {MIN_OVERLAP}')
        return PoseMeasurement(PoseStatus.OK, roll_rad=pose.roll_rad,
                               yaw_rad=wrap_half_turn(pose.yaw_rad),
                               yaw_ambiguity=YawAmbiguity.MODULO_HALF_TURN,
                               reason='yaw modulo a half turn')
