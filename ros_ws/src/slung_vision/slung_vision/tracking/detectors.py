"""Typed detectors: how the load is told from the background in a frame.

Pure numpy/OpenCV. :class:`BlobDetector` states what a blob detector provides; the
threshold, HSV and background detectors implement it, and :class:`TemplateMatcher`
holds the template of the correlation search (run by the tracker, which owns the
gates). :func:`make_detector` turns a detection spec of :mod:`.config` into one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError
from slung_vision.stabilise import CameraMotion
from slung_vision.tracking.config import (
    BackgroundDetection,
    Detection,
    HsvDetection,
    TemplateDetection,
    ThresholdDetection,
)
from slung_vision.tracking.imaging import (
    LEVELS,
    ZONE_CORE,
    read_gray_image,
    sample_grid,
    zone_medians,
)


@dataclass
class Blob:
    """A candidate load measured at full resolution.

    Attributes
    ----------
    u_px, v_px : float
        Coverage-weighted centroid [px].
    area_px : float
        Coverage-weighted area [px^2].
    rectangularity : float
        Component area over its minimum-area rectangle, on the coarse grid [-].
    contrast : float
        Load minus surroundings in the detector's signal (inf for a template match).
    scale : int
        Coarse grid step the component was found on [px].
    isolation : float
        1 when nothing like the load touches the ring around it, down to 0 [-].
    """

    u_px: float
    v_px: float
    area_px: float
    rectangularity: float
    contrast: float
    scale: int = 1
    isolation: float = 1.0


#: Fraction of the ring around a blob covered like the load at which the blob counts
#: as not isolated at all (confidence factor 0) [-].
RING_TOUCH_FRACTION: float = 0.1


class BlobDetector:
    """Base of the detectors that find the load as a blob (threshold, HSV, background).

    The tracker finds candidate blobs on a coarse grid of its search window and
    measures the chosen one at full resolution on the blob's own small sub-window. A
    subclass must provide:

    1. ``min_contrast``: the least load-minus-surroundings difference of its signal
       that counts as the load (a class or instance attribute; confidence factor 0
       at it, 1 at twice it).
    2. ``coarse_mask(bgr, x0, y0, scale)``: a uint8 0/255 mask of the candidates in
       a window whose top-left corner is at (x0, y0) of the frame, given as every
       ``scale``-th pixel.
    3. ``signal(bgr, x0, y0)``: a full-resolution uint8 image of a sub-window at
       (x0, y0) that is high on the load and low around it.

    It may override:

    4. ``coverage(bgr, signal, x0, y0, zones)``: the per-pixel coverage by the load
       (float32 in [0, 1]) and the contrast, or None when there is no load; the
       default scales the signal between the medians of the ring and the core.
    5. ``begin_frame(image)``: called once per frame with the whole BGR frame before
       any window is searched (e.g. to measure the frame's global brightness); the
       default does nothing.
    6. ``follow_camera(motion)``: called once per frame before ``begin_frame`` with the
       camera's motion against the reference frame (None: the reference itself), for
       a detector that holds an image of the reference view; the default does nothing.
    """

    min_contrast = 1.0

    def begin_frame(self, image: np.ndarray) -> None:
        """Prepare for a new frame (BGR, whole); nothing by default."""

    def follow_camera(self, motion: CameraMotion | None) -> None:
        """The camera's motion of the coming frame (None: none); nothing by default."""

    def coarse_mask(self, bgr: np.ndarray, x0: int, y0: int, scale: int) -> np.ndarray:
        """Mask (uint8 0/255) of a window at (x0, y0), given as every ``scale``-th pixel."""
        raise NotImplementedError

    def signal(self, bgr: np.ndarray, x0: int, y0: int) -> np.ndarray:
        """A full-resolution uint8 image of a sub-window at (x0, y0) that is high on the load."""
        raise NotImplementedError

    def coverage(self, bgr: np.ndarray, signal: np.ndarray, x0: int, y0: int,
                 zones: np.ndarray) -> tuple[np.ndarray, float] | None:
        """Per-pixel coverage by the load (float32, 0..1) and the load's contrast, or None.

        ``clip((s - s_ring) / (s_core - s_ring), 0, 1)`` with the medians of the signal on
        the ring around the blob and in its core (``zones`` as in :func:`zone_medians`).
        """
        background, load = zone_medians(signal, zones)
        if not (math.isfinite(background) and math.isfinite(load)):
            return None
        contrast = load - background
        if contrast <= 0.0:
            return None
        # The signal is uint8: the coverage of each of its 256 levels, looked up per pixel.
        levels = LEVELS - np.float32(background)
        levels *= np.float32(1.0 / contrast)
        np.maximum(levels, 0.0, out=levels)
        np.minimum(levels, 1.0, out=levels)
        return cv2.LUT(signal, levels), contrast


class ThresholdDetector(BlobDetector):
    def __init__(self, spec: ThresholdDetection) -> None:
        self.spec = spec
        self.flags = cv2.THRESH_BINARY | (cv2.THRESH_OTSU if spec.method == 'otsu' else 0)
        # The signal is high on the load for either polarity.
        self.level = spec.level if spec.polarity == 'bright' else 255.0 - spec.level
        self.min_contrast = spec.min_contrast

    def signal(self, bgr: np.ndarray, x0: int, y0: int) -> np.ndarray:
        gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        return gray if self.spec.polarity == 'bright' else cv2.bitwise_not(gray)

    def coarse_mask(self, bgr: np.ndarray, x0: int, y0: int, scale: int) -> np.ndarray:
        _, mask = cv2.threshold(self.signal(bgr, x0, y0), self.level, 255, self.flags)
        return mask


class HsvDetector(BlobDetector):
    def __init__(self, spec: HsvDetection) -> None:
        self.spec = spec
        self.wraps = spec.lower[0] > spec.upper[0]

    def signal(self, bgr: np.ndarray, x0: int, y0: int) -> np.ndarray:
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        lower, upper = self.spec.lower, self.spec.upper
        if self.wraps:
            return cv2.bitwise_or(
                cv2.inRange(hsv, (0, lower[1], lower[2]), (upper[0], upper[1], upper[2])),
                cv2.inRange(hsv, (lower[0], lower[1], lower[2]), (179, upper[1], upper[2])))
        return cv2.inRange(hsv, tuple(lower), tuple(upper))

    def coarse_mask(self, bgr: np.ndarray, x0: int, y0: int, scale: int) -> np.ndarray:
        return self.signal(bgr, x0, y0)


#: Step of the sparse grid on which the background detector measures a frame's
#: global brightness against the background [px].
GAIN_GRID_PX: int = 8

#: Relative brightness change below which the frame is used as it is [-].
GAIN_IGNORED: float = 0.002

#: Standard deviation of the smoothing that takes the light from the background image
#: [px]: wide enough to average the background's texture out, narrow enough to keep a
#: shadow's edge where it is.
LIGHT_SMOOTHING_PX: float = 2.0

#: Spread of the view's light (5th and 95th percentiles, relative to the median) beyond
#: which the detection threshold follows the light [-].
UNEVEN_LIGHT: float = 0.1

#: A pixel measures its coverage when its background differs from the load (under the
#: same light) by at least this fraction of the detection threshold [-]. Auto sets that
#: threshold to half the load's contrast, so a quarter of the contrast still measures
#: the coverage to the noise over a span of tens of grey levels.
COVERAGE_SPAN_FRACTION: float = 0.25


class BackgroundDetector(BlobDetector):
    """The load as what differs from the empty view, after the frame's global
    brightness (flicker, auto-exposure) is scaled to the background's."""

    def __init__(self, spec: BackgroundDetection) -> None:
        self.spec = spec
        self.min_contrast = 0.25   # of a coverage, 0..1
        if spec.background_image is not None:
            self.background = spec.background_image
            self.source = 'the learned background'
        elif spec.background_path:
            self.background = read_gray_image(spec.background_path, 'background')
            self.source = f'background image {spec.background_path!r}'
        else:
            raise SlungVisionError(
                'background detection needs background_path (an image of the empty view) '
                'or a learned background image')

        #: The light on the reference view: the background smoothed (float32).
        self.light = cv2.GaussianBlur(self.background.astype(np.float32), (0, 0),
                                      LIGHT_SMOOTHING_PX)
        self._typical_light = max(float(np.median(self.light)), 1.0)
        # A view lit evenly (to UNEVEN_LIGHT of its typical light) is thresholded as it is.
        spread = np.percentile(self.light, (5.0, 95.0)) / self._typical_light
        self._uneven_light = bool(spread[0] < 1.0 - UNEVEN_LIGHT or spread[1] > 1.0 + UNEVEN_LIGHT)
        self.gain = 1.0
        self._sparse_background: np.ndarray | None = None
        self._motion: CameraMotion | None = None

    def follow_camera(self, motion: CameraMotion | None) -> None:
        # The background is the reference view: each window is warped into the frame.
        self._motion = motion

    def begin_frame(self, image: np.ndarray) -> None:
        # Global brightness (flicker, auto-exposure): the median ratio of the frame to
        # the background on a sparse grid; the load covers too little of it to matter.
        if self._sparse_background is None:
            sparse = self.background[GAIN_GRID_PX // 2::GAIN_GRID_PX,
                                     GAIN_GRID_PX // 2::GAIN_GRID_PX].astype(np.float32)
            self._sparse_mask = sparse >= 20.0   # dark pixels give unstable ratios
            self._sparse_background = sparse[self._sparse_mask]
        grey = cv2.cvtColor(image[GAIN_GRID_PX // 2::GAIN_GRID_PX, GAIN_GRID_PX // 2::GAIN_GRID_PX],
                            cv2.COLOR_BGR2GRAY)
        if grey.shape != self._sparse_mask.shape or not self._sparse_background.size:
            self.gain = 1.0
            return
        self.gain = float(np.median(grey[self._sparse_mask] / self._sparse_background))

    def _normalised_grey(self, bgr: np.ndarray) -> np.ndarray:
        grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        if abs(self.gain - 1.0) < GAIN_IGNORED or self.gain <= 0.0:
            return grey
        return cv2.convertScaleAbs(grey, alpha=1.0 / self.gain)

    def _background(self, x0: int, y0: int, width: int, height: int,
                    reference: np.ndarray | None = None) -> np.ndarray:
        """The window at (x0, y0) of the reference view (the background image, or another
        image of the reference's geometry, such as its light), as the frame shows it."""
        image = self.background if reference is None else reference
        if self._motion is not None:
            # Frame pixel (x0 + x, y0 + y) shows reference pixel F (x0 + x, y0 + y, 1).
            matrix = self._motion.frame_to_reference.copy()
            matrix[:, 2] += matrix[:, :2] @ np.array([x0, y0], float)
            return cv2.warpAffine(image, matrix, (width, height),
                                  flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                  borderMode=cv2.BORDER_REPLICATE)
        background = image[y0:y0 + height, x0:x0 + width]
        if background.shape != (height, width):
            raise SlungVisionError(
                f'{self.source} is {self.background.shape[1]}x{self.background.shape[0]} px, '
                'smaller than the video')
        return background

    def coarse_mask(self, bgr: np.ndarray, x0: int, y0: int, scale: int) -> np.ndarray:
        height, width = bgr.shape[:2]
        background = self._background(x0, y0, width * scale, height * scale)
        if scale > 1:
            background = sample_grid(background, scale)
        difference = cv2.absdiff(self._normalised_grey(bgr), background)
        if not self._uneven_light:
            _, mask = cv2.threshold(difference, self.spec.difference_threshold, 255,
                                    cv2.THRESH_BINARY)
            return mask
        # Under a shadow the load's difference from the background shrinks with the
        # light: the threshold follows the light, relative to the view's typical light.
        light = self._background(x0, y0, width * scale, height * scale, self.light)
        if scale > 1:
            light = sample_grid(light, scale)
        level = light * np.float32(self.spec.difference_threshold / self._typical_light)
        return cv2.compare(difference.astype(np.float32), level, cv2.CMP_GT)

    def signal(self, bgr: np.ndarray, x0: int, y0: int) -> np.ndarray:
        return self._normalised_grey(bgr)

    def coverage(self, bgr: np.ndarray, signal: np.ndarray, x0: int, y0: int,
                 zones: np.ndarray) -> tuple[np.ndarray, float] | None:
        # Coverage from the compositing model I = B (1 - c) + L c: c = (B - I) / (B - L),
        # right whatever the background behind the load (the difference |I - B| alone
        # would weigh the load by it). The load's grey L is the median of its core, under
        # the core's light; elsewhere it is scaled by the light there, the background
        # smoothed (a static shadow or uneven lighting darkens the load as it darkens the
        # background; the smoothing leaves the light and removes the background's texture).
        gray = signal
        load = zone_medians(gray, zones)[1]
        if not math.isfinite(load):
            return None
        height, width = gray.shape
        background = self._background(x0, y0, width, height).astype(np.float32)
        light = self._background(x0, y0, width, height, self.light)
        core_light = float(np.median(light[zones == ZONE_CORE]))
        if core_light <= 0.0:
            return None
        span = background - np.float32(load / core_light) * light
        usable = np.abs(span) >= COVERAGE_SPAN_FRACTION * self.spec.difference_threshold
        weights = np.zeros(gray.shape, np.float32)
        np.divide(background - gray, span, out=weights, where=usable)
        np.clip(weights, 0.0, 1.0, out=weights)
        return weights, 1.0


class TemplateMatcher:
    """The template of a correlation search (:class:`TemplateDetection`).

    Attributes
    ----------
    spec : TemplateDetection
        The detection spec (``min_score``).
    image : numpy.ndarray
        The template as a grey uint8 image, the load's centre at its centre.
    """

    def __init__(self, spec: TemplateDetection) -> None:
        self.spec = spec
        self.image = read_gray_image(spec.template_path, 'template')


#: What :func:`make_detector` makes.
Detector = BlobDetector | TemplateMatcher


def make_detector(spec: Detection) -> Detector:
    """The detector of a detection spec."""
    if isinstance(spec, ThresholdDetection):
        return ThresholdDetector(spec)
    if isinstance(spec, HsvDetection):
        return HsvDetector(spec)
    if isinstance(spec, BackgroundDetection):
        return BackgroundDetector(spec)
    if isinstance(spec, TemplateDetection):
        return TemplateMatcher(spec)
    raise SlungVisionError(f'unknown detection {spec!r}')
