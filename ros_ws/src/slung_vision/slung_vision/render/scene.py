"""The scene the renderer draws: where the load hangs and how big (SceneGeometry, with
the framing rule scene_geometry_for), the imaging effects (RenderEffects), and where
the moving parts of a look are at each frame (the people walking by, the hand-held
camera's walk).

Pure numpy; no rclpy. :mod:`slung_vision.render.planar` draws frames of it; the camera model
is in its module docstring.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np

from slung_vision.errors import SlungVisionError


@dataclass(frozen=True)
class SceneGeometry:
    """Where the load is drawn and how big.

    Attributes
    ----------
    width_px, height_px : int
        Frame size [px].
    pivot_u_px, pivot_v_px : float
        The sling pivot in the image [px] (may lie outside the frame).
    pixels_per_metre : float
        Image scale in the plane of the swing [px/m].
    centre_distance_m : float
        Pivot to box centre, l [m].
    box_width_m, box_height_m : float
        Size of the silhouette: across the swing plane's horizontal axis and vertically [m].
    sling_width_px : float
        Drawn width of the sling line [px]; 0 draws no sling.
    image_sign : int
        +1 when the positive angle is image-right (camera looking upstream), -1 otherwise.
    """

    width_px: int = 320
    height_px: int = 240
    pivot_u_px: float = 160.0
    pivot_v_px: float = 16.0
    pixels_per_metre: float = 300.0
    centre_distance_m: float = 0.5
    box_width_m: float = 0.12
    box_height_m: float = 0.08
    sling_width_px: float = 1.5
    image_sign: int = 1

    def __post_init__(self) -> None:
        for name in ('width_px', 'height_px'):
            value = getattr(self, name)
            if int(value) != value or not 16 <= value <= 8192:
                raise SlungVisionError(f'{name}={value!r} must be an integer in [16, 8192]')
        for name in ('pivot_u_px', 'pivot_v_px'):
            if not math.isfinite(getattr(self, name)):
                raise SlungVisionError(f'{name}={getattr(self, name)!r} must be finite')
        for name in ('pixels_per_metre', 'centre_distance_m', 'box_width_m', 'box_height_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'{name}={value!r} must be finite and > 0')
        if not (math.isfinite(self.sling_width_px) and self.sling_width_px >= 0.0):
            raise SlungVisionError(f'sling_width_px={self.sling_width_px!r} must be >= 0')
        if self.centre_distance_m <= 0.5 * self.box_height_m:
            raise SlungVisionError(
                f'centre_distance_m={self.centre_distance_m!r} must exceed half the box height '
                f'({0.5 * self.box_height_m} m): the pivot would be inside the box')
        if self.image_sign not in (1, -1):
            raise SlungVisionError(f'image_sign={self.image_sign!r} must be +1 or -1')

    @property
    def box_size_px(self) -> tuple[float, float]:
        """Box width and height in the image [px]."""
        return self.box_width_m * self.pixels_per_metre, self.box_height_m * self.pixels_per_metre

    @overload
    def centre_px(self, angle_rad: float) -> tuple[float, float]: ...

    @overload
    def centre_px(self, angle_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def centre_px(self, angle_rad: float | np.ndarray
                  ) -> tuple[float, float] | tuple[np.ndarray, np.ndarray]:
        """Box centre (u, v) in the image for angle(s) theta [px]; works on arrays."""
        radius = self.centre_distance_m * self.pixels_per_metre
        return (self.pivot_u_px + self.image_sign * radius * np.sin(angle_rad),
                self.pivot_v_px + radius * np.cos(angle_rad))

    def box_corners_px(self, angle_rad: float) -> np.ndarray:
        """The four corners of the box silhouette, shape (4, 2), (u, v) [px]."""
        half_w, half_h = 0.5 * self.box_width_m, 0.5 * self.box_height_m
        local = np.array([[-half_w, -half_h], [half_w, -half_h],
                          [half_w, half_h], [-half_w, half_h]])
        return self._to_image(local, angle_rad)

    def box_halves_px(self, angle_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """The top and the bottom half of the box silhouette, shape (4, 2) each [px]."""
        half_w, half_h = 0.5 * self.box_width_m, 0.5 * self.box_height_m
        top = np.array([[-half_w, -half_h], [half_w, -half_h], [half_w, 0.0], [-half_w, 0.0]])
        bottom = np.array([[-half_w, 0.0], [half_w, 0.0], [half_w, half_h], [-half_w, half_h]])
        return self._to_image(top, angle_rad), self._to_image(bottom, angle_rad)

    def sling_quad_px(self, angle_rad: float) -> np.ndarray:
        """The sling as a thin quadrilateral from the pivot to the top face, (4, 2) [px]."""
        half = 0.5 * self.sling_width_px / self.pixels_per_metre
        top = self.centre_distance_m - 0.5 * self.box_height_m
        local = np.array([[-half, -self.centre_distance_m], [half, -self.centre_distance_m],
                          [half, -self.centre_distance_m + top],
                          [-half, -self.centre_distance_m + top]])
        return self._to_image(local, angle_rad)

    def _to_image(self, local_m: np.ndarray, angle_rad: float) -> np.ndarray:
        # Local frame: x along the box width, y down from the box centre, in metres; the
        # box hangs at (0, l) below the pivot before rotating by theta about the pivot.
        sign = self.image_sign
        cos_a, sin_a = math.cos(angle_rad), math.sin(angle_rad)
        x = local_m[:, 0]
        y = local_m[:, 1] + self.centre_distance_m
        u = sign * (x * cos_a + y * sin_a)
        v = -x * sin_a + y * cos_a
        return np.column_stack([self.pivot_u_px + self.pixels_per_metre * u,
                                self.pivot_v_px + self.pixels_per_metre * v])

    def in_view(self, angle_rad: float) -> bool:
        """True when the whole box lies inside the frame."""
        corners = self.box_corners_px(angle_rad)
        return bool(np.all(corners[:, 0] >= -0.5)
                    and np.all(corners[:, 0] <= self.width_px - 0.5)
                    and np.all(corners[:, 1] >= -0.5)
                    and np.all(corners[:, 1] <= self.height_px - 0.5))


@dataclass(frozen=True)
class RenderEffects:
    """Imaging effects; the defaults give a clean video.

    Attributes
    ----------
    background_grey : float
        Grey level of the empty view [0..255].
    load_bgr : tuple of float
        Colour of the box (B, G, R).
    sling_bgr : tuple of float
        Colour of the sling.
    noise_std : float
        Standard deviation of the Gaussian sensor noise [grey levels].
    exposure_fraction : float
        Shutter-open part of the frame interval for motion blur, in [0, 1]; 0 = no blur.
    blur_substeps : int
        Sub-frames averaged over the exposure (>= 1).
    flicker_amplitude : float
        Relative amplitude of the lighting flicker, in [0, 0.5].
    flicker_hz : float
        Flicker frequency (mains lighting flickers at twice the mains frequency) [Hz].
    clutter_count : int
        Number of static shapes in the background.
    distractor : bool
        A dark blob (a hand, a tool) crosses the view once.
    distractor_start_s, distractor_duration_s : float
        When it enters (from the left) and how long it takes to cross [s].
    distractor_size_px : float
        Its diameter [px].
    texture_std : float
        A fine static texture on the background (Gaussian noise blurred over 2 px) of
        this standard deviation [grey levels].
    light_gradient : float
        Uneven lighting: the whole scene's brightness changes by this fraction across
        the frame, in a direction set by the seed, in [0, 0.9] [-].
    focus_blur_px : float
        Defocus: a Gaussian blur of the whole frame of this standard deviation [px].
    clutter_dark : bool
        Clutter greys anywhere in 20..250, so some shapes are darker than the load
        (default: on the background's side of midway between background and load).
    distractor_row_fraction : float
        Row the distractor crosses at, as a fraction of the height (0 top, 1 bottom),
        level; NaN (default) crosses at the hanging box's height on a slight slope.
    supersample : int
        Sub-rows per pixel row of the sub-pixel drawing (>= 1); coverage is exact along
        each sub-row.
    shake_px : float
        Hand-held shake: the camera's offset is a random walk (mean-reverting, starting
        at 0) that reaches about this far and never farther [px]; 0 = a fixed camera.
    shake_rotation_deg : float
        Largest roll of the shaking camera about the frame centre [deg].
    second_pendulum_px : float
        A second pendulum of the same load hangs this far right of the first (negative:
        left) [px]; 0 = none. It swings at ``second_amplitude_deg`` and
        ``second_frequency_hz``, from a pivot at the same height.
    second_amplitude_deg, second_frequency_hz : float
        Its swing: ``A sin(2 pi f t)`` [deg], [Hz].
    decoys : int
        Static shapes in the load's colour, 0.4 to 1 load sizes, placed off the load's
        arc (a pen on a whiteboard ledge, a coloured sign).
    occluders : int
        People-sized shapes that walk across the frame in front of the load, one after
        the other, each ``occluder_duration_s`` long, from ``occluder_start_s``.
    occluder_start_s, occluder_duration_s : float
        When the first enters and how long each takes to cross [s].
    shadow : float
        A static shadow over the half of the frame right of the pivot darkens the
        scene there by this fraction (so one side of the swing is in shade), in [0, 0.8].
    see_through_top : float
        Transparency of the top half of the box (0 opaque, 0.9 nearly clear): the
        background shows through it.
    seed : int
        Seed of the noise, clutter, flicker phase, shake and decoys.
    """

    background_grey: float = 200.0
    load_bgr: tuple[float, float, float] = (40.0, 40.0, 40.0)
    sling_bgr: tuple[float, float, float] = (60.0, 60.0, 60.0)
    noise_std: float = 0.0
    exposure_fraction: float = 0.0
    blur_substeps: int = 7
    flicker_amplitude: float = 0.0
    flicker_hz: float = 100.0
    clutter_count: int = 0
    distractor: bool = False
    distractor_start_s: float = 1.0
    distractor_duration_s: float = 1.5
    distractor_size_px: float = 30.0
    texture_std: float = 0.0
    light_gradient: float = 0.0
    focus_blur_px: float = 0.0
    clutter_dark: bool = False
    distractor_row_fraction: float = math.nan
    supersample: int = 16
    shake_px: float = 0.0
    shake_rotation_deg: float = 0.0
    second_pendulum_px: float = 0.0
    second_amplitude_deg: float = 12.0
    second_frequency_hz: float = 0.55
    decoys: int = 0
    occluders: int = 0
    occluder_start_s: float = 0.5
    occluder_duration_s: float = 1.5
    shadow: float = 0.0
    see_through_top: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        checks = (('shake_px', 0.0, 100.0), ('shake_rotation_deg', 0.0, 10.0),
                  ('second_pendulum_px', -1e4, 1e4), ('second_amplitude_deg', 0.0, 80.0),
                  ('second_frequency_hz', 0.0, 100.0), ('occluder_duration_s', 1e-3, 1e6),
                  ('occluder_start_s', -1e6, 1e6), ('shadow', 0.0, 0.8),
                  ('see_through_top', 0.0, 0.9),
                  ('background_grey', 0.0, 255.0), ('noise_std', 0.0, 100.0),
                  ('exposure_fraction', 0.0, 1.0), ('flicker_amplitude', 0.0, 0.5),
                  ('flicker_hz', 0.0, 1e4), ('distractor_duration_s', 1e-3, 1e6),
                  ('distractor_size_px', 1.0, 1e4), ('texture_std', 0.0, 100.0),
                  ('light_gradient', 0.0, 0.9), ('focus_blur_px', 0.0, 50.0))
        for name, low, high in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise SlungVisionError(f'{name}={value!r} must be finite and in [{low}, {high}]')
        for name, low, high in (('blur_substeps', 1, 64), ('clutter_count', 0, 1000),
                                ('supersample', 1, 64), ('decoys', 0, 100),
                                ('occluders', 0, 100)):
            value = getattr(self, name)
            if int(value) != value or not low <= value <= high:
                raise SlungVisionError(f'{name}={value!r} must be an integer in [{low}, {high}]')
        for name in ('load_bgr', 'sling_bgr'):
            colour = getattr(self, name)
            if len(colour) != 3 or not all(math.isfinite(c) and 0 <= c <= 255 for c in colour):
                raise SlungVisionError(f'{name}={colour!r} must be 3 values in [0, 255]')
        row = self.distractor_row_fraction
        if not (math.isnan(row) or 0.0 <= row <= 1.0):
            raise SlungVisionError(f'distractor_row_fraction={row!r} must be in [0, 1] (or NaN)')
        if not math.isfinite(self.distractor_start_s):
            raise SlungVisionError(f'distractor_start_s={self.distractor_start_s!r} must be finite')


CLEAN_EFFECTS = RenderEffects()
"""The default effects: a clean video (frozen, so safe as a shared default)."""

#: Clothes of the people-sized occluders (B, G, R).
OCCLUDER_BGR: tuple[tuple[float, float, float], ...] = (
    (70.0, 60.0, 50.0), (120.0, 110.0, 140.0), (50.0, 70.0, 100.0), (150.0, 150.0, 150.0))


def occluder_polygons(geometry: SceneGeometry, effects: RenderEffects, time_s: float
                      ) -> list[tuple[np.ndarray, tuple[float, float, float]]]:
    """The people in view at ``time_s`` and their colours: tall ellipses (a fifth of the
    frame wide, as tall as it) walking across, alternately left to right and right to
    left, one after the other."""
    width, height = geometry.width_px, geometry.height_px
    half_w, half_h = 0.09 * width, 0.5 * height
    angles = np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
    out = []
    for person in range(effects.occluders):
        progress = (time_s - effects.occluder_start_s
                    - person * effects.occluder_duration_s) / effects.occluder_duration_s
        if not 0.0 <= progress <= 1.0:
            continue
        if person % 2:
            progress = 1.0 - progress
        u = -half_w + progress * (width + 2.0 * half_w)
        polygon = np.column_stack([u + half_w * np.cos(angles),
                                   0.6 * height + half_h * np.sin(angles)])
        out.append((polygon, OCCLUDER_BGR[person % len(OCCLUDER_BGR)]))
    return out


def decoy_rectangles(geometry: SceneGeometry, effects: RenderEffects) -> list[np.ndarray]:
    """The static decoys: ``effects.decoys`` axis-aligned rectangles, 0.4 to 1 box
    widths wide (aspect 0.3 to 1), placed at random (seeded) clear of every load's arc
    (its sling may cross them), corners (4, 2) each [px]."""
    rng = np.random.default_rng(effects.seed + 6)
    box_w, box_h = geometry.box_size_px
    radius = geometry.centre_distance_m * geometry.pixels_per_metre
    clear = 0.75 * math.hypot(box_w, box_h)
    pivots = [geometry.pivot_u_px] + ([geometry.pivot_u_px + effects.second_pendulum_px]
                                      if effects.second_pendulum_px else [])
    out: list[np.ndarray] = []
    for _ in range(200 * effects.decoys):
        if len(out) == effects.decoys:
            break
        width = float(rng.uniform(0.4, 1.0)) * box_w
        height = width * float(rng.uniform(0.3, 1.0))
        u = float(rng.uniform(width, geometry.width_px - width))
        v = float(rng.uniform(height, geometry.height_px - height))
        reach = clear + 0.5 * math.hypot(width, height)
        if any(abs(math.hypot(u - p, v - geometry.pivot_v_px) - radius) < reach for p in pivots):
            continue
        out.append(np.array([[u - width / 2, v - height / 2], [u + width / 2, v - height / 2],
                             [u + width / 2, v + height / 2], [u - width / 2, v + height / 2]]))
    return out


class ShakeWalk:
    """The hand-held camera's motion, frame by frame.

    Each of shift u, shift v and roll is a mean-reverting random walk (an AR(1) of
    coefficient 0.95 whose stationary spread is half the limit), clipped to the limit
    (``shake_px``, ``shake_rotation_deg``); the first frame is at rest. A point p of the
    scene is seen at ``R(roll) (p - c) + c + shift`` in the frame, c the frame's centre.
    """

    def __init__(self, effects: RenderEffects) -> None:
        self._rng = np.random.default_rng(effects.seed + 5)
        self._limits = np.array([effects.shake_px, effects.shake_px,
                                 math.radians(effects.shake_rotation_deg)])
        self._state = np.zeros(3)
        self._steps = 0

    def step(self) -> tuple[float, float, float]:
        """The next frame's (shift u [px], shift v [px], roll [rad])."""
        if self._steps:
            noise = 0.5 * self._limits * math.sqrt(1.0 - 0.95 ** 2) * self._rng.normal(size=3)
            self._state = np.clip(0.95 * self._state + noise, -self._limits, self._limits)
        self._steps += 1
        return float(self._state[0]), float(self._state[1]), float(self._state[2])

    def matrix(self, geometry: SceneGeometry) -> np.ndarray:
        """The 2x3 affine matrix from scene to frame pixels of the current frame."""
        shift_u, shift_v, roll = self._state
        centre = np.array([0.5 * (geometry.width_px - 1), 0.5 * (geometry.height_px - 1)])
        rotation = np.array([[math.cos(roll), -math.sin(roll)], [math.sin(roll), math.cos(roll)]])
        offset = centre + np.array([shift_u, shift_v]) - rotation @ centre
        return np.hstack([rotation, offset[:, None]])



