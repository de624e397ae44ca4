"""Render the slung box as a 3-D body under a pinhole camera with lens distortion.

Pure numpy/OpenCV; no rclpy. Exact geometry by ray casting: each (sub)pixel's ray is
found once per scene by undistorting the pixel grid, and each frame the rays inside
the box's projected bounding rectangle are intersected with the oriented box (slab
method in the box's body frame) and with the sling (a thin cylinder from the pivot to
the box top). A hit is shaded by its face's normal (Lambert, a key light, a weaker fill
light from the opposite side and ambient, so each face has its own grey) times the
face's albedo, which the markers of a :class:`MarkerLayout` texture with their bit
pattern and white quiet zone. ``supersample`` x ``supersample`` rays a pixel are
averaged (anti-aliasing). Pixel centres are at integer coordinates (OpenCV's).
The angle convention is :mod:`slung_vision.pose.kinematics`'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import (
    CameraIntrinsics,
    CameraPose,
    TunnelView,
    project_points,
    view_pose,
)
from slung_vision.errors import SlungVisionError
from slung_vision.pose.kinematics import BoxPose, box_centre_m, box_rotation
from slung_vision.pose.layout import FACE_AXES, MarkerLayout

#: The 1/11 CONEX box [m] and its pivot-to-centre distance (tools/render_cli.py).
CONEX_LENGTH_M = 0.22168
CONEX_WIDTH_M = 0.16626
CONEX_HEIGHT_M = 0.16626
CONEX_CENTRE_DISTANCE_M = 0.47238

#: Faces by (body axis, sign): index = 2 * axis + (0 if + else 1).
FACE_NAMES: tuple[str, ...] = ('downstream', 'upstream', 'port', 'starboard', 'top', 'bottom')

#: Albedo of the box's paint, of a marker's white (cells and quiet zone) and black.
PAINT_ALBEDO = 0.62
WHITE_ALBEDO = 0.95
BLACK_ALBEDO = 0.06
#: Grey level of the sling (unlit, dark).
SLING_GREY = 25.0
_UNDISTORT_TOLERANCE_PX = 0.01


@dataclass(frozen=True)
class BodyScene:
    """What the 3-D renderer draws and how.

    Attributes
    ----------
    intrinsics : CameraIntrinsics
        The camera (image size, focal lengths, distortion).
    camera_pose : CameraPose
        Where the camera is in the tunnel frame.
    box_length_m, box_width_m, box_height_m : float
        The box along body x, y, z [m].
    centre_distance_m : float
        Pivot to box centre [m].
    layout : MarkerLayout or None
        Markers textured on the faces (its box must be this box), or none.
    background_grey : int
        Background level [0, 255].
    light_direction : tuple of float
        Toward the key light, tunnel frame (normalised here).
    ambient : float
        Ambient light fraction [0, 1); key light is ``1 - ambient``.
    fill_fraction : float
        Strength of the fill light (from ``-light_direction``) relative to the key.
    sling_width_m : float
        Sling diameter [m]; 0 draws none.
    supersample : int
        Rays per pixel along each axis (1 to 8).
    """

    intrinsics: CameraIntrinsics
    camera_pose: CameraPose
    box_length_m: float = CONEX_LENGTH_M
    box_width_m: float = CONEX_WIDTH_M
    box_height_m: float = CONEX_HEIGHT_M
    centre_distance_m: float = CONEX_CENTRE_DISTANCE_M
    layout: MarkerLayout | None = None
    background_grey: int = 70
    light_direction: tuple[float, float, float] = (0.3, -0.55, 0.78)
    ambient: float = 0.3
    fill_fraction: float = 0.45
    sling_width_m: float = 0.004
    supersample: int = 2

    def __post_init__(self) -> None:
        for name in ('box_length_m', 'box_width_m', 'box_height_m', 'centre_distance_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'body scene {name}={value!r} must be positive')
        if 0.5 * self.box_height_m >= self.centre_distance_m:
            raise SlungVisionError('body scene: the box top must hang below the pivot '
                                   '(centre_distance_m > box_height_m / 2)')
        if not 0 <= self.background_grey <= 255:
            raise SlungVisionError(f'background_grey={self.background_grey!r} must be in '
                                   '[0, 255]')
        light = np.asarray(self.light_direction, dtype=float)
        if light.shape != (3,) or not np.all(np.isfinite(light)) or \
                float(np.linalg.norm(light)) == 0.0:
            raise SlungVisionError('light_direction must be three finite numbers, not all 0')
        if not 0.0 <= self.ambient < 1.0 or not 0.0 <= self.fill_fraction <= 1.0:
            raise SlungVisionError('ambient must be in [0, 1) and fill_fraction in [0, 1]')
        if not (math.isfinite(self.sling_width_m) and self.sling_width_m >= 0.0):
            raise SlungVisionError(f'sling_width_m={self.sling_width_m!r} must be >= 0')
        if int(self.supersample) != self.supersample or not 1 <= self.supersample <= 8:
            raise SlungVisionError(f'supersample={self.supersample!r} must be 1 to 8')
        if self.layout is not None:
            box = (self.box_length_m, self.box_width_m, self.box_height_m)
            other = (self.layout.box_length_m, self.layout.box_width_m,
                     self.layout.box_height_m)
            if not np.allclose(box, other, rtol=0.0, atol=1e-6):
                raise SlungVisionError(f'marker layout box {other} m differs from the '
                                       f'rendered box {box} m')

    @property
    def half_size_m(self) -> np.ndarray:
        """Half the box's (length, width, height) [m], shape (3,)."""
        return 0.5 * np.array([self.box_length_m, self.box_width_m, self.box_height_m])

    @classmethod
    def conex(cls, view: TunnelView, width_px: int = 640, height_px: int = 480,
              fov_deg: float = 60.0, distance_m: float = 1.0,
              layout: MarkerLayout | None = None, **options: object) -> BodyScene:
        """The 1/11 CONEX box seen from ``view`` by an ideal camera of ``fov_deg``
        (horizontal) at ``distance_m`` from the box's rest centre, looking at it.
        ``options`` are further fields (``supersample``, ``sling_width_m``, ...)."""
        intrinsics = CameraIntrinsics.ideal(width_px, height_px, fov_deg)
        pose = view_pose(view, distance_m, (0.0, 0.0, -CONEX_CENTRE_DISTANCE_M))
        return cls(intrinsics, pose, layout=layout, **options)  # type: ignore[arg-type]


