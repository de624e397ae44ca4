"""The load's silhouette in a frame, and its measures, for the markerless yaw estimators.

Pure numpy/OpenCV; no rclpy. With an image of the empty view the silhouette is what
differs from it, after the frame's global brightness is scaled to the background's (as
the tracker's background detector does); without one, what differs from the frame's
border (a plain backdrop). Noise sets the threshold's floor; an opening a few per cent of
the box's size strips thin things (the sling) off the region. The largest region is the
candidate; it is refused (with a reason) when it touches the frame's edge, when it is
not compact (its area over its convex hull's), when other foreground is more than a
small fraction of it (clutter), or when its area is outside the range the caller
expects of the box. :func:`polygon_moments` gives the same measures of a projected
polygon, so that an estimator can fit a model to them.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError

#: Least grey-level difference from the background that counts as the load [-].
MIN_DIFFERENCE: float = 8.0

#: The threshold is at least this many times the frame's noise (robust sigma) [-].
NOISE_FACTOR: float = 5.0

#: Least ratio of the region's area to its convex hull's (a box's silhouette is convex) [-].
MIN_SOLIDITY: float = 0.9

#: Most foreground outside the chosen region, as a fraction of its area [-].
MAX_STRAY_FRACTION: float = 0.15

#: Width of the opening that strips thin things (the sling) off the region, as a
#: fraction of the square root of the least box area [-].
OPENING_FRACTION: float = 0.06

#: Step of the grid on which the frame's brightness gain is measured [px].
GAIN_GRID_PX: int = 8


class ImageMoments(NamedTuple):
    """Area, centroid and normalised second central moments of a region [px]."""

    area_px: float
    u_px: float
    v_px: float
    #: mu20 / area, mu11 / area, mu02 / area [px^2].
    uu_px2: float
    uv_px2: float
    vv_px2: float

    @property
    def orientation_rad(self) -> float:
        """Angle of the major axis from image +u toward +v, in [-pi/2, pi/2)."""
        angle = 0.5 * math.atan2(2.0 * self.uv_px2, self.uu_px2 - self.vv_px2)
        return (angle + 0.5 * math.pi) % math.pi - 0.5 * math.pi


class Silhouette(NamedTuple):
    """The load's region in a frame.

    Attributes
    ----------
    mask : numpy.ndarray
        uint8 0/255, the frame's size: the region.
    moments : ImageMoments
        Of the region.
    left_px, right_px, top_px, bottom_px : int
        Its bounding box, inclusive [px].
    solidity : float
        Its area over its convex hull's [-].
    """

    mask: np.ndarray
    moments: ImageMoments
    left_px: int
    right_px: int
    top_px: int
    bottom_px: int
    solidity: float


class SilhouetteSearch(NamedTuple):
    """The silhouette found, or None and why not."""

    silhouette: Silhouette | None
    reason: str = ''


def to_grey(image: np.ndarray) -> np.ndarray:
    """A BGR or grey uint8 image as grey uint8."""
    array = np.asarray(image)
    if array.ndim == 3 and array.shape[2] == 3:
        return cv2.cvtColor(array.astype(np.uint8), cv2.COLOR_BGR2GRAY)
    if array.ndim == 2:
        return array.astype(np.uint8)
    raise SlungVisionError(f'image of shape {array.shape} must be grey (h, w) or BGR (h, w, 3)')


def mask_moments(mask: np.ndarray) -> ImageMoments:
    """The moments of a 0/255 mask (pixel centres at integer coordinates)."""
    m = cv2.moments(mask, binaryImage=True)
    area = float(m['m00'])
    if area <= 0.0:
        return ImageMoments(0.0, math.nan, math.nan, math.nan, math.nan, math.nan)
    return ImageMoments(area, m['m10'] / area, m['m01'] / area, m['mu20'] / area,
                        m['mu11'] / area, m['mu02'] / area)


def polygon_moments(points_px: np.ndarray) -> ImageMoments:
    """The moments of the convex hull of image points, shape (n, 2) [px]."""
    hull = cv2.convexHull(np.asarray(points_px, dtype=np.float32).reshape(-1, 1, 2))
    m = cv2.moments(hull)
    area = float(m['m00'])
    if area <= 0.0:
        return ImageMoments(0.0, math.nan, math.nan, math.nan, math.nan, math.nan)
    return ImageMoments(area, m['m10'] / area, m['m01'] / area, m['mu20'] / area,
                        m['mu11'] / area, m['mu02'] / area)


class SilhouetteFinder:
    """Finds the load's silhouette in frames of one camera.

    Parameters
    ----------
    background : numpy.ndarray or None
        The empty view (grey or BGR, the frames' size), or None for a plain backdrop.
    min_area_px, max_area_px : float
        The range of areas the box can have in this view [px^2].
    """

    def __init__(self, background: np.ndarray | None, min_area_px: float,
                 max_area_px: float) -> None:
        if not (0.0 < min_area_px < max_area_px and math.isfinite(max_area_px)):
            raise SlungVisionError(f'silhouette area range [{min_area_px!r}, {max_area_px!r}] '
                                   'must be positive and increasing')
        self.background = None if background is None else to_grey(background)
        self.min_area_px = min_area_px
        self.max_area_px = max_area_px
        size = max(3, 2 * round(0.5 * OPENING_FRACTION * math.sqrt(min_area_px)) + 1)
        self.opening = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))

    def difference(self, grey: np.ndarray) -> np.ndarray:
        """|frame - background| (float32): the background image, or the border's median."""
        frame = grey.astype(np.float32)
        if self.background is None:
            border = np.concatenate([grey[0], grey[-1], grey[:, 0], grey[:, -1]])
            return np.asarray(np.abs(frame - np.float32(np.median(border))), np.float32)
        if self.background.shape != grey.shape:
            raise SlungVisionError(f'background is {self.background.shape[1]}x'
                                   f'{self.background.shape[0]} px, the frame '
                                   f'{grey.shape[1]}x{grey.shape[0]}')
        step = GAIN_GRID_PX
        sparse = self.background[step // 2::step, step // 2::step].astype(np.float32)
        usable = sparse >= 20.0
        gain = 1.0
        if np.any(usable):
            ratio = frame[step // 2::step, step // 2::step][usable] / sparse[usable]
            gain = float(np.median(ratio))
        if gain > 0.0 and abs(gain - 1.0) > 0.002:
            frame = frame / np.float32(gain)
        return np.abs(frame - self.background.astype(np.float32))

    def find(self, image: np.ndarray) -> SilhouetteSearch:
        """The silhouette in a frame, or why there is none."""
        grey = to_grey(image)
        difference = self.difference(grey)
        # Noise: the median absolute difference is the background's (the load is small).
        noise = 1.4826 * float(np.median(difference))
        level = max(MIN_DIFFERENCE, NOISE_FACTOR * noise)
        raw = (difference > level).astype(np.uint8) * 255
        mask = np.asarray(cv2.morphologyEx(raw, cv2.MORPH_OPEN, self.opening), np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if count <= 1:
            return SilhouetteSearch(None, 'nothing differs from the background')
        areas = stats[1:, cv2.CC_STAT_AREA]
        best = int(np.argmax(areas)) + 1
        area = float(stats[best, cv2.CC_STAT_AREA])
        stray = float(areas.sum()) - area
        left, top = int(stats[best, cv2.CC_STAT_LEFT]), int(stats[best, cv2.CC_STAT_TOP])
        right = left + int(stats[best, cv2.CC_STAT_WIDTH]) - 1
        bottom = top + int(stats[best, cv2.CC_STAT_HEIGHT]) - 1
        height, width = grey.shape
        if not self.min_area_px <= area <= self.max_area_px:
            return SilhouetteSearch(None, f'largest region {area:.0f} px^2 is outside the '
                                    f'box\'s [{self.min_area_px:.0f}, {self.max_area_px:.0f}]')
        if stray > MAX_STRAY_FRACTION * area:
            return SilhouetteSearch(None, f'clutter: {stray:.0f} px^2 of foreground beside '
                                    f'the {area:.0f} px^2 region')
        if left <= 0 or top <= 0 or right >= width - 1 or bottom >= height - 1:
            return SilhouetteSearch(None, 'the region touches the frame\'s edge')
        region = np.where(labels == best, np.uint8(255), np.uint8(0))
        # Holes (a face as bright as the background) are filled: the outer contour.
        contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        outline = max(contours, key=cv2.contourArea)
        filled = np.zeros_like(region)
        cv2.drawContours(filled, [outline], -1, 255, thickness=cv2.FILLED)
        hull_area = float(cv2.contourArea(cv2.convexHull(outline)))
        solidity = float(cv2.contourArea(outline)) / hull_area if hull_area > 0.0 else 0.0
        if solidity < MIN_SOLIDITY:
            return SilhouetteSearch(None, f'the region is not box-like (solidity '
                                    f'{solidity:.2f} < {MIN_SOLIDITY})')
        return SilhouetteSearch(Silhouette(filled, mask_moments(filled), left, right, top,
                                           bottom, solidity))
