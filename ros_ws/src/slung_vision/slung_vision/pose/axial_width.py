"""|yaw| (sign unknown) and swing from the axial camera, by the box's visible faces.

Pure numpy/OpenCV; no rclpy. The axial camera (TunnelView.AXIAL) sees the box end-on
at zero yaw. The silhouette's width w = L|sin psi| + W|cos psi| alone is not monotonic
on 0..90 deg (for the CONEX it peaks at atan(L/W) = 53 deg), so this estimator also
finds the vertical edge between the two visible faces, which differ in brightness
(Lambert shading; a real box under tunnel light too): the three edges' image positions
(left outline, inner edge, right outline) fix |psi| where the width alone does not.

1. The silhouette (:mod:`.silhouette`), gated on the box's area range; a first swing
   from the ray through its centroid met with the plane x = 0 (pitch assumed 0):
   ``roll = atan2(y, -z)``.
2. The frame is turned about the centroid so that the box's vertical edges at that
   swing are upright; the mean grey of the middle half of the silhouette's rows gives
   a profile across it. The inner edge is the best two-level split of the profile inside
   the silhouette, kept when its step is at least :data:`MIN_FACE_STEP` grey levels; all
   three edges, and the silhouette's height over its middle columns, are placed to a
   fraction of a pixel by the coverage of the pixels across each (per face grey against
   the background).
3. psi is searched over [-90, 90) deg. At each psi the swing is the one that puts the
   projected box's hull centroid on the silhouette's (perspective makes the two differ
   from the box centre's image by up to a degree of swing), and the image scale is the
   observed height over the projected one (the pitch moves the box along the view; 2 deg
   of trail is 1 % of scale, enough to swap the width's two answers). The cost is the
   squared misfit of the three edges (two without an inner edge). |psi| of the best fit
   is reported, YAW_MAGNITUDE_ONLY, with that swing (a view along the stream cannot
   tell psi from -psi of a box symmetric under a mirror).
4. A fit whose box overlaps the silhouette by less than MIN_OVERLAP (intersection over
   union, as in :mod:`.planform`, at the best and any alike candidate) is INCONSISTENT:
   clutter of the right area is no box. When a |psi| more than :data:`AMBIGUITY_DEG`
   from the best fits nearly as well (cost within :data:`AMBIGUITY_COST_RATIO` of the
   best's, or of the edge noise), the frame is YAW_AMBIGUOUS with yaw NaN and the two
   candidates in ``reason``.

Where it fails (flagged, not wrong): near |psi| = 90 deg the end face is a sliver, the
inner edge is lost and the width alone leaves two candidates (about 15 deg and 90 deg for
the CONEX): YAW_AMBIGUOUS. Near psi = 0 the side face is a sliver, hidden altogether by perspective
below atan(W / 2 / distance) (4 deg at 1.2 m): |psi| and the swing trade against each
other there and the frame is YAW_AMBIGUOUS; beyond a few degrees the width and height
fix it. Where the two faces happen to be lit alike the
inner edge is lost too (same rule). Pitch is reported NaN (its scale estimate is used, not
reported); the camera is assumed level with the box (its top and bottom faces edge-on
or nearly): a camera looking well down on the box shows the top face, which the height
measure does not model.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import project_points
from slung_vision.pose.base import PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.kinematics import BoxPose
from slung_vision.pose.planform import (
    MIN_OVERLAP,
    SilhouetteEstimator,
    box_corners_m,
    centroid_ray_m,
    overlap,
)
from slung_vision.pose.silhouette import polygon_moments, to_grey

#: Least grey-level step between the two visible faces for the inner edge to count [-].
MIN_FACE_STEP: float = 8.0

#: A candidate |yaw| more than this from the best that fits nearly as well makes the
#: frame ambiguous [deg] (the axial target's precision).
AMBIGUITY_DEG: float = 3.0

#: "Nearly as well": the second candidate's cost within this factor of the best's [-].
AMBIGUITY_COST_RATIO: float = 4.0

#: The edges' placement noise the costs are compared with [px].
EDGE_NOISE_PX: float = 0.3

#: Largest rms misfit of an accepted fit [px].
MAX_MISFIT_PX: float = 1.5

#: The yaw grid of the search [deg].
YAW_GRID_DEG: np.ndarray = np.arange(-90.0, 90.0, 0.5)

#: Vertical edges of the box: pairs of corner indices (bottom, top) of
#: :func:`~slung_vision.pose.planform.box_corners_m`.
VERTICAL_EDGES: tuple[tuple[int, int], ...] = ((0, 1), (2, 3), (4, 5), (6, 7))


class AxialWidthYawEstimator(SilhouetteEstimator):
    """|yaw| and swing from the axial camera (see the module docstring)."""

    @property
    def yaw_ambiguity(self) -> YawAmbiguity:
        return YawAmbiguity.MAGNITUDE_ONLY

    def roll_from_centroid(self, u_px: float, v_px: float) -> float | None:
        """Swing from the centroid's ray met with the plane x = 0 (pitch 0)."""
        origin, direction = centroid_ray_m(self.intrinsics, self.camera_pose, u_px, v_px)
        if abs(direction[0]) < 1e-9:
            return None
        point = origin + (-origin[0] / direction[0]) * direction
        return math.atan2(float(point[1]), float(-point[2]))

    def vertical_edges_px(self, roll_rad: float | np.ndarray, yaw_rad: np.ndarray
                          ) -> np.ndarray:
        """The 4 vertical edges of the box at each (roll, yaw) (pitch 0): (u, v) of their
        bottom and top ends [px] and their midpoints' depth along the view [m], shape
        (n, 4, 5)."""
        yaws = np.atleast_1d(np.asarray(yaw_rad, dtype=float))
        rolls = np.broadcast_to(np.asarray(roll_rad, dtype=float), yaws.shape)
        corners = np.stack([box_corners_m(BoxPose(float(r), 0.0, float(y)), self.geometry)
                            for r, y in zip(rolls, yaws)])
        image = project_points(corners.reshape(-1, 3), self.intrinsics,
                               self.camera_pose).reshape(yaws.size, 8, 2)
        depth = self.camera_pose.to_camera(corners.reshape(-1, 3))[:, 2].reshape(yaws.size, 8)
        bottom = [a for a, _ in VERTICAL_EDGES]
        top = [b for _, b in VERTICAL_EDGES]
        return np.concatenate([image[:, bottom], image[:, top],
                               (0.5 * (depth[:, bottom] + depth[:, top]))[..., None]], axis=2)

    def predicted_edges(self, roll_rad: float | np.ndarray, yaw_rad: np.ndarray,
                        turn: np.ndarray, row: float) -> np.ndarray:
        """(left, inner, right) u [px] of the box in the turned frame at ``row``, for
        each yaw, shape (n, 3)."""
        edges = self.vertical_edges_px(roll_rad, yaw_rad)
        p0 = edges[..., 0:2] @ turn[:, :2].T + turn[:, 2]
        p1 = edges[..., 2:4] @ turn[:, :2].T + turn[:, 2]
        dv = p1[..., 1] - p0[..., 1]
        safe = np.where(np.abs(dv) < 1e-9, 1.0, dv)
        t = np.where(np.abs(dv) < 1e-9, 0.5, (row - p0[..., 1]) / safe)
        u = p0[..., 0] + t * (p1[..., 0] - p0[..., 0])
        nearest = np.argmin(edges[..., 4], axis=1)
        inner = u[np.arange(u.shape[0]), nearest]
        return np.stack([u.min(axis=1), inner, u.max(axis=1)], axis=1)

    def measure(self, image: np.ndarray, frame_index: int) -> PoseMeasurement:
        """|yaw| and swing of one frame, or why not."""
        search = self.finder.find(image)
        if search.silhouette is None:
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE, search.reason)
        sil = search.silhouette
        roll = self.roll_from_centroid(sil.moments.u_px, sil.moments.v_px)
        if roll is None:
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE,
                                        'the centroid\'s ray misses the swing plane')
        # Turn the frame so that the vertical edges at this swing are upright.
        edges = self.vertical_edges_px(roll, np.zeros(1))[0]
        # The edges' lean from image-up, clockwise on the screen; turned back.
        tilt = math.atan2(float(np.mean(edges[:, 2] - edges[:, 0])),
                          float(np.mean(edges[:, 1] - edges[:, 3])))
        centre = (float(sil.moments.u_px), float(sil.moments.v_px))
        turn = cv2.getRotationMatrix2D(centre, math.degrees(tilt), 1.0)
        grey = to_grey(image).astype(np.float32)
        size = (grey.shape[1], grey.shape[0])
        turned = cv2.warpAffine(grey, turn, size, flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_REPLICATE)
        mask = cv2.warpAffine(sil.mask, turn, size, flags=cv2.INTER_NEAREST)
        backdrop: np.ndarray
        if self.background is None:
            border = np.concatenate([grey[0], grey[-1], grey[:, 0], grey[:, -1]])
            backdrop = np.full_like(grey, float(np.median(border)))
        else:
            backdrop = cv2.warpAffine(self.background.astype(np.float32), turn, size,
                                      flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        rows = np.flatnonzero(mask.any(axis=1))
        cols = np.flatnonzero(mask.any(axis=0))
        top, bottom = int(rows[0]), int(rows[-1])
        quarter = (bottom - top) // 4
        band = slice(top + quarter, bottom - quarter + 1)
        left, right = int(cols[0]), int(cols[-1])
        lo, hi = max(left - 4, 0), min(right + 5, grey.shape[1])
        profile = turned[band, lo:hi].mean(axis=0)
        back = backdrop[band, lo:hi].mean(axis=0)
        row = 0.5 * (band.start + band.stop - 1)
        observed = measure_edges(profile, back, left - lo, right - lo)
        if observed is None:
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE,
                                        'the silhouette is too narrow to measure')
        observed = observed + lo
        columns = np.linspace(0.75 * left + 0.25 * right, 0.25 * left + 0.75 * right, 9)
        height = measure_height(turned, backdrop, mask, columns)
        if not math.isfinite(height):
            return PoseMeasurement.lost(PoseStatus.NO_SILHOUETTE,
                                        'the silhouette\'s height cannot be measured')
        return self.fit_yaw(observed, roll, turn, row, sil.mask, Heights(columns, height),
                            float(sil.moments.u_px))

    def predicted_heights(self, roll_rad: float, yaw_rad: np.ndarray, turn: np.ndarray,
                          columns_px: np.ndarray) -> np.ndarray:
        """The box's mean vertical extent [px] over ``columns_px`` of the turned frame,
        for each yaw (pitch 0), shape (n,)."""
        heights = np.empty(yaw_rad.size)
        for k, yaw in enumerate(yaw_rad):
            corners = box_corners_m(BoxPose(roll_rad, 0.0, float(yaw)), self.geometry)
            image = project_points(corners, self.intrinsics, self.camera_pose)
            heights[k] = hull_height(image @ turn[:, :2].T + turn[:, 2], columns_px)
        return heights

    def hull_centroids_u(self, roll_rad: float, yaw_rad: np.ndarray, turn: np.ndarray
                         ) -> np.ndarray:
        """The u [px] of the box's hull centroid in the turned frame, for each yaw."""
        centroids = np.empty(yaw_rad.size)
        for k, yaw in enumerate(yaw_rad):
            corners = box_corners_m(BoxPose(roll_rad, 0.0, float(yaw)), self.geometry)
            image = project_points(corners, self.intrinsics, self.camera_pose)
            centroids[k] = polygon_moments(image @ turn[:, :2].T + turn[:, 2]).u_px
        return centroids

    def fit_yaw(self, observed: np.ndarray, roll: float, turn: np.ndarray,
                row: float, mask: np.ndarray, heights: Heights,
                centroid_u_px: float) -> PoseMeasurement:
        """The yaw search of step 3 and 4, on the observed (left[, inner], right) u."""
        use = [0, 1, 2] if np.isfinite(observed[1]) else [0, 2]
        yaws = np.radians(YAW_GRID_DEG)
        # The depth (the pitch moves the box along the view) scales the image: the box's
        # height, which hardly depends on the yaw, measures it.
        scale = heights.height_px / self.predicted_heights(roll, yaws, turn,
                                                           heights.columns_px)
        # Each yaw's swing: the one that puts the box's hull centroid on the silhouette's.
        step_rad = 1e-3
        at_roll = self.hull_centroids_u(roll, yaws, turn)
        rate = (self.hull_centroids_u(roll + step_rad, yaws, turn) - at_roll) / step_rad
        rolls = roll + (centroid_u_px - at_roll) / np.where(np.abs(rate) > 1e-6, rate, np.inf)
        predicted = self.predicted_edges(rolls, yaws, turn, row)
        middle = predicted[:, [0, 2]].mean(axis=1, keepdims=True)
        predicted = middle + scale[:, None] * (predicted - middle)
        cost = np.sum((observed[use] - predicted[:, use]) ** 2, axis=1)
        best = int(np.argmin(cost))
        if len(use) == 3 and cost[best] > MAX_MISFIT_PX ** 2 * 3:
            # A false inner edge: the width alone.
            return self.fit_yaw(np.array([observed[0], math.nan, observed[2]]), roll, turn,
                                row, mask, heights, centroid_u_px)
        if cost[best] > MAX_MISFIT_PX ** 2 * len(use):
            return PoseMeasurement.lost(PoseStatus.INCONSISTENT,
                                        f'no yaw fits the box\'s edges (rms '
                                        f'{math.sqrt(cost[best] / len(use)):.1f} px)')
        magnitude = np.abs(YAW_GRID_DEG)
        best_deg = refine(YAW_GRID_DEG, cost, best)
        # The scale's pitch: the box nearer the camera by depth (1 - 1 / scale).
        depth_m = float(self.camera_pose.to_camera(np.zeros((1, 3)))[0, 2])
        candidates = [best]
        floor = EDGE_NOISE_PX ** 2 * len(use)
        alike = np.flatnonzero(cost < AMBIGUITY_COST_RATIO * max(float(cost[best]), floor))
        spread = np.abs(magnitude[alike] - abs(best_deg))
        second = int(alike[int(np.argmax(spread))])
        ambiguous = float(spread.max()) > AMBIGUITY_DEG
        if ambiguous:
            candidates.append(second)
        fit_overlap = 0.0
        for index in candidates:
            along = depth_m * (1.0 - 1.0 / float(scale[index])) / self.geometry.centre_distance_m
            pose = BoxPose(float(rolls[index]), math.asin(min(max(along, -1.0), 1.0)),
                           float(yaws[index]))
            fit_overlap = max(fit_overlap, overlap(mask, pose, self.geometry, self.intrinsics,
                                                   self.camera_pose))
        if fit_overlap < MIN_OVERLAP:
            return PoseMeasurement.lost(PoseStatus.INCONSISTENT,
                                        f'the fitted box overlaps the silhouette by '
                                        f'{fit_overlap:.2f} < {MIN_OVERLAP}')
        if ambiguous:
            return PoseMeasurement.lost(
                PoseStatus.YAW_AMBIGUOUS,
                f'|yaw| {abs(best_deg):.1f} or {magnitude[second]:.1f} deg fit alike '
                f'({"inner edge" if len(use) == 3 else "width only"})')
        return PoseMeasurement(PoseStatus.OK, roll_rad=float(rolls[best]),
                               yaw_rad=math.radians(abs(best_deg)),
                               yaw_ambiguity=YawAmbiguity.MAGNITUDE_ONLY,
                               reason='|yaw| only: its sign is unknown')