class HitBuffers(NamedTuple):
    """Per-ray results of one frame's ray cast over a pixel rectangle."""

    grey: np.ndarray
    box_hit: np.ndarray


def subpixel_offsets(supersample: int) -> np.ndarray:
    """Sample offsets in a pixel, shape (s * s, 2) (du, dv) in (-1/2, 1/2): an n-rooks
    (rotated-grid) pattern, so each of the s * s samples has its own column and row and
    an edge along u or v is resolved to 1 / s**2 px, not 1 / s."""
    s = supersample
    i, j = np.meshgrid(np.arange(s), np.arange(s), indexing='ij')
    du = ((i * s + j).ravel() + 0.5) / (s * s) - 0.5
    dv = ((j * s + (s - 1 - i)).ravel() + 0.5) / (s * s) - 0.5
    return np.column_stack([du, dv])


def _pixel_rays(intrinsics: CameraIntrinsics, supersample: int) -> np.ndarray:
    """Unit ray directions in the camera frame for every sub-pixel sample, shape
    (h, w, s * s, 3); NaN where the lens model cannot be inverted."""
    offsets = subpixel_offsets(supersample)
    vv, uu = np.mgrid[0:intrinsics.height_px, 0:intrinsics.width_px].astype(float)
    pixels = np.stack([uu[:, :, None] + offsets[None, None, :, 0],
                       vv[:, :, None] + offsets[None, None, :, 1]], axis=-1).reshape(-1, 1, 2)
    k = intrinsics.camera_matrix
    dist = intrinsics.distortion_vector
    if np.any(dist != 0.0):
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        normal = cv2.undistortPoints(pixels, k, dist, R=None, P=None,
                                     criteria=criteria).reshape(-1, 2)
        back, _ = cv2.projectPoints(np.column_stack([normal, np.ones(len(normal))]),
                                    np.zeros(3), np.zeros(3), k, dist)
        error = np.linalg.norm(back.reshape(-1, 2) - pixels.reshape(-1, 2), axis=1)
        normal[~(error < _UNDISTORT_TOLERANCE_PX)] = np.nan
    else:
        flat = pixels.reshape(-1, 2)
        normal = np.column_stack([(flat[:, 0] - k[0, 2]) / k[0, 0],
                                  (flat[:, 1] - k[1, 2]) / k[1, 1]])
    rays: np.ndarray = np.column_stack([normal, np.ones(len(normal))]).astype(float)
    rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    return rays.reshape(intrinsics.height_px, intrinsics.width_px, len(offsets), 3)


