"""Sub-pixel corners of a square fiducial (ArUco/AprilTag) from its four edges.

Pure numpy/OpenCV; no rclpy. ArUco's own subpixel corners are biased by ~0.3 px (up to
1 px oblique) on a clean render; :func:`refine_corners` re-finds each edge of the black
border (the 50 % crossings of its step to the white quiet zone), fits a straight line to
them in the undistorted image and intersects adjacent lines: ~0.05 px. Used by
:mod:`.markers` and :mod:`.marker_track`. The four edges are sampled in one pass (one
interpolation over the marker's patch, one undistortion): ~0.4 ms a marker (was ~1.5).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraIntrinsics

#: Least contrast across a marker edge for a sample to count [grey levels].
_EDGE_CONTRAST = 20.0


class _EdgeSamples(NamedTuple):
    """Where the four edges of a quad are sampled across."""

    base_px: np.ndarray      # (n, 2) points along the edges [px]
    normal: np.ndarray       # (n, 2) outward unit normal of each point's edge
    edge: np.ndarray         # (n,) which edge (0..3) each point is on
    offsets_px: np.ndarray   # (m,) offsets across the edge [px]


_NEXT = np.array([1, 2, 3, 0])
_PREVIOUS = np.array([3, 0, 1, 2])


def _edge_samples(corners: np.ndarray, cells: int) -> _EdgeSamples:
    """Points along each edge k (corner k to k + 1, 15 to 85 % of its length, ~0.6 a
    pixel), the outward normals (from the black border into the white quiet zone) and
    the offsets across, +-0.45 of a cell of the shortest side (at least 1.2 px)."""
    along = corners[_NEXT] - corners
    lengths = np.hypot(along[:, 0], along[:, 1])
    normal = np.column_stack([along[:, 1], -along[:, 0]]) / lengths[:, None]
    inward = 0.25 * corners.sum(axis=0) - corners
    normal *= np.where((normal * inward).sum(axis=1) > 0.0, -1.0, 1.0)[:, None]
    counts = np.maximum(4, (0.6 * lengths).astype(int))
    edge = np.repeat(np.arange(4), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    t = 0.15 + (np.arange(edge.size) - first) * (0.7 / (counts - 1))[edge]
    half_px = max(1.2, 0.45 * float(lengths.min()) / cells)
    steps = math.ceil(4.0 * half_px)
    offsets = np.arange(steps + 1) * (2.0 * half_px / steps) - half_px
    return _EdgeSamples(corners[edge] + t[:, None] * along[edge], normal[edge], edge, offsets)


def _interpolate(image: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Bilinear values of ``image`` at ``samples`` (float32 (..., 2) [px] in the image,
    outside: 0): only the pixels under the samples (their bounding box, clipped to the
    image) are converted to float, which gives the same values as the whole image."""
    height, width = image.shape[:2]
    x0 = min(max(math.floor(float(samples[..., 0].min())), 0), width)
    y0 = min(max(math.floor(float(samples[..., 1].min())), 0), height)
    x1 = min(max(math.floor(float(samples[..., 0].max())) + 2, x0), width)
    y1 = min(max(math.floor(float(samples[..., 1].max())) + 2, y0), height)
    if x1 <= x0 or y1 <= y0:
        return np.zeros(samples.shape[:-1], dtype=np.float32)
    patch = np.asarray(image[y0:y1, x0:x1], dtype=np.float32)
    values = cv2.remap(patch, samples[..., 0] - np.float32(x0),
                       samples[..., 1] - np.float32(y0), cv2.INTER_LINEAR)
    return np.asarray(values, dtype=np.float32)