class Heights(NamedTuple):
    """The silhouette's mean vertical extent over some columns of the turned frame."""

    columns_px: np.ndarray
    height_px: float


def hull_height(points_px: np.ndarray, columns_px: np.ndarray) -> float:
    """The mean vertical extent [px] of the convex hull of points (n, 2) over columns."""
    hull = cv2.convexHull(np.asarray(points_px, np.float32).reshape(-1, 1, 2)).reshape(-1, 2)
    start, end = hull.astype(float), np.roll(hull, -1, axis=0).astype(float)
    du = end[:, 0] - start[:, 0]
    u = np.asarray(columns_px, dtype=float)[None, :]
    lo, hi = np.minimum(start[:, :1], end[:, :1]), np.maximum(start[:, :1], end[:, :1])
    crosses = (u >= lo) & (u <= hi) & (np.abs(du)[:, None] > 1e-9)
    t = (u - start[:, :1]) / np.where(np.abs(du) > 1e-9, du, 1.0)[:, None]
    v = start[:, 1:2] + t * (end[:, 1:2] - start[:, 1:2])
    top = np.where(crosses, v, np.inf).min(axis=0)
    bottom = np.where(crosses, v, -np.inf).max(axis=0)
    return float(np.mean(bottom - top))


def measure_height(turned: np.ndarray, backdrop: np.ndarray, mask: np.ndarray,
                   columns_px: np.ndarray) -> float:
    """The silhouette's mean vertical extent [px] over columns, each end placed by the
    pixels' coverage (the column's own face grey against the background)."""
    heights = []
    for column in np.round(columns_px).astype(int):
        rows = np.flatnonzero(mask[:, column])
        if rows.size < 12:
            return math.nan
        top, bottom = int(rows[0]), int(rows[-1])
        grey, back = turned[:, column], backdrop[:, column]
        face = float(np.median(grey[top + 4:bottom - 3]))
        lo, hi = max(top - 3, 0), min(bottom + 3, grey.size - 1)
        span = face - back
        share = np.clip((grey - back) / np.where(np.abs(span) < 1.0, np.nan, span), 0.0, 1.0)
        upper = (top + 3) + 0.5 - float(np.nansum(share[lo:top + 4]))
        lower = (bottom - 3) - 0.5 + float(np.nansum(share[bottom - 3:hi + 1]))
        heights.append(lower - upper)
    return float(np.mean(heights))


