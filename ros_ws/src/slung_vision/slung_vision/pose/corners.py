"""Sub-pixel corners of a square fiducial (ArUco/AprilTag) from its four edges.

Pure numpy/OpenCV; no rclpy. ArUco's own subpixel corners are biased by ~0.3 px (up to
1 px oblique) on a clean render; :func:`refine_corners` re-finds each edge of the black
border (the 50 % crossings of its step to the white quiet zone), fits a straight line to
them in the undistorted image and intersects adjacent lines: ~0.05 px. Used by
:mod:`.markers` and :mod:`.marker_track`.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics

#: Least contrast across a marker edge for a sample to count [grey levels].
_EDGE_CONTRAST = 20.0


def _edge_line(image: np.ndarray, a: np.ndarray, b: np.ndarray, inward: np.ndarray,
               half_px: float, intrinsics: CameraIntrinsics) -> tuple[np.ndarray, float] | None:
    """The line (n, d: n . x = d, undistorted normalised image) through the 50 % crossings
    of the dark-to-light step across the edge from ``a`` to ``b``, or None."""
    direction = (b - a) / float(np.linalg.norm(b - a))
    normal = np.array([direction[1], -direction[0]])
    if float(normal @ inward) > 0.0:
        normal = -normal  # outward: from the black border into the white quiet zone
    offsets = np.linspace(-half_px, half_px, math.ceil(4.0 * half_px) + 1)
    t = np.linspace(0.15, 0.85, max(4, int(0.6 * float(np.linalg.norm(b - a)))))
    base = a + t[:, None] * (b - a)
    samples = (base[:, None, :] + offsets[None, :, None] * normal).astype(np.float32)
    values = cv2.remap(image, samples[..., 0], samples[..., 1], cv2.INTER_LINEAR)
    dark, light = values[:, :2].mean(axis=1), values[:, -2:].mean(axis=1)
    edge = []
    for row, low, high, point in zip(values, dark, light, base):
        level = 0.5 * (low + high)
        above = np.nonzero(row >= level)[0]
        if high - low < _EDGE_CONTRAST or above.size == 0 or above[0] == 0:
            continue
        j = int(above[0])
        frac = (level - row[j - 1]) / (row[j] - row[j - 1])
        edge.append(point + (offsets[j - 1] + frac * (offsets[j] - offsets[j - 1])) * normal)
    if len(edge) < 3:
        return None
    flat = cv2.undistortPoints(np.array(edge).reshape(-1, 1, 2), intrinsics.camera_matrix,
                               intrinsics.distortion_vector).reshape(-1, 2)
    mean = flat.mean(axis=0)
    line_normal = np.linalg.svd(flat - mean)[2][1]
    return line_normal, float(line_normal @ mean)


def refine_corners(grey: np.ndarray, quad: np.ndarray, cells: int,
                   intrinsics: CameraIntrinsics, iterations: int = 2) -> np.ndarray | None:
    """A marker's corners [px], shape (4, 2), from its four edges: along each edge the 50 %
    crossings of the black border's step to the white quiet zone, a straight line through
    them in the undistorted image, adjacent lines intersected and distorted back. On the
    renderer's images this is ~0.05 px against ~0.3 px for ArUco's subpixel corners.
    ``cells`` is the marker's width in cells (bits + 2 border); None if an edge is lost."""
    image = np.asarray(grey, dtype=np.float32)
    corners = np.asarray(quad, dtype=float).reshape(4, 2)
    for _ in range(iterations):
        centre = corners.mean(axis=0)
        side_px = float(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).min())
        half_px = max(1.2, 0.45 * side_px / cells)
        lines = []
        for k in range(4):
            line = _edge_line(image, corners[k], corners[(k + 1) % 4],
                              centre - corners[k], half_px, intrinsics)
            if line is None:
                return None
            lines.append(line)
        flat = np.array([np.linalg.solve(np.vstack([lines[k - 1][0], lines[k][0]]),
                                         np.array([lines[k - 1][1], lines[k][1]]))
                         for k in range(4)])
        projected, _ = cv2.projectPoints(np.hstack([flat, np.ones((4, 1))]), np.zeros(3),
                                         np.zeros(3), intrinsics.camera_matrix,
                                         intrinsics.distortion_vector)
        corners = projected.reshape(4, 2)
    return corners
