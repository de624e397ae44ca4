"""Calibration targets: the boards, and exact pictures of them seen by a camera.

A :class:`BoardSpec` is a checkerboard or a ChArUco board (squares across and down,
square size [m]). :func:`render_board_view` draws the board at a pose in front of a
:class:`~slung_vision.camera.model.CameraIntrinsics` through its lens distortion, by
ray casting: every sub-pixel (``supersample`` x ``supersample`` per pixel) is
undistorted to a ray, the ray meets the board's plane, and the board's colour there is
averaged into the pixel. :func:`varied_board_poses` gives the tilted, spread views a
calibration needs, deterministically from a seed. Tests and ``slung-calibrate
--render-views`` use them; no rclpy.

The board frame: origin at the board's top-left outer corner, x along the squares
across, y along the squares down, z into the board (OpenCV's ChArUco convention).
"""
from __future__ import annotations

import enum
import functools
import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics, CameraPose
from slung_vision.errors import SlungVisionError


class BoardKind(enum.Enum):
    """The calibration targets read."""

    CHECKERBOARD = 'checkerboard'
    CHARUCO = 'charuco'


class BoardSpec(NamedTuple):
    """A calibration board: ``squares_x`` x ``squares_y`` squares of ``square_m``.

    For a ChArUco board ``marker_m`` is the markers' side [m] and ``dictionary`` the
    ArUco dictionary's name (``DICT_4X4_50``); both are unused for a checkerboard. The
    checkerboard's inner corners, the ones found, are ``(squares_x - 1) x (squares_y - 1)``.
    """

    kind: BoardKind
    squares_x: int
    squares_y: int
    square_m: float
    marker_m: float = 0.0
    dictionary: str = 'DICT_4X4_50'

    def check(self) -> BoardSpec:
        """The spec itself, or SlungVisionError naming what is wrong."""
        if not (3 <= self.squares_x <= 40 and 3 <= self.squares_y <= 40):
            raise SlungVisionError(f'board squares {self.squares_x}x{self.squares_y} must each '
                                   'lie in [3, 40]')
        if self.kind is BoardKind.CHECKERBOARD and self.squares_x == self.squares_y:
            raise SlungVisionError(f'checkerboard squares {self.squares_x}x{self.squares_y}: '
                                   'give a board with unequal sides (its orientation is then '
                                   'unambiguous)')
        if not (math.isfinite(self.square_m) and self.square_m > 0.0):
            raise SlungVisionError(f'board square_m={self.square_m!r} must be positive')
        if self.kind is BoardKind.CHARUCO:
            if not (math.isfinite(self.marker_m) and 0.0 < self.marker_m < self.square_m):
                raise SlungVisionError(f'ChArUco marker_m={self.marker_m!r} must be positive and '
                                       f'smaller than square_m={self.square_m!r}')
            aruco_dictionary(self.dictionary)
        return self

    @property
    def size_m(self) -> tuple[float, float]:
        """The board's squared area, across and down [m]."""
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    @property
    def inner_corners(self) -> tuple[int, int]:
        """The inner corners across and down (OpenCV's ``patternSize``)."""
        return self.squares_x - 1, self.squares_y - 1


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """OpenCV's predefined ArUco dictionary called ``name`` (``DICT_4X4_50``)."""
    code = getattr(cv2.aruco, name, None) if name.startswith('DICT_') else None
    if not isinstance(code, int):
        raise SlungVisionError(f'ArUco dictionary {name!r} is not one of OpenCV\'s '
                               '(DICT_4X4_50, DICT_5X5_100, DICT_6X6_250, ...)')
    return cv2.aruco.getPredefinedDictionary(code)


def charuco_board(spec: BoardSpec) -> cv2.aruco.CharucoBoard:
    """OpenCV's ChArUco board of ``spec``."""
    spec.check()
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_m,
                                  spec.marker_m, aruco_dictionary(spec.dictionary))


def corner_points_m(spec: BoardSpec) -> np.ndarray:
    """The board's inner corners in the board frame [m], shape (n, 3), row by row
    (OpenCV's order: ``findChessboardCorners`` and ChArUco ids)."""
    across, down = spec.inner_corners
    grid = np.array([((i + 1) * spec.square_m, (j + 1) * spec.square_m, 0.0)
                     for j in range(down) for i in range(across)])
    return grid


#: The board's pixels per square in the ChArUco bitmap sampled by the renderer: a whole
#: number, so the squares' edges (where the corners are) are exact.
_PIXELS_PER_SQUARE = 120
#: Grey levels [0..255] of the dark squares, the light squares and margin, and the
#: background beyond the board's white margin.
DARK_LEVEL, LIGHT_LEVEL, BACKGROUND_LEVEL = 20.0, 235.0, 110.0