def _edge_lines(image: np.ndarray, origin_px: np.ndarray, corners: np.ndarray, cells: int,
                camera_matrix: np.ndarray, distortion: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """The four edges' lines (normals (4, 2) and distances (4,): n . x = d in the
    undistorted normalised image) through the 50 % crossings of the dark-to-light step
    across each edge, or None if an edge has fewer than 3 crossings."""
    where = _edge_samples(corners, cells)
    offsets = where.offsets_px
    samples = (where.base_px[:, None, :] + offsets[None, :, None] * where.normal[:, None, :]
               ).astype(np.float32)
    values = _interpolate(image, samples - origin_px)
    dark = 0.5 * (values[:, 0] + values[:, 1])
    light = 0.5 * (values[:, -2] + values[:, -1])
    level = 0.5 * (dark + light)
    above = values >= level[:, None]
    first = np.argmax(above, axis=1)
    usable = (light - dark >= _EDGE_CONTRAST) & (first > 0)  # first 0: none, or no step
    rows = np.nonzero(usable)[0]
    edge = where.edge[rows]
    counts = np.bincount(edge, minlength=4)
    if int(counts.min()) < 3:
        return None
    j = first[rows]
    low, high = values[rows, j - 1], values[rows, j]
    frac = (level[rows] - low) / (high - low)
    step = offsets[j - 1] + frac * (offsets[j] - offsets[j - 1])
    points = where.base_px[rows] + step[:, None] * where.normal[rows]
    flat = cv2.undistortPoints(points.reshape(-1, 1, 2), camera_matrix,
                               distortion).reshape(-1, 2)
    # Total least squares per edge: the normal is the minor axis of the points' scatter
    # (the points come edge by edge).
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    mean = np.add.reduceat(flat, starts, axis=0) / counts[:, None]
    centred = flat - mean[edge]
    sxx, syy, sxy = np.add.reduceat(np.column_stack(
        [centred[:, 0] ** 2, centred[:, 1] ** 2, centred[:, 0] * centred[:, 1]]),
        starts, axis=0).T
    major = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    normals = np.column_stack([-np.sin(major), np.cos(major)])
    return normals, np.einsum('ij,ij->i', normals, mean)


def refine_corners(grey: np.ndarray, quad: np.ndarray, cells: int,
                   intrinsics: CameraIntrinsics, iterations: int = 2,
                   origin_px: tuple[int, int] = (0, 0)) -> np.ndarray | None:
    """A marker's corners [px], shape (4, 2), from its four edges: along each edge the 50 %
    crossings of the black border's step to the white quiet zone, a straight line through
    them in the undistorted image, adjacent lines intersected and distorted back. On the
    renderer's images this is ~0.05 px against ~0.3 px for ArUco's subpixel corners.
    ``cells`` is the marker's width in cells (bits + 2 border); None if an edge is lost.
    ``grey`` may be a window of the frame whose first pixel is the frame's ``origin_px``
    (column, row); ``quad`` and the corners are in the frame."""
    image = np.asarray(grey)
    origin = np.array(origin_px, dtype=np.float32)
    corners = np.asarray(quad, dtype=float).reshape(4, 2)
    camera_matrix, distortion = intrinsics.camera_matrix, intrinsics.distortion_vector
    for _ in range(iterations):
        lines = _edge_lines(image, origin, corners, cells, camera_matrix, distortion)
        if lines is None:
            return None
        normals, distances = lines
        # Corner k is where edge k - 1 (corner k - 1 to k) meets edge k (Cramer's rule).
        n1, d1 = normals[_PREVIOUS], distances[_PREVIOUS]
        determinant = n1[:, 0] * normals[:, 1] - n1[:, 1] * normals[:, 0]
        if not bool(np.all(np.abs(determinant) > 1e-12)):
            return None
        flat = np.column_stack([(d1 * normals[:, 1] - n1[:, 1] * distances) / determinant,
                                (n1[:, 0] * distances - d1 * normals[:, 0]) / determinant])
        projected, _ = cv2.projectPoints(np.hstack([flat, np.ones((4, 1))]), np.zeros(3),
                                         np.zeros(3), camera_matrix, distortion)
        corners = projected.reshape(4, 2)
    return corners