def refine(grid_deg: np.ndarray, cost: np.ndarray, best: int) -> float:
    """The grid's best point refined by a parabola through its neighbours [deg]."""
    if 0 < best < grid_deg.size - 1:
        c0, c1, c2 = cost[best - 1], cost[best], cost[best + 1]
        curvature = c0 - 2.0 * c1 + c2
        if curvature > 0.0:
            step = float(grid_deg[1] - grid_deg[0])
            return float(grid_deg[best]) + 0.5 * step * float(c0 - c2) / float(curvature)
    return float(grid_deg[best])


def measure_edges(profile: np.ndarray, back: np.ndarray, left: int, right: int
                  ) -> np.ndarray | None:
    """(left outline, inner edge or NaN, right outline) [px, profile index] from the mean
    grey profile across the silhouette (``left``..``right`` its mask's extent)."""
    inner_lo, inner_hi = left + 3, right - 3
    if inner_hi - inner_lo < 4:
        return None
    interior = profile[inner_lo:inner_hi + 1]
    # Best two-level split of the interior (least squares).
    cumsum = np.cumsum(interior)
    cumsq = np.cumsum(interior ** 2)
    n = interior.size
    k = np.arange(2, n - 1)
    left_sse = cumsq[k - 1] - cumsum[k - 1] ** 2 / k
    right_sum = cumsum[-1] - cumsum[k - 1]
    right_sse = (cumsq[-1] - cumsq[k - 1]) - right_sum ** 2 / (n - k)
    split = int(k[int(np.argmin(left_sse + right_sse))])
    first = float(np.median(interior[:max(split - 1, 1)]))
    second = float(np.median(interior[min(split + 1, n - 1):]))
    inner = math.nan
    if abs(first - second) >= MIN_FACE_STEP:
        # Coverage of the first face across the step, over a window of 3 px each side.
        a, b = inner_lo + max(split - 3, 0), inner_lo + min(split + 3, n - 1)
        share = np.clip((profile[a:b + 1] - second) / (first - second), 0.0, 1.0)
        inner = a - 0.5 + float(share.sum())
    else:
        first = second = float(np.median(interior))

    def coverage(lo: int, hi: int, face: float) -> float:
        span = face - back[lo:hi + 1]
        span = np.where(np.abs(span) < 1.0, np.nan, span)
        share = np.clip((profile[lo:hi + 1] - back[lo:hi + 1]) / span, 0.0, 1.0)
        return float(np.nansum(share))

    lo = max(left - 3, 0)
    outline_left = (left + 3) + 0.5 - coverage(lo, left + 3, first)
    hi = min(right + 3, profile.size - 1)
    outline_right = (right - 3) - 0.5 + coverage(right - 3, hi, second)
    return np.array([outline_left, inner, outline_right])