def _marker_bits(layout: MarkerLayout, marker_id: int) -> np.ndarray:
    """The marker's cells including its black border, (n + 2, n + 2), 1 = white."""
    dictionary = layout.aruco_dictionary()
    cells = int(dictionary.markerSize) + 2
    image = cv2.aruco.generateImageMarker(dictionary, marker_id, cells, borderBits=1)
    return (np.asarray(image) > 127).astype(float)


class BodyRenderer:
    """Ray-casts a :class:`BodyScene`: ``render(pose)`` gives one BGR uint8 frame."""

    def __init__(self, scene: BodyScene) -> None:
        self.scene = scene
        camera_rays = _pixel_rays(scene.intrinsics, scene.supersample)
        #: Sub-pixel ray directions in the tunnel frame, (h, w, s * s, 3).
        self._rays = camera_rays @ scene.camera_pose.rotation
        self._origin = scene.camera_pose.position_m
        light = np.asarray(scene.light_direction, dtype=float)
        self._light = light / np.linalg.norm(light)
        half = scene.half_size_m
        self._half = half
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                            for sz in (-1, 1)], dtype=float) * half
        steps = np.linspace(0.0, 1.0, 17)
        edges = [corners[a] + steps[:, None] * (corners[b] - corners[a])
                 for a in range(8) for b in range(a + 1, 8)
                 if np.count_nonzero(corners[a] != corners[b]) == 1]
        self._outline_body = np.vstack(edges)
        self._markers = []
        if scene.layout is not None:
            for marker in scene.layout.markers:
                _, right, up = (np.asarray(a, dtype=float) for a in FACE_AXES[marker.face])
                bits = _marker_bits(scene.layout, marker.marker_id)
                self._markers.append((FACE_NAMES.index(marker.face), right, up,
                                      np.asarray(marker.offset_m, dtype=float),
                                      0.5 * marker.size_m, bits))

    # -- geometry -------------------------------------------------------------------
    def box_rotation_centre(self, pose: BoxPose) -> tuple[np.ndarray, np.ndarray]:
        """(R body->tunnel, box centre in the tunnel frame [m])."""
        return box_rotation(pose), box_centre_m(pose, self.scene.centre_distance_m)

    def box_centre_px(self, pose: BoxPose, camera_pose: CameraPose | None = None
                      ) -> tuple[float, float]:
        """The image position [px] of the box centre (through the distortion), seen by
        the scene's camera or ``camera_pose``."""
        _, centre = self.box_rotation_centre(pose)
        uv = project_points(centre[None, :], self.scene.intrinsics,
                            camera_pose or self.scene.camera_pose)
        return float(uv[0, 0]), float(uv[0, 1])

    def face_grey(self, normal_tunnel: np.ndarray) -> np.ndarray:
        """Lit fraction [0, 1] of faces with outward normals (n, 3) in the tunnel frame."""
        scene = self.scene
        cosine = np.asarray(normal_tunnel) @ self._light
        key = np.clip(cosine, 0.0, None)
        fill = scene.fill_fraction * np.clip(-cosine, 0.0, None)
        return np.asarray(scene.ambient + (1.0 - scene.ambient) * (key + fill), dtype=float)

    def visible_marker_ids(self, pose: BoxPose, camera_pose: CameraPose | None = None
                           ) -> tuple[int, ...]:
        """Ids of the markers facing the camera with all four corners in the image."""
        layout = self.scene.layout
        if layout is None:
            return ()
        rotation, centre = self.box_rotation_centre(pose)
        intr = self.scene.intrinsics
        camera = camera_pose or self.scene.camera_pose
        seen = []
        for marker in layout.markers:
            corners = layout.corners_body_m(marker) @ rotation.T + centre
            normal = rotation @ layout.face_normal_body(marker.face)
            if float(normal @ (self._origin - corners.mean(axis=0))) <= 0.0:
                continue
            uv = project_points(corners, intr, camera)
            if np.all(np.isfinite(uv)) and np.all(uv >= -0.5) and \
                    np.all(uv[:, 0] <= intr.width_px - 0.5) and \
                    np.all(uv[:, 1] <= intr.height_px - 0.5):
                seen.append(marker.marker_id)
        return tuple(seen)

    def _mark_rectangle(self, mask: np.ndarray, uv: np.ndarray, margin_px: float) -> None:
        """Set ``mask`` over the pixels within ``margin_px`` of points ``uv`` (n, 2)'s
        bounding rectangle (all of it if a point is behind the camera)."""
        height, width = mask.shape
        if not np.all(np.isfinite(uv)):
            mask[:, :] = True
            return
        u0 = max(0, math.floor(float(uv[:, 0].min()) - margin_px))
        v0 = max(0, math.floor(float(uv[:, 1].min()) - margin_px))
        u1 = min(width, math.ceil(float(uv[:, 0].max()) + margin_px) + 1)
        v1 = min(height, math.ceil(float(uv[:, 1].max()) + margin_px) + 1)
        if u0 < u1 and v0 < v1:
            mask[v0:v1, u0:u1] = True

    def _pixel_mask(self, rotation: np.ndarray, centre: np.ndarray, camera: CameraPose
                    ) -> np.ndarray:
        """(h, w) bool: the pixels the box or the sling can touch (the box's projected
        bounding rectangle and those of short pieces of the sling)."""
        intr = self.scene.intrinsics
        mask = np.zeros((intr.height_px, intr.width_px), dtype=bool)
        outline = project_points(self._outline_body @ rotation.T + centre, intr, camera)
        self._mark_rectangle(mask, outline, 2.0)
        if self.scene.sling_width_m > 0.0:
            top = rotation @ np.array([0.0, 0.0, self._half[2]]) + centre
            steps = np.linspace(0.0, 1.0, 65)[:, None]
            along = project_points(steps * top[None, :], intr, camera)
            depth = camera.to_camera(steps * top[None, :])[:, 2]
            for k in range(0, 64, 4):
                piece = slice(k, k + 5)
                reach = 0.5 * self.scene.sling_width_m * float(intr.fx_px) / max(
                    float(depth[piece].min()), 1e-6)
                self._mark_rectangle(mask, along[piece], 2.0 + reach)
        return mask

    # -- ray casting ----------------------------------------------------------------
    def _cast(self, rays: np.ndarray, rotation: np.ndarray, centre: np.ndarray
              ) -> HitBuffers:
        """Grey [0, 255] and box-hit mask of tunnel-frame rays (n, 3).

        The box is convex, so a ray meets at most one of the faces that look toward the
        camera, and it meets the box there iff it crosses that face's plane inside the
        face: each front face is one plane intersection and a bounds test.
        """
        scene = self.scene
        grey = np.full(len(rays), float(scene.background_grey))
        hit = np.zeros(len(rays), dtype=bool)
        t_box = np.full(len(rays), np.inf)
        origin_body = rotation.T @ (self._origin - centre)
        direction = rays @ rotation
        half = self._half
        for axis in range(3):
            if abs(origin_body[axis]) <= half[axis]:
                continue
            sign = 1.0 if origin_body[axis] > 0.0 else -1.0
            others = [k for k in range(3) if k != axis]
            with np.errstate(divide='ignore', invalid='ignore'):
                t = (sign * half[axis] - origin_body[axis]) / direction[:, axis]
            first = origin_body[others[0]] + t * direction[:, others[0]]
            second = origin_body[others[1]] + t * direction[:, others[1]]
            inside = (t > 0.0) & (np.abs(first) <= half[others[0]]) & \
                (np.abs(second) <= half[others[1]])
            if not np.any(inside):
                continue
            idx = np.nonzero(inside)[0]
            normal_body = np.zeros(3)
            normal_body[axis] = sign
            shade = float(self.face_grey((rotation @ normal_body)[None, :])[0])
            face = 2 * axis + (0 if sign > 0.0 else 1)
            point = np.empty((len(idx), 3))
            point[:, axis] = sign * half[axis]
            point[:, others[0]] = first[idx]
            point[:, others[1]] = second[idx]
            grey[idx] = 255.0 * shade * self._albedo(face, point)
            hit[idx] = True
            t_box[idx] = t[idx]
        if scene.sling_width_m > 0.0:
            self._sling(grey, rays, rotation, centre, t_box)
        return HitBuffers(grey, hit)

    def _albedo(self, face: int, point: np.ndarray) -> np.ndarray:
        """Albedo at body points (n, 3) on ``face``: paint, markers' quiet zones, bits."""
        albedo = np.full(len(point), PAINT_ALBEDO)
        for face_index, right, up, offset, half, bits in self._markers:
            if face_index != face:
                continue
            r = point @ right - offset[0]
            q = point @ up - offset[1]
            cells = bits.shape[0]
            cell = 2.0 * half / cells
            quiet = half + cell
            albedo[(np.abs(r) <= quiet) & (np.abs(q) <= quiet)] = WHITE_ALBEDO
            inside = (np.abs(r) < half) & (np.abs(q) < half)
            col = np.clip(((r[inside] + half) / cell).astype(int), 0, cells - 1)
            row = np.clip(((half - q[inside]) / cell).astype(int), 0, cells - 1)
            albedo[inside] = np.where(bits[row, col] > 0.5, WHITE_ALBEDO, BLACK_ALBEDO)
        return albedo

    def _sling(self, grey: np.ndarray, rays: np.ndarray, rotation: np.ndarray,
               centre: np.ndarray, t_box: np.ndarray) -> None:
        """Draw the sling (segment pivot -> box top, radius w/2) where it is nearer."""
        top = rotation @ np.array([0.0, 0.0, self._half[2]]) + centre
        start = np.zeros(3)
        axis = top - start
        length_sq = float(axis @ axis)
        w0 = self._origin - start
        b = rays @ axis
        d = rays @ w0
        e = float(axis @ w0)
        denom = np.maximum(length_sq - b * b, 1e-18)
        s = np.clip((e - b * d) / denom, 0.0, 1.0)
        s = np.where(length_sq - b * b > 1e-12 * length_sq, s, 0.5)
        t = np.maximum(b * s - d, 0.0)
        s = np.clip((t * b + e) / length_sq, 0.0, 1.0)
        closest = w0[None, :] + t[:, None] * rays - s[:, None] * axis[None, :]
        distance = np.linalg.norm(closest, axis=1)
        on = (distance <= 0.5 * self.scene.sling_width_m) & (t > 0.0) & (t < t_box)
        grey[on] = SLING_GREY

    # -- frames ---------------------------------------------------------------------
    def render_grey(self, pose: BoxPose, camera_pose: CameraPose | None = None
                    ) -> np.ndarray:
        """One frame as float grey [0, 255], shape (h, w).

        ``camera_pose`` turns the camera (e.g. shake); its position must be the scene's.
        """
        scene = self.scene
        intr = scene.intrinsics
        frame = np.full((intr.height_px, intr.width_px), float(scene.background_grey))
        rotation, centre = self.box_rotation_centre(pose)
        camera = camera_pose or scene.camera_pose
        if not np.allclose(camera.position_m, self._origin, rtol=0.0, atol=1e-12):
            raise SlungVisionError('render camera_pose may turn the camera, not move it')
        mask = self._pixel_mask(rotation, centre, camera)
        rows, cols = np.nonzero(mask)
        if rows.size == 0:
            return frame
        samples = self._rays.shape[2]
        rays = self._rays[rows, cols].reshape(-1, 3)
        if camera_pose is not None:
            rays = rays @ (scene.camera_pose.rotation.T @ camera.rotation)
        valid = np.all(np.isfinite(rays), axis=1)
        grey = np.full(len(rays), float(scene.background_grey))
        if np.any(valid):
            grey[valid] = self._cast(rays[valid], rotation, centre).grey
        frame[rows, cols] = grey.reshape(-1, samples).mean(axis=1)
        return frame

    def render(self, pose: BoxPose, camera_pose: CameraPose | None = None) -> np.ndarray:
        """One frame, BGR uint8, shape (h, w, 3) (``camera_pose``: see render_grey)."""
        grey = np.clip(np.rint(self.render_grey(pose, camera_pose)), 0, 255).astype(np.uint8)
        return np.asarray(cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
