"""Render the slung box on its sling as a tunnel camera sees it, with exact ground truth.

Pure numpy/OpenCV/scipy; no rclpy.

Camera model
------------
The load swings in a plane normal to the camera axis (the y-z plane for a camera looking
along the tunnel axis, the x-z plane for a side view), so a pinhole camera maps that plane
to the image by one scale, ``pixels_per_metre``, and the load's silhouette is its cross
section (width x height for the axial view) rotated by the angle. With ``u`` right and
``v`` down from the pivot pixel, the box centre is drawn at

    u = pivot_u + s * k * l * sin(theta),   v = pivot_v + k * l * cos(theta),

where ``k = pixels_per_metre``, ``l`` is the pivot-to-centre distance and ``s = +1``
for a camera looking upstream (tunnel +y is image-right), ``-1`` looking downstream.

Exact sub-pixel drawing
-----------------------
Every pixel holds the fraction of its area the box (or the sling) covers: each pixel
row is cut into ``supersample`` sub-rows, each sub-row meets the convex polygon in one
interval, and that interval's overlap with each pixel column is exact. Pixel centres
are at integer coordinates: pixel ``i`` covers ``[i - 1/2, i + 1/2]``. The
ground-truth centroid written beside the video is the geometric centre of the box;
the coverage centroid of the drawn box matches it to about 0.001 px and its area to
0.01% (checked in the tests).

Effects (all off by default): sensor noise, motion blur (the frame integrates the
motion over ``exposure_fraction`` of the frame interval, centred on the frame time),
defocus blur, lighting flicker, uneven (gradient) lighting, a textured background,
static background clutter (optionally darker than the load), a distractor that crosses
the view (at the box's height or along a given row), compression (MJPG quality), and
the load leaving the frame (whenever the swing carries the box past the frame edge;
``in_view`` in the truth says so).
The scene (geometry and effects) is defined in :mod:`slung_vision.render.scene`; its names
are re-exported here.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import cast

import cv2
import numpy as np
import scipy.interpolate

from slung_vision.errors import SlungVisionError
from slung_vision.render.scene import (
    CLEAN_EFFECTS,
    RenderEffects,
    SceneGeometry,
    ShakeWalk,
    decoy_rectangles,
    occluder_polygons,
    scene_geometry_for,
)
from slung_vision.render.trace import check_trace
from slung_vision.video import open_writer

#: Columns of the ground-truth CSV, in order.
TRUTH_COLUMNS: tuple[str, ...] = (
    'frame_index', 'time_s', 'swing_angle_rad', 'centroid_u_px', 'centroid_v_px',
    'in_view', 'distractor_near', 'occluded', 'camera_shift_u_px', 'camera_shift_v_px',
    'camera_roll_rad')

@dataclass(frozen=True)
class TruthRow:
    """Ground truth of one rendered frame (one row of the truth CSV).

    The centroid is in the coordinates of the first frame (the shaking camera's walk
    starts at rest), where a stabilised tracker measures; ``occluded`` is true when an
    occluder covers part of the box or comes within 3 px of it; the camera's motion
    maps a point p of the scene to ``R(roll) (p - c) + c + shift`` in the frame, c the
    frame's centre.
    """

    frame_index: int
    time_s: float
    swing_angle_rad: float
    centroid_u_px: float
    centroid_v_px: float
    in_view: bool
    distractor_near: bool
    occluded: bool = False
    camera_shift_u_px: float = 0.0
    camera_shift_v_px: float = 0.0
    camera_roll_rad: float = 0.0


def truth_path_for(video_path: str | Path) -> Path:
    """The ground-truth CSV written beside a rendered video: ``<stem>_truth.csv``."""
    path = Path(video_path)
    return path.with_name(path.stem + '_truth.csv')


class SceneRenderer:
    """Draws frames of the scene; one instance per video (the clutter is fixed).

    Parameters
    ----------
    geometry : SceneGeometry
        Where and how big.
    effects : RenderEffects
        Imaging effects.
    """

    def __init__(self, geometry: SceneGeometry, effects: RenderEffects = CLEAN_EFFECTS) -> None:
        self.geometry = geometry
        self.effects = effects
        self._rng = np.random.default_rng(effects.seed)
        self._flicker_phase = float(self._rng.uniform(0.0, 2.0 * math.pi))
        self.background = self._make_background()
        self._draw_decoys()
        self._lighting = self._make_lighting()
        self._second = (replace(geometry, pivot_u_px=geometry.pivot_u_px
                                + effects.second_pendulum_px)
                        if effects.second_pendulum_px else None)
        self._walk = ShakeWalk(effects)
        #: The camera's (shift u, shift v, roll) of the last frame drawn [px, px, rad].
        self.camera: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def _make_lighting(self) -> np.ndarray | None:
        """Per-pixel gain of the uneven lighting and the shadow (float32, (h, w, 1)), or None."""
        strength, shadow = self.effects.light_gradient, self.effects.shadow
        if strength <= 0.0 and shadow <= 0.0:
            return None
        height, width = self.geometry.height_px, self.geometry.width_px
        v, u = np.mgrid[0:height, 0:width].astype(np.float32)
        gain = np.ones((height, width), np.float32)
        if strength > 0.0:
            direction = float(np.random.default_rng(self.effects.seed + 2)
                              .uniform(0.0, 2.0 * math.pi))
            along = (u / max(width - 1, 1) - 0.5) * math.cos(direction) \
                + (v / max(height - 1, 1) - 0.5) * math.sin(direction)
            along /= max(float(np.ptp(along)), 1e-6)
            gain *= 1.0 + strength * along
        if shadow > 0.0:
            # Right of the pivot's column, with a soft edge of a few pixels.
            inside = np.clip((u - self.geometry.pivot_u_px) / 4.0 + 0.5, 0.0, 1.0)
            gain *= 1.0 - shadow * inside
        return gain[:, :, None].astype(np.float32)

    def _draw_decoys(self) -> None:
        """Static shapes in the load's colour, off the load's arc, into the background."""
        for corners in decoy_rectangles(self.geometry, self.effects):
            self._paint(self.background, corners, self.effects.load_bgr)

    def _make_background(self) -> np.ndarray:
        """Static background, float32 BGR: the grey view plus clutter shapes."""
        geometry, effects = self.geometry, self.effects
        height, width = geometry.height_px, geometry.width_px
        background = np.full((height, width, 3), effects.background_grey, np.float32)
        if effects.texture_std > 0.0:
            noise = np.random.default_rng(effects.seed + 3).normal(0.0, 1.0, (height, width))
            fine = cv2.GaussianBlur(noise.astype(np.float32), (0, 0), 2.0)
            background += (effects.texture_std / max(float(fine.std()), 1e-6) * fine)[:, :, None]
        if effects.clutter_count == 0:
            return np.clip(background, 0.0, 255.0)
        rng = np.random.default_rng(effects.seed + 1)
        # A gentle illumination gradient and a fine texture, as on a real tunnel wall.
        gradient = np.linspace(-12.0, 12.0, width, dtype=np.float32)[None, :, None]
        texture = cv2.GaussianBlur(rng.normal(0.0, 12.0, (height, width)).astype(np.float32),
                                   (0, 0), 2.0)[:, :, None]
        background += gradient + texture
        # Clutter stays on the background's side of midway to the load (a load brighter
        # than the background gets darker clutter), unless clutter_dark.
        brighter_load = sum(effects.load_bgr) / 3.0 > effects.background_grey
        if brighter_load:
            low = 5.0
            high = max(5.0, 0.5 * (effects.background_grey + min(effects.load_bgr)) - 20.0)
        else:
            low, high = 0.5 * (effects.background_grey + max(effects.load_bgr)) + 20.0, 250.0
        if effects.clutter_dark:
            low, high = 20.0, 250.0
        for _ in range(effects.clutter_count):
            grey = float(rng.uniform(low, high))
            colour = (grey, grey, grey)
            kind = rng.integers(0, 3)
            centre = (int(rng.integers(0, width)), int(rng.integers(0, height)))
            size = int(rng.integers(4, max(5, min(width, height) // 6)))
            if kind == 0:
                cv2.rectangle(background, (centre[0] - size, centre[1] - size // 2),
                              (centre[0] + size, centre[1] + size // 2), colour, -1, cv2.LINE_AA)
            elif kind == 1:
                cv2.circle(background, centre, size // 2, colour, -1, cv2.LINE_AA)
            else:
                end = (int(rng.integers(0, width)), int(rng.integers(0, height)))
                cv2.line(background, centre, end, colour, int(rng.integers(1, 3)), cv2.LINE_AA)
        return np.clip(background, 0.0, 255.0)

    # -- coverage -----------------------------------------------------------------

    def _add_coverage(self, cover: np.ndarray, box: tuple[int, int, int, int],
                      polygon: np.ndarray, rows: int) -> None:
        """Add one polygon's coverage into ``cover`` (the patch of ``box``), over its own box."""
        own = self._pixel_box([polygon])
        if own is None:
            return
        x0, y0 = box[0], box[1]
        cover[own[1] - y0:own[3] - y0, own[0] - x0:own[2] - x0] += \
            self._coverage([polygon], own, rows)

    def _coverage(self, polygons: list[np.ndarray], box: tuple[int, int, int, int],
                  rows: int | None = None) -> np.ndarray:
        """Area coverage in [0, 1] of each pixel of an integer pixel box by convex polygons.

        Exact across each row: every one of ``rows`` (default ``supersample``) sub-rows of a
        pixel row cuts a convex polygon in one interval, whose overlap with each pixel column
        is exact; the sub-rows are averaged (the midpoint rule in v). Polygons are summed
        (they do not overlap here).
        """
        x0, y0, x1, y1 = box
        rows = self.effects.supersample if rows is None else rows
        # Sub-row centres; pixel row i covers [i - 1/2, i + 1/2].
        y = y0 - 0.5 + (np.arange((y1 - y0) * rows) + 0.5) / rows
        left_edges = np.arange(x0, x1) - 0.5
        total = np.zeros((y1 - y0, x1 - x0), np.float64)
        for polygon in polygons:
            start = polygon
            end = np.roll(polygon, -1, axis=0)
            dy = end[:, 1] - start[:, 1]
            with np.errstate(divide='ignore', invalid='ignore'):
                fraction = (y[:, None] - start[None, :, 1]) / dy[None, :]
            # Half-open [0, 1) so a vertex on a sub-row is counted once.
            crosses = (fraction >= 0.0) & (fraction < 1.0) & (dy[None, :] != 0.0)
            x = start[None, :, 0] + fraction * (end - start)[None, :, 0]
            span_left = np.where(crosses, x, np.inf).min(axis=1)
            span_right = np.where(crosses, x, -np.inf).max(axis=1)
            empty = ~np.isfinite(span_left)
            span_left[empty] = 0.0
            span_right[empty] = 0.0
            overlap = (np.minimum(span_right[:, None], left_edges[None, :] + 1.0)
                       - np.maximum(span_left[:, None], left_edges[None, :]))
            np.clip(overlap, 0.0, 1.0, out=overlap)
            total += overlap.reshape(y1 - y0, rows, x1 - x0).mean(axis=1)
        return np.minimum(total, 1.0).astype(np.float32)

    def _pixel_box(self, polygons: list[np.ndarray]) -> tuple[int, int, int, int] | None:
        points = np.vstack(polygons)
        x0 = max(0, math.floor(points[:, 0].min()) - 1)
        y0 = max(0, math.floor(points[:, 1].min()) - 1)
        x1 = min(self.geometry.width_px, math.ceil(points[:, 0].max()) + 2)
        y1 = min(self.geometry.height_px, math.ceil(points[:, 1].max()) + 2)
        if x1 <= x0 or y1 <= y0:
            return None
        return x0, y0, x1, y1

    def box_coverage(self, angle_rad: float) -> tuple[np.ndarray, tuple[int, int, int, int]] | None:
        """Coverage of the box alone at one angle, and its pixel box (x0, y0, x1, y1)."""
        corners = self.geometry.box_corners_px(angle_rad)
        box = self._pixel_box([corners])
        return None if box is None else (self._coverage([corners], box), box)

    # -- frames -------------------------------------------------------------------

    def distractor_centre_px(self, time_s: float) -> tuple[float, float] | None:
        """Where the distractor is at ``time_s``, or None when it is not in the scene."""
        effects = self.effects
        if not effects.distractor:
            return None
        progress = (time_s - effects.distractor_start_s) / effects.distractor_duration_s
        if not 0.0 <= progress <= 1.0:
            return None
        geometry = self.geometry
        radius = 0.5 * effects.distractor_size_px
        u = -radius + progress * (geometry.width_px + 2.0 * radius)
        if not math.isnan(effects.distractor_row_fraction):
            return u, effects.distractor_row_fraction * (geometry.height_px - 1)
        # It crosses at the height of the box hanging at rest, on a slight slope.
        _, v_rest = geometry.centre_px(0.0)
        return u, v_rest + 0.15 * geometry.height_px * (progress - 0.5)

    def _distractor_polygon(self, time_s: float) -> np.ndarray | None:
        centre = self.distractor_centre_px(time_s)
        if centre is None:
            return None
        radius = 0.5 * self.effects.distractor_size_px
        angles = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
        # An ellipse, taller than wide, like a hand seen edge-on.
        return np.column_stack([centre[0] + 0.7 * radius * np.cos(angles),
                                centre[1] + 1.2 * radius * np.sin(angles)])

    def render(self, angle_at: Callable[[np.ndarray], np.ndarray], time_s: float,
               frame_interval_s: float) -> np.ndarray:
        """Draw one frame.

        Parameters
        ----------
        angle_at : callable
            ``angle_at(t) -> theta`` [rad] for t in seconds (a vectorised interpolant).
        time_s : float
            Frame time (the middle of the exposure) [s].
        frame_interval_s : float
            1 / fps [s], for the exposure.

        Returns
        -------
        numpy.ndarray
            BGR uint8 frame, shape (height, width, 3).
        """
        effects = self.effects
        frame = self.background.copy()
        substeps = effects.blur_substeps if effects.exposure_fraction > 0.0 else 1
        offsets = (np.arange(substeps) + 0.5) / substeps - 0.5
        times = time_s + offsets * effects.exposure_fraction * frame_interval_s
        self._draw_pendulum(frame, self.geometry, np.asarray(angle_at(times), dtype=float))
        if self._second is not None:
            self._draw_pendulum(frame, self._second, self._second_angle_rad(times))
        hand = self._distractor_polygon(time_s)
        if hand is not None:
            self._paint(frame, hand, (30.0, 35.0, 45.0))
        for person, colour in self._occluder_polygons(time_s):
            self._paint(frame, person, colour)
        if self._lighting is not None:
            frame *= self._lighting
        if effects.shake_px > 0.0 or effects.shake_rotation_deg > 0.0:
            frame = self._shake(frame)
        if effects.focus_blur_px > 0.0:
            frame = cv2.GaussianBlur(frame, (0, 0), effects.focus_blur_px)
        if effects.flicker_amplitude > 0.0:
            gain = 1.0 + effects.flicker_amplitude * math.sin(
                2.0 * math.pi * effects.flicker_hz * time_s + self._flicker_phase)
            frame *= np.float32(gain)
        if effects.noise_std > 0.0:
            frame += self._rng.normal(0.0, effects.noise_std, frame.shape).astype(np.float32)
        return np.clip(frame + 0.5, 0.0, 255.0).astype(np.uint8)

    def _draw_pendulum(self, frame: np.ndarray, geometry: SceneGeometry,
                       angles: np.ndarray) -> None:
        """Draw a box on its sling at each angle of the exposure, averaged (motion blur)."""
        effects = self.effects
        clear = effects.see_through_top
        shapes = []
        for angle in angles:
            sling = (geometry.sling_quad_px(float(angle)) if geometry.sling_width_px > 0
                     else None)
            shapes.append((geometry.box_corners_px(float(angle)),
                           geometry.box_halves_px(float(angle)), sling))
        everything = [corners for corners, _, _ in shapes] + [q for *_, q in shapes
                                                              if q is not None]
        box = self._pixel_box(everything)
        if box is None:
            return
        x0, y0, x1, y1 = box
        box_cover = np.zeros((y1 - y0, x1 - x0), np.float32)
        top_cover = np.zeros_like(box_cover)
        sling_cover = np.zeros_like(box_cover)
        for corners, (top, bottom), quad in shapes:
            if clear > 0.0:
                # The halves drawn apart: the top one lets the background through.
                self._add_coverage(top_cover, box, top, effects.supersample)
                self._add_coverage(box_cover, box, bottom, effects.supersample)
            else:
                self._add_coverage(box_cover, box, corners, effects.supersample)
            if quad is not None:
                # The sling is removed by the tracker; a coarser sampling will do.
                self._add_coverage(sling_cover, box, quad, max(2, effects.supersample // 4))
        box_cover /= len(shapes)
        top_cover /= len(shapes)
        sling_cover /= len(shapes)
        sling_cover *= 1.0 - box_cover - top_cover   # the sling ends under the box's top face
        opaque = box_cover + (1.0 - clear) * top_cover
        patch = frame[y0:y1, x0:x1]
        rest = (1.0 - opaque - sling_cover)[:, :, None]
        patch[:] = (patch * rest + opaque[:, :, None] * np.asarray(effects.load_bgr, np.float32)
                    + sling_cover[:, :, None] * np.asarray(effects.sling_bgr, np.float32))

    def _paint(self, frame: np.ndarray, polygon: np.ndarray,
               colour: tuple[float, float, float]) -> None:
        """Paint an opaque convex polygon over the frame, with its exact coverage."""
        box = self._pixel_box([polygon])
        if box is None:
            return
        x0, y0, x1, y1 = box
        cover = self._coverage([polygon], box, max(2, self.effects.supersample // 4))[:, :, None]
        patch = frame[y0:y1, x0:x1]
        patch[:] = patch * (1.0 - cover) + cover * np.asarray(colour, np.float32)

    def _second_angle_rad(self, times: np.ndarray) -> np.ndarray:
        effects = self.effects
        return math.radians(effects.second_amplitude_deg) * np.sin(
            2.0 * math.pi * effects.second_frequency_hz * times)

    def _occluder_polygons(self, time_s: float
                           ) -> list[tuple[np.ndarray, tuple[float, float, float]]]:
        return occluder_polygons(self.geometry, self.effects, time_s)

    def _shake(self, frame: np.ndarray) -> np.ndarray:
        """The frame as the shaking camera sees it (the walk advances one frame)."""
        geometry = self.geometry
        self.camera = self._walk.step()
        return cv2.warpAffine(frame, self._walk.matrix(geometry), (geometry.width_px,
                                                                   geometry.height_px),
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)

    def _occluded(self, angle_rad: float, time_s: float) -> bool:
        """Whether an occluder covers part of the box at ``angle_rad``, or comes within
        3 px of it (as ``distractor_near``: a tracker may rightly not measure a load
        that something touches)."""
        people = self._occluder_polygons(time_s)
        if not people:
            return False
        corners = self.geometry.box_corners_px(angle_rad)
        box = self._pixel_box([corners])
        if box is None:
            return False
        gap = 3
        x0, y0, x1, y1 = box
        grown = (max(0, x0 - gap), max(0, y0 - gap), min(self.geometry.width_px, x1 + gap),
                 min(self.geometry.height_px, y1 + gap))
        near = cv2.dilate((self._coverage([corners], grown, 4) > 0.0).astype(np.uint8),
                          np.ones((2 * gap + 1, 2 * gap + 1), np.uint8))
        return any(float(np.sum(near * self._coverage([person], grown, 4))) > 0.01
                   for person, _ in people)

    def truth(self, frame_index: int, time_s: float, angle_rad: float) -> TruthRow:
        """Ground truth of a frame drawn at ``time_s`` with the box at ``angle_rad``."""
        geometry = self.geometry
        u, v = geometry.centre_px(angle_rad)
        near = False
        hand = self._distractor_polygon(time_s)
        if hand is not None:
            corners = geometry.box_corners_px(angle_rad)
            gap = 3.0 * max(1, self.effects.blur_substeps if self.effects.exposure_fraction else 1)
            near = bool(hand[:, 0].min() - gap < corners[:, 0].max()
                        and corners[:, 0].min() < hand[:, 0].max() + gap
                        and hand[:, 1].min() - gap < corners[:, 1].max()
                        and corners[:, 1].min() < hand[:, 1].max() + gap)
        return TruthRow(frame_index, float(time_s), float(angle_rad), float(u), float(v),
                        geometry.in_view(angle_rad), near, self._occluded(angle_rad, time_s),
                        *self.camera)


def frame_times_s(time_s: np.ndarray, fps: float) -> np.ndarray:
    """Frame times k / fps from the trace's start to its end [s], shape (n_frames,)."""
    if not (math.isfinite(fps) and 0.0 < fps <= 10000.0):
        raise SlungVisionError(f'fps={fps!r} must be finite and in (0, 10000]')
    count = math.floor((time_s[-1] - time_s[0]) * fps + 1e-9) + 1
    return cast(np.ndarray, time_s[0] + np.arange(count) / fps)


def render_frames(time_s: np.ndarray, angle_rad: np.ndarray, geometry: SceneGeometry,
                  effects: RenderEffects, fps: float) -> Iterator[tuple[np.ndarray, TruthRow]]:
    """Render a swing-angle trace frame by frame.

    Parameters
    ----------
    time_s : numpy.ndarray
        Trace times, shape (n,), strictly increasing [s].
    angle_rad : numpy.ndarray
        Swing angle at those times, shape (n,) [rad].
    geometry : SceneGeometry
        The scene.
    effects : RenderEffects
        Imaging effects.
    fps : float
        Frame rate [1/s]; frame k is at ``time_s[0] + k / fps``, relative times in the video
        start at 0.

    Yields
    ------
    tuple
        (BGR uint8 frame, TruthRow) per frame; the truth's time is relative to the
        first frame, as the video's own frame times are.
    """
    time_s, angle_rad = check_trace(time_s, angle_rad)
    times = frame_times_s(time_s, fps)
    # A cubic spline of the trace gives the angle inside the exposure between samples.
    spline = scipy.interpolate.CubicSpline(time_s, angle_rad)

    def angle_at(t: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, spline(np.clip(t, time_s[0], time_s[-1])))

    renderer = SceneRenderer(geometry, effects)
    for index, t in enumerate(times):
        frame = renderer.render(angle_at, float(t), 1.0 / fps)
        yield frame, renderer.truth(index, float(t - times[0]), float(angle_at(np.array([t]))[0]))


def write_truth_csv(path: str | Path, rows: list[TruthRow]) -> None:
    """Write the ground truth, one row per frame, columns :data:`TRUTH_COLUMNS`."""
    with Path(path).open('w', newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(TRUTH_COLUMNS)
        for row in rows:
            writer.writerow([row.frame_index, repr(row.time_s), repr(row.swing_angle_rad),
                             repr(row.centroid_u_px), repr(row.centroid_v_px),
                             int(row.in_view), int(row.distractor_near), int(row.occluded),
                             repr(row.camera_shift_u_px), repr(row.camera_shift_v_px),
                             repr(row.camera_roll_rad)])


def read_truth_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a truth CSV into arrays by column (ints for the index and flags)."""
    truth_path = Path(path)
    if not truth_path.is_file():
        raise SlungVisionError(f'truth file {str(truth_path)!r} does not exist')
    with truth_path.open(newline='') as stream:
        rows = list(csv.DictReader(stream))
    if not rows:
        raise SlungVisionError(f'truth file {str(truth_path)!r} has no rows')
    # A truth file from before issue 24 has no occlusion or camera columns: none
    # occluded, a fixed camera.
    defaults = {'occluded': '0', 'camera_shift_u_px': '0.0', 'camera_shift_v_px': '0.0',
                'camera_roll_rad': '0.0'}
    out: dict[str, np.ndarray] = {}
    for column in TRUTH_COLUMNS:
        kind = int if column in ('frame_index', 'in_view', 'distractor_near', 'occluded') \
            else float
        if column not in rows[0] and column not in defaults:
            raise SlungVisionError(f'truth file {str(truth_path)!r} has no column {column!r}')
        out[column] = np.array([kind(row.get(column, defaults.get(column, ''))) for row in rows])
    return out


def render_video(video_path: str | Path, time_s: np.ndarray, angle_rad: np.ndarray,
                 geometry: SceneGeometry, effects: RenderEffects = CLEAN_EFFECTS,
                 fps: float = 30.0, quality: int = 95) -> Path:
    """Render a trace to a video file and write its ground truth beside it.

    Parameters
    ----------
    video_path : str or Path
        Output .mkv (FFV1, lossless), .avi (MJPG at ``quality``) or .mp4 (mp4v).
    time_s, angle_rad : numpy.ndarray
        The swing-angle trace, shape (n,) each [s], [rad].
    geometry, effects : SceneGeometry, RenderEffects
        The scene and the imaging effects.
    fps : float
        Frame rate [1/s].
    quality : int
        MJPG quality 1..100.

    Returns
    -------
    Path
        The truth CSV (see :func:`truth_path_for`).
    """
    writer = open_writer(video_path, fps, geometry.width_px, geometry.height_px, quality)
    rows: list[TruthRow] = []
    try:
        for frame, truth in render_frames(time_s, angle_rad, geometry, effects, fps):
            writer.write(frame)
            rows.append(truth)
    finally:
        writer.release()
    truth_path = truth_path_for(video_path)
    write_truth_csv(truth_path, rows)
    return truth_path



__all__ = ['CLEAN_EFFECTS', 'TRUTH_COLUMNS', 'RenderEffects', 'SceneGeometry', 'SceneRenderer',
           'TruthRow', 'frame_times_s', 'read_truth_csv',
           'render_frames', 'render_video', 'scene_geometry_for', 'truth_path_for',
           'write_truth_csv']