def _board_bitmap(spec: BoardSpec) -> np.ndarray:
    """The squared area as a float bitmap of grey levels, ``_PIXELS_PER_SQUARE`` a square."""
    size = (spec.squares_x * _PIXELS_PER_SQUARE, spec.squares_y * _PIXELS_PER_SQUARE)
    if spec.kind is BoardKind.CHARUCO:
        image = charuco_board(spec).generateImage(size, marginSize=0, borderBits=1)
        return np.where(image > 127, LIGHT_LEVEL, DARK_LEVEL)
    rows = np.arange(size[1]) // _PIXELS_PER_SQUARE
    cols = np.arange(size[0]) // _PIXELS_PER_SQUARE
    dark = (rows[:, None] + cols[None, :]) % 2 == 0
    return np.where(dark, DARK_LEVEL, LIGHT_LEVEL)


def undistort_normalised(intrinsics: CameraIntrinsics, pixels: np.ndarray,
                         iterations: int = 40) -> np.ndarray:
    """Normalised image coordinates (x/z, y/z) of distorted pixels, shape (n, 2) -> (n, 2).

    OpenCV's fixed-point inversion of the plumb-bob model, iterated to convergence
    (``cv2.undistortPoints`` stops after five steps, too few for a strong lens).
    """
    k1, k2, p1, p2, k3 = intrinsics.distortion
    xd = (pixels[:, 0] - intrinsics.cx_px) / intrinsics.fx_px
    yd = (pixels[:, 1] - intrinsics.cy_px) / intrinsics.fy_px
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        x = (xd - dx) / radial
        y = (yd - dy) / radial
    return np.column_stack([x, y])


@functools.lru_cache(maxsize=2)
def _rays(intrinsics: CameraIntrinsics, supersample: int) -> np.ndarray:
    """Unit-depth rays (x, y, 1) of every sub-pixel, shape (h * s, w * s, 3)."""
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    u = (np.arange(intrinsics.width_px)[:, None] + offsets[None, :]).reshape(-1)
    v = (np.arange(intrinsics.height_px)[:, None] + offsets[None, :]).reshape(-1)
    uu, vv = np.meshgrid(u, v)
    normalised = undistort_normalised(intrinsics, np.column_stack([uu.ravel(), vv.ravel()]))
    rays = np.concatenate([normalised, np.ones((normalised.shape[0], 1))], axis=1)
    rays.setflags(write=False)
    return rays.reshape(uu.shape[0], uu.shape[1], 3)


def render_board_view(spec: BoardSpec, intrinsics: CameraIntrinsics, pose: CameraPose,
                      supersample: int = 3, margin_squares: float = 1.0) -> np.ndarray:
    """The picture of the board seen by the camera, BGR uint8 (height, width, 3).

    ``pose`` is the camera's pose in the board frame (a board point p is at
    ``pose.rotation @ (p - pose.position_m)`` in the camera frame). The board has a light
    margin ``margin_squares`` wide around its squares (detectors need it) on a grey
    background. Each pixel is the mean of ``supersample`` x ``supersample`` rays.
    """
    spec.check()
    if not 1 <= supersample <= 8:
        raise SlungVisionError(f'supersample={supersample!r} must lie in [1, 8]')
    rays = _rays(intrinsics, supersample)
    # The ray s * d (camera frame) meets the board plane z_b = 0 where
    # (R^T s d + c)_z = 0, with c the camera's position in the board frame.
    rotation, centre = pose.rotation, pose.position_m
    directions = rays @ rotation  # R^T d for every ray: board-frame directions
    dz = directions[..., 2]
    with np.errstate(divide='ignore', invalid='ignore'):
        scale = -centre[2] / dz
    hit = np.isfinite(scale) & (scale > 0.0)
    x_m = centre[0] + scale * directions[..., 0]
    y_m = centre[1] + scale * directions[..., 1]
    bitmap = _board_bitmap(spec)
    width_m, height_m = spec.size_m
    margin_m = margin_squares * spec.square_m
    on_squares = hit & (x_m >= 0.0) & (x_m < width_m) & (y_m >= 0.0) & (y_m < height_m)
    on_board = hit & (x_m >= -margin_m) & (x_m < width_m + margin_m) \
        & (y_m >= -margin_m) & (y_m < height_m + margin_m)
    levels = np.where(on_board, LIGHT_LEVEL, BACKGROUND_LEVEL)
    per_m = _PIXELS_PER_SQUARE / spec.square_m
    col = np.clip(np.floor(np.where(on_squares, x_m, 0.0) * per_m).astype(int), 0,
                  bitmap.shape[1] - 1)
    row = np.clip(np.floor(np.where(on_squares, y_m, 0.0) * per_m).astype(int), 0,
                  bitmap.shape[0] - 1)
    levels = np.where(on_squares, bitmap[row, col], levels)
    s = supersample
    grey = levels.reshape(intrinsics.height_px, s, intrinsics.width_px, s).mean(axis=(1, 3))
    image = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return np.repeat(image[:, :, None], 3, axis=2)