def _extent_m(centre_distance_m: float, box_width_m: float, box_height_m: float,
              angle_rad: float) -> tuple[float, float]:
    """Largest |u| and v of the box corners about the pivot at ``angle_rad``, at 1 px/m [m]."""
    unit = SceneGeometry(width_px=16, height_px=16, pivot_u_px=0.0, pivot_v_px=0.0,
                         pixels_per_metre=1.0, centre_distance_m=centre_distance_m,
                         box_width_m=box_width_m, box_height_m=box_height_m, sling_width_px=0.0)
    corners = unit.box_corners_px(angle_rad)
    return float(np.max(np.abs(corners[:, 0]))), float(np.max(corners[:, 1]))


def scene_geometry_for(width_px: int, height_px: int, centre_distance_m: float,
                       box_width_m: float, box_height_m: float, max_angle_rad: float,
                       image_sign: int = 1, pivot_u_px: float | None = None,
                       pivot_v_px: float | None = None,
                       pixels_per_metre: float | None = None,
                       leave_frame_rad: float | None = None,
                       sling_width_px: float = 1.5) -> SceneGeometry:
    """A scene that frames the swing: the whole swing in view, or cut at ``leave_frame_rad``.

    Parameters
    ----------
    width_px, height_px : int
        Frame size [px].
    centre_distance_m, box_width_m, box_height_m : float
        The load [m].
    max_angle_rad : float
        Largest |theta| of the trace [rad]; the default scale keeps it in view.
    image_sign : int
        See :class:`SceneGeometry`.
    pivot_u_px, pivot_v_px : float, optional
        The pivot (default: the frame's centre column, 8% of the height down) [px].
    pixels_per_metre : float, optional
        The scale (default: from the framing rule).
    leave_frame_rad : float, optional
        When given, the scale puts the frame's side edges where the box's outer corner is
        at |theta| = this angle, so the box is cut by the frame beyond it [rad].
    sling_width_px : float
        Drawn sling width [px].

    Returns
    -------
    SceneGeometry
        The scene; the pivot moves up (possibly above the frame) if the hanging box
        would not otherwise fit the height.
    """
    pivot_u = 0.5 * (width_px - 1) if pivot_u_px is None else float(pivot_u_px)
    pivot_v = 0.08 * height_px if pivot_v_px is None else float(pivot_v_px)
    bottom_m = centre_distance_m + 0.5 * math.hypot(box_width_m, box_height_m)
    if pixels_per_metre is None:
        room_u = min(pivot_u, width_px - 1 - pivot_u)
        if leave_frame_rad is not None:
            if not (math.isfinite(leave_frame_rad) and 0.0 < leave_frame_rad < 0.5 * math.pi):
                raise SlungVisionError(
                    f'leave-frame angle {leave_frame_rad!r} rad must be in (0, pi/2)')
            pixels_per_metre = (room_u + 0.5) / _extent_m(
                centre_distance_m, box_width_m, box_height_m, leave_frame_rad)[0]
        else:
            side_m = _extent_m(centre_distance_m, box_width_m, box_height_m,
                               min(abs(max_angle_rad), 0.5 * math.pi - 1e-6))[0]
            pixels_per_metre = min(0.92 * room_u / side_m,
                                   (0.92 * height_px - pivot_v) / bottom_m)
    if pivot_v_px is None:
        # Keep the hanging box inside the frame; the pivot may then sit above it.
        pivot_v = min(pivot_v, 0.96 * height_px - pixels_per_metre * bottom_m)
    return SceneGeometry(width_px=int(width_px), height_px=int(height_px), pivot_u_px=pivot_u,
                         pivot_v_px=pivot_v, pixels_per_metre=float(pixels_per_metre),
                         centre_distance_m=centre_distance_m, box_width_m=box_width_m,
                         box_height_m=box_height_m, sling_width_px=sling_width_px,
                         image_sign=image_sign)