def _pose_facing(spec: BoardSpec, intrinsics: CameraIntrinsics, centre_px: tuple[float, float],
                 distance_m: float, tilt_axis_rad: float, tilt_rad: float,
                 spin_rad: float) -> CameraPose:
    """The camera's pose in the board frame: the board's centre at ``distance_m`` along
    the ray of ``centre_px``, the board turned ``spin_rad`` in its plane and tilted
    ``tilt_rad`` about an in-plane axis at ``tilt_axis_rad``."""
    ray = undistort_normalised(intrinsics, np.array([centre_px], dtype=float))[0]
    direction = np.array([ray[0], ray[1], 1.0])
    centre_cam = distance_m * direction / np.linalg.norm(direction)
    axis = np.array([math.cos(tilt_axis_rad), math.sin(tilt_axis_rad), 0.0])
    tilt, _ = cv2.Rodrigues(axis * tilt_rad)
    spin, _ = cv2.Rodrigues(np.array([0.0, 0.0, spin_rad]))
    rotation = tilt @ spin  # board frame -> camera frame (board z along the view at rest)
    half = np.array([0.5 * spec.size_m[0], 0.5 * spec.size_m[1], 0.0])
    # camera-frame point of board point p: rotation @ (p - half) + centre_cam
    position = half - rotation.T @ centre_cam
    return CameraPose(rotation, position)


def board_outline_m(spec: BoardSpec, margin_squares: float = 1.0) -> np.ndarray:
    """The four outer corners of the board with its margin, board frame [m], (4, 3)."""
    m = margin_squares * spec.square_m
    w, h = spec.size_m
    return np.array([[-m, -m, 0.0], [w + m, -m, 0.0], [w + m, h + m, 0.0], [-m, h + m, 0.0]])


def view_fits(spec: BoardSpec, intrinsics: CameraIntrinsics, pose: CameraPose,
              border_px: float = 8.0) -> bool:
    """Whether the whole board (with its margin) is in the image, ``border_px`` inside."""
    from slung_vision.camera.model import project_points

    outline = board_outline_m(spec)
    edges = np.concatenate([outline[k] + np.linspace(0.0, 1.0, 25)[:, None]
                            * (outline[(k + 1) % 4] - outline[k]) for k in range(4)])
    image = project_points(edges, intrinsics, pose)
    if not np.all(np.isfinite(image)):
        return False
    return bool(np.all(image[:, 0] >= border_px) and np.all(image[:, 1] >= border_px)
                and np.all(image[:, 0] <= intrinsics.width_px - 1 - border_px)
                and np.all(image[:, 1] <= intrinsics.height_px - 1 - border_px))


def varied_board_poses(spec: BoardSpec, intrinsics: CameraIntrinsics, count: int = 15,
                       seed: int = 0, fill: float = 0.8) -> list[CameraPose]:
    """``count`` views of the board for a calibration, the same for the same seed.

    The views are tilted 30..45 deg about in-plane axes spread around the circle,
    spun up to +-15 deg, with the board's centre spread over a grid covering the image,
    at the distance where the board spans about ``fill`` of the image width (nearer
    views shrink until the whole board fits).
    """
    spec.check()
    if not 1 <= count <= 200:
        raise SlungVisionError(f'count={count!r} views must lie in [1, 200]')
    rng = np.random.default_rng(seed)
    width_m = spec.size_m[0] + 2.0 * spec.square_m
    base_distance_m = intrinsics.fx_px * width_m / (fill * intrinsics.width_px)
    columns = math.ceil(math.sqrt(count * intrinsics.width_px / intrinsics.height_px))
    rows = math.ceil(count / columns)
    cells = [(c, r) for r in range(rows) for c in range(columns)]
    order = rng.permutation(len(cells))[:count]
    poses: list[CameraPose] = []
    for index, cell in enumerate(order):
        col, row = cells[int(cell)]
        u = (col + rng.uniform(0.3, 0.7)) / columns * intrinsics.width_px
        v = (row + rng.uniform(0.3, 0.7)) / rows * intrinsics.height_px
        tilt_axis = 2.0 * math.pi * index / count + rng.uniform(-0.3, 0.3)
        tilt = math.radians(rng.uniform(30.0, 45.0))
        spin = math.radians(rng.uniform(-15.0, 15.0))
        distance = base_distance_m * rng.uniform(0.9, 1.2)
        centre = (u, v)
        for _ in range(60):
            pose = _pose_facing(spec, intrinsics, centre, distance, tilt_axis, tilt, spin)
            if view_fits(spec, intrinsics, pose):
                break
            # Pull the board toward the image centre and farther away until it fits.
            centre = (0.85 * centre[0] + 0.15 * intrinsics.cx_px,
                      0.85 * centre[1] + 0.15 * intrinsics.cy_px)
            distance *= 1.04
        else:
            raise SlungVisionError(f'board {spec.squares_x}x{spec.squares_y} does not fit in '
                                   f'the {intrinsics.width_px}x{intrinsics.height_px} image')
        poses.append(pose)
    return poses


__all__ = ['BACKGROUND_LEVEL', 'DARK_LEVEL', 'LIGHT_LEVEL', 'BoardKind', 'BoardSpec',
           'aruco_dictionary', 'board_outline_m', 'charuco_board', 'corner_points_m',
           'render_board_view', 'undistort_normalised', 'varied_board_poses', 'view_fits']
