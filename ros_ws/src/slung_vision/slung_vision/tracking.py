"""Frame analysis: find the load in one video frame and measure its swing angle.

Pure numpy/OpenCV; no rclpy. The node (``nodes/vision_node.py``) and ``slung-track``
call :class:`FrameTracker` frame by frame, so both give the same numbers.

Method
------
1. *Detection* turns the frame (or a search window of it) into a foreground mask and a
   "signal" image that is high on the load: a dark or bright threshold (Otsu by
   default), an HSV colour range, the difference from an empty-view background
   (given, or learned as the median of frames spread over the video), or a template
   match.
2. A morphological *opening* of ``opening_px`` removes the sling line (and any other
   structure thinner than that) before the connected components are taken, so the
   thin sling cannot bias the centroid or join the load to a cable.
3. Each component is *gated*: area within ``[min_area_px, max_area_px]``, at least
   ``edge_margin_px + 1`` from the edge of the frame or region of interest (a blob cut
   by the edge would have a biased centroid),
   and, once the load has been seen, area and rectangularity consistent with the
   reference, distance from the pivot consistent with the sling, and near the position
   predicted from the last two frames. A hand or a distractor fails these gates.
4. The *sub-pixel centroid* is the first moment of the edge-aware weight
   ``clip((s - s_bg) / (s_load - s_bg), 0, 1)`` over the component dilated by
   ``edge_margin_px``, where ``s_bg`` and ``s_load`` are the medians of the signal on a
   ring around the blob and inside it. Partially covered (anti-aliased, motion-blurred)
   edge pixels thus count by their coverage.
5. The angle is ``atan2(du, dv)`` about the pivot pixel (u right, v down), times
   ``angle_sign``. A frame with no acceptable blob is *lost*: NaN angle and centroid,
   confidence 0; the next frame searches the whole region again (re-acquisition).

Confidence
----------
The product of five factors in [0, 1]: area consistency, rectangularity consistency,
contrast above ``min_contrast``, radius consistency (1 when a factor has no reference
yet) and isolation (how little of the ring around the blob, sling aside, is covered
like the load). A frame whose confidence is below ``min_confidence`` is lost.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional, Union

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError

CAMERA_VIEWS: tuple[str, ...] = ('axial', 'side')


@dataclass(frozen=True)
class ThresholdDetection:
    """Dark or bright blob by a grey-level threshold.

    Attributes
    ----------
    method : str
        ``'otsu'`` (the threshold is chosen per frame/window, so it follows lighting
        flicker) or ``'fixed'``.
    polarity : str
        ``'dark'`` (load darker than the background) or ``'bright'``.
    level : float
        Grey level of the fixed threshold, 0..255 (``method='fixed'`` only).
    min_contrast : float
        Least difference between the load and its surroundings, in grey levels; a
        frame with less is lost (Otsu splits pure noise too).
    """

    method: str = 'otsu'
    polarity: str = 'dark'
    level: float = 100.0
    min_contrast: float = 25.0

    def __post_init__(self) -> None:
        if self.method not in ('otsu', 'fixed'):
            raise SlungVisionError(f"threshold method={self.method!r}: expected 'otsu' or 'fixed'")
        if self.polarity not in ('dark', 'bright'):
            raise SlungVisionError(f"threshold polarity={self.polarity!r}: expected 'dark' or 'bright'")
        _check_range('threshold level', self.level, 0.0, 255.0)
        _check_range('min_contrast', self.min_contrast, 0.0, 255.0)


@dataclass(frozen=True)
class HsvDetection:
    """Coloured load by an HSV range (OpenCV's H in 0..179, S and V in 0..255).

    A range whose lower hue is above its upper hue wraps through red (e.g. 170..10).
    """

    lower: tuple[int, int, int] = (5, 120, 80)
    upper: tuple[int, int, int] = (25, 255, 255)

    def __post_init__(self) -> None:
        for name, triple in (('hsv lower', self.lower), ('hsv upper', self.upper)):
            if len(triple) != 3:
                raise SlungVisionError(f'{name}={triple!r} must have 3 values (H, S, V)')
            _check_range(f'{name} hue', triple[0], 0, 179)
            _check_range(f'{name} saturation', triple[1], 0, 255)
            _check_range(f'{name} value', triple[2], 0, 255)
        if self.lower[1] > self.upper[1] or self.lower[2] > self.upper[2]:
            raise SlungVisionError(
                f'hsv lower={self.lower!r} is above upper={self.upper!r} in S or V')


@dataclass(frozen=True)
class BackgroundDetection:
    """The load as what differs from an image of the empty view.

    Attributes
    ----------
    background_path : str
        An image file of the empty view (same size as the video).
    background_image : numpy.ndarray or None
        The empty view as a grey (height, width) uint8 array, instead of a file; see
        :func:`slung_vision.video.learn_background` for one learned from the video.
    difference_threshold : float
        Grey-level difference from the background that counts as the load [1..255].

    Notes
    -----
    The signal is ``|frame - background|`` (graded, so the centroid is edge-aware as for
    a threshold). A model that learns the background while the video plays (MOG2) is not
    offered: a swinging load covers the same pixels again and again and soon becomes
    background itself.
    """

    background_path: str = ''
    background_image: Optional[np.ndarray] = field(default=None, compare=False, repr=False)
    difference_threshold: float = 30.0

    def __post_init__(self) -> None:
        _check_range('difference_threshold', self.difference_threshold, 1.0, 255.0)
        image = self.background_image
        if image is not None and (not isinstance(image, np.ndarray) or image.dtype != np.uint8
                                  or image.ndim != 2):
            raise SlungVisionError('background_image must be a grey (height, width) uint8 array')


@dataclass(frozen=True)
class TemplateDetection:
    """The load found by normalised cross-correlation with a template image.

    Attributes
    ----------
    template_path : str
        Image of the load, cropped so that the load's centre is the image centre.
    min_score : float
        Least normalised correlation (TM_CCOEFF_NORMED) accepted, in (0, 1].
    """

    template_path: str = ''
    min_score: float = 0.6

    def __post_init__(self) -> None:
        if not self.template_path:
            raise SlungVisionError('template detection needs template_path (an image of the load)')
        _check_range('template min_score', self.min_score, 1e-6, 1.0)


Detection = Union[ThresholdDetection, HsvDetection, BackgroundDetection, TemplateDetection]


@dataclass(frozen=True)
class TrackerConfig:
    """Everything :class:`FrameTracker` needs. Pixel coordinates: u right, v down.

    Attributes
    ----------
    detection : Detection
        How the load is told from the background.
    pivot_u_px, pivot_v_px : float
        The sling pivot in the image [px]; NaN (both) when unknown, for calibration:
        the centroid is then measured but the angle is NaN.
    roi : tuple of int or None
        Region of interest ``(x, y, width, height)`` [px]; None for the whole frame.
    camera_view : str
        ``'axial'`` (looking along the tunnel axis: the angle is the swing angle) or
        ``'side'`` (looking across: the angle is the trailing angle).
    angle_sign : int
        +1 or -1: multiplies ``atan2(du, dv)``. +1 when image-right is tunnel +y (a
        camera looking upstream) or, for a side view, when image-right is downstream.
    opening_px : int
        Diameter of the opening that removes the sling and thin clutter [px]; must be
        wider than the sling and much smaller than the load. 0 or 1 disables it.
    edge_margin_px : int
        Dilation of the blob for the edge-aware centroid [px].
    min_area_px, max_area_px : float
        Area gate of a blob [px^2]; ``max_area_px = 0`` means no upper limit.
    expected_area_px : float
        Area of the load when known [px^2]; 0 learns it at the first detection.
    area_tolerance : float
        Relative area change accepted against the reference (0.25 = +-25%).
    shape_tolerance : float
        Rectangularity change accepted against the reference (area / min-area-rect).
    radius_tolerance : float
        Relative change of the pivot-to-centroid distance accepted (rigid sling);
        0 disables the gate (a flexible tether).
    max_jump_px : float
        Largest distance from the predicted position [px]; 0 = automatic
        (one load size plus twice the last frame's motion).
    min_confidence : float
        Frames below this confidence are lost, in [0, 1].
    reference_update : float
        Weight of a new confident measurement in the running reference area, radius and
        shape, in [0, 1].
    """

    detection: Detection = field(default_factory=ThresholdDetection)
    pivot_u_px: float = math.nan
    pivot_v_px: float = math.nan
    roi: Optional[tuple[int, int, int, int]] = None
    camera_view: str = 'axial'
    angle_sign: int = 1
    opening_px: int = 5
    edge_margin_px: int = 3
    min_area_px: float = 30.0
    max_area_px: float = 0.0
    expected_area_px: float = 0.0
    area_tolerance: float = 0.25
    shape_tolerance: float = 0.15
    radius_tolerance: float = 0.1
    max_jump_px: float = 0.0
    min_confidence: float = 0.3
    reference_update: float = 0.05

    def __post_init__(self) -> None:
        pivot_known = [math.isfinite(self.pivot_u_px), math.isfinite(self.pivot_v_px)]
        if pivot_known[0] != pivot_known[1]:
            raise SlungVisionError(
                f'pivot ({self.pivot_u_px!r}, {self.pivot_v_px!r}): give both pixel '
                'coordinates or neither')
        if self.roi is not None:
            if len(self.roi) != 4 or any(int(v) != v for v in self.roi):
                raise SlungVisionError(f'roi={self.roi!r} must be 4 integers (x, y, width, height)')
            if self.roi[0] < 0 or self.roi[1] < 0 or self.roi[2] <= 0 or self.roi[3] <= 0:
                raise SlungVisionError(
                    f'roi={self.roi!r}: x, y must be >= 0 and width, height > 0')
        if self.camera_view not in CAMERA_VIEWS:
            raise SlungVisionError(f"camera_view={self.camera_view!r}: expected 'axial' or 'side'")
        if self.angle_sign not in (1, -1):
            raise SlungVisionError(f'angle_sign={self.angle_sign!r} must be +1 or -1')
        _check_range('opening_px', self.opening_px, 0, 101)
        _check_range('edge_margin_px', self.edge_margin_px, 0, 50)
        _check_range('min_area_px', self.min_area_px, 1.0, 1e8)
        _check_range('max_area_px', self.max_area_px, 0.0, 1e8)
        if self.max_area_px and self.max_area_px < self.min_area_px:
            raise SlungVisionError(
                f'max_area_px={self.max_area_px!r} is below min_area_px={self.min_area_px!r}')
        _check_range('expected_area_px', self.expected_area_px, 0.0, 1e8)
        _check_range('area_tolerance', self.area_tolerance, 1e-3, 10.0)
        _check_range('shape_tolerance', self.shape_tolerance, 1e-3, 1.0)
        _check_range('radius_tolerance', self.radius_tolerance, 0.0, 10.0)
        _check_range('max_jump_px', self.max_jump_px, 0.0, 1e6)
        _check_range('min_confidence', self.min_confidence, 0.0, 1.0)
        _check_range('reference_update', self.reference_update, 0.0, 1.0)

    @property
    def pivot_known(self) -> bool:
        """True when the pivot pixel is given."""
        return math.isfinite(self.pivot_u_px)

    def with_pivot(self, pivot_u_px: float, pivot_v_px: float) -> 'TrackerConfig':
        """A copy with another pivot pixel."""
        return replace(self, pivot_u_px=float(pivot_u_px), pivot_v_px=float(pivot_v_px))


@dataclass(frozen=True)
class FrameMeasurement:
    """The tracker's answer for one frame (the fields of ``TrackedAngle``).

    Attributes
    ----------
    frame_index : int
        Index of the frame in the video [-].
    time_s : float
        Frame time [s].
    swing_angle_rad : float
        Swing angle (axial view), ``angle_sign * atan2(du, dv)`` [rad]; NaN when lost,
        when the pivot is unknown or in a side view.
    trailing_angle_rad : float
        Trailing angle (side view), same formula [rad]; NaN otherwise.
    centroid_u_px, centroid_v_px : float
        Sub-pixel centroid [px]; NaN when lost.
    confidence : float
        0 (lost) to 1 [-].
    area_px : float
        Coverage-weighted area of the blob [px^2]; NaN when lost.
    """

    frame_index: int
    time_s: float
    swing_angle_rad: float
    trailing_angle_rad: float
    centroid_u_px: float
    centroid_v_px: float
    confidence: float
    area_px: float

    @property
    def lost(self) -> bool:
        """True when the load was not found in this frame."""
        return self.confidence <= 0.0

    @classmethod
    def lost_frame(cls, frame_index: int, time_s: float) -> 'FrameMeasurement':
        """The measurement of a frame where the load was not found."""
        nan = math.nan
        return cls(frame_index, time_s, nan, nan, nan, nan, 0.0, nan)


#: Column order of the CSV written by ``slung-track``.
MEASUREMENT_COLUMNS: tuple[str, ...] = (
    'frame_index', 'time_s', 'swing_angle_rad', 'trailing_angle_rad',
    'centroid_u_px', 'centroid_v_px', 'confidence', 'area_px')


def _check_range(name: str, value: float, low: float, high: float) -> None:
    if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)
            and low <= value <= high):
        raise SlungVisionError(f'{name}={value!r} must be a finite number in [{low}, {high}]')


def _disk(diameter_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (diameter_px, diameter_px))


def _read_gray_image(path: str, what: str) -> np.ndarray:
    if not Path(path).is_file():
        raise SlungVisionError(f'{what} image {path!r} does not exist')
    image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if image is None or image.size == 0:
        raise SlungVisionError(f'{what} image {path!r} cannot be read as an image')
    return image


#: The 256 levels of a uint8 signal [grey levels].
_LEVELS: np.ndarray = np.arange(256, dtype=np.float32)


#: Codes of the zones image of a blob's sub-window (see :func:`_zone_medians`).
_ZONE_RING, _ZONE_REGION, _ZONE_CORE = 1, 2, 3


def _zone_medians(signal: np.ndarray, zones: np.ndarray) -> tuple[float, float]:
    """Medians of a signal on the ring around a blob and in the blob's core.

    Parameters
    ----------
    signal : numpy.ndarray
        uint8 image of a sub-window, shape (height, width).
    zones : numpy.ndarray
        uint8 image of the same shape: 0 outside, 1 ring, 2 region (blob and margin),
        3 core (the region's inside, where the load is uniform).

    Returns
    -------
    tuple of float
        Median of the ring and of the core (grey levels, as ``numpy.median``: the mean of
        the two middle values for an even count); NaN for an empty zone.
    """
    # One joint histogram (256 levels x 4 zones) instead of gathering each zone's pixels.
    histogram = cv2.calcHist([signal, zones], [0, 1], None, [256, 4], [0, 256, 0, 4])
    return _histogram_median(histogram[:, _ZONE_RING]), _histogram_median(histogram[:, _ZONE_CORE])


def _histogram_median(counts: np.ndarray) -> float:
    """Median of the values 0..255 counted by a histogram.

    Parameters
    ----------
    counts : numpy.ndarray
        float32 counts of the values 0..255, shape (256,).

    Returns
    -------
    float
        The median (the mean of the two middle values for an even count, as
        ``numpy.median``); NaN when the histogram is empty.
    """
    cumulative = counts.cumsum()   # float32 counts: exact below 2**24 pixels
    total = cumulative[-1]
    if total <= 0.0:
        return math.nan
    # The values of ranks (n - 1) // 2 and n // 2 (0-based) of the sorted sample.
    low, high = cumulative.searchsorted(((total - 1) // 2, total // 2), side='right').tolist()
    return 0.5 * (low + high)


def _sample_grid(image: np.ndarray, scale: int) -> np.ndarray:
    """Every ``scale``-th pixel of an image, at the centre of its block.

    Parameters
    ----------
    image : numpy.ndarray
        Image (or a view of one), shape (height, width) or (height, width, 3), both
        multiples of ``scale``.
    scale : int
        Step [px].

    Returns
    -------
    numpy.ndarray
        Shape (height / scale, width / scale[, 3]): ``image[s//2::s, s//2::s]``, made
        contiguous by a nearest-neighbour resize (whose samples are exactly these) at a
        third of the cost of copying the strided view.
    """
    height, width = image.shape[:2]
    return cv2.resize(image, (width // scale, height // scale),
                      interpolation=cv2.INTER_NEAREST_EXACT)


def _upsample(image: np.ndarray, scale: int) -> np.ndarray:
    """Nearest-neighbour upsampling: each pixel of a uint8 image becomes a block.

    Parameters
    ----------
    image : numpy.ndarray
        uint8 image, shape (height, width).
    scale : int
        Block side [px].

    Returns
    -------
    numpy.ndarray
        Shape (height * scale, width * scale), as ``cv2.resize`` with INTER_NEAREST.
    """
    if scale in (2, 4):
        # A byte times 0x0101 (0x01010101) fills a 2-byte (4-byte) word with copies of
        # itself: the columns repeated in one multiplication, 3x faster than cv2.resize.
        word = np.uint16 if scale == 2 else np.uint32
        copies = word(0x0101) if scale == 2 else word(0x01010101)
        return np.repeat((image.astype(word) * copies).view(np.uint8), scale, axis=0)
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def _components(mask: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """8-connected components of a mask with their stats, as ``connectedComponentsWithStats``.

    Grana's algorithm, named: with this OpenCV the default one gathers the stats at
    about three times the cost (80 us instead of 28 on a 140x140 sub-window).
    """
    return cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_GRANA)


@dataclass
class _Blob:
    u_px: float
    v_px: float
    area_px: float
    rectangularity: float
    contrast: float
    scale: int = 1
    isolation: float = 1.0


#: Fraction of the ring around a blob covered like the load at which the blob counts
#: as not isolated at all (confidence factor 0) [-].
_RING_TOUCH_FRACTION: float = 0.1


class _SignalDetector:
    """Base of the detectors that find the load as a blob (threshold, HSV, background).

    ``coarse_mask`` finds candidate blobs on the search window shrunk by the tracker's
    scale; ``signal`` and ``coverage`` measure the chosen blob at full resolution, on
    its own small sub-window only.
    """

    min_contrast = 1.0

    def coarse_mask(self, bgr: np.ndarray, x0: int, y0: int, scale: int) -> np.ndarray:
        """Mask (uint8 0/255) of a window at (x0, y0), given as every ``scale``-th pixel."""
        raise NotImplementedError

    def signal(self, bgr: np.ndarray, x0: int, y0: int) -> np.ndarray:
        """A full-resolution uint8 image of a sub-window at (x0, y0) that is high on the load."""
        raise NotImplementedError

    def coverage(self, bgr: np.ndarray, signal: np.ndarray, x0: int, y0: int,
                 zones: np.ndarray) -> Optional[tuple[np.ndarray, float]]:
        """Per-pixel coverage by the load (float32, 0..1) and the load's contrast, or None.

        ``clip((s - s_ring) / (s_core - s_ring), 0, 1)`` with the medians of the signal on
        the ring around the blob and in its core (``zones`` as in :func:`_zone_medians`).
        """
        background, load = _zone_medians(signal, zones)
        if not (math.isfinite(background) and math.isfinite(load)):
            return None
        contrast = load - background
        if contrast <= 0.0:
            return None
        # The signal is uint8: the coverage of each of its 256 levels, looked up per pixel.
        levels = _LEVELS - np.float32(background)
        levels *= np.float32(1.0 / contrast)
        np.maximum(levels, 0.0, out=levels)
        np.minimum(levels, 1.0, out=levels)
        return cv2.LUT(signal, levels), contrast


class _ThresholdDetector(_SignalDetector):
    def __init__(self, spec: ThresholdDetection) -> None:
        self.spec = spec
        self.flags = cv2.THRESH_BINARY | (cv2.THRESH_OTSU if spec.method == 'otsu' else 0)
        # The signal is high on the load for either polarity.
        self.level = spec.level if spec.polarity == 'bright' else 255.0 - spec.level
        self.min_contrast = spec.min_contrast

    def signal(self, bgr, x0, y0):
        gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        return gray if self.spec.polarity == 'bright' else cv2.bitwise_not(gray)

    def coarse_mask(self, bgr, x0, y0, scale):
        _, mask = cv2.threshold(self.signal(bgr, x0, y0), self.level, 255, self.flags)
        return mask


class _HsvDetector(_SignalDetector):
    def __init__(self, spec: HsvDetection) -> None:
        self.spec = spec
        self.wraps = spec.lower[0] > spec.upper[0]

    def signal(self, bgr, x0, y0):
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        lower, upper = self.spec.lower, self.spec.upper
        if self.wraps:
            return cv2.bitwise_or(
                cv2.inRange(hsv, (0, lower[1], lower[2]), (upper[0], upper[1], upper[2])),
                cv2.inRange(hsv, (lower[0], lower[1], lower[2]), (179, upper[1], upper[2])))
        return cv2.inRange(hsv, tuple(lower), tuple(upper))

    def coarse_mask(self, bgr, x0, y0, scale):
        return self.signal(bgr, x0, y0)


class _BackgroundDetector(_SignalDetector):
    def __init__(self, spec: BackgroundDetection) -> None:
        self.spec = spec
        self.min_contrast = 0.25   # of a coverage, 0..1
        if spec.background_image is not None:
            self.background = spec.background_image
            self.source = 'the learned background'
        elif spec.background_path:
            self.background = _read_gray_image(spec.background_path, 'background')
            self.source = f'background image {spec.background_path!r}'
        else:
            raise SlungVisionError(
                'background detection needs background_path (an image of the empty view) '
                'or a learned background image')

    def _background(self, x0: int, y0: int, width: int, height: int) -> np.ndarray:
        background = self.background[y0:y0 + height, x0:x0 + width]
        if background.shape != (height, width):
            raise SlungVisionError(
                f'{self.source} is {self.background.shape[1]}x{self.background.shape[0]} px, '
                'smaller than the video')
        return background

    def coarse_mask(self, bgr, x0, y0, scale):
        height, width = bgr.shape[:2]
        background = self._background(x0, y0, width * scale, height * scale)
        if scale > 1:
            background = _sample_grid(background, scale)
        difference = cv2.absdiff(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY), background)
        _, mask = cv2.threshold(difference, self.spec.difference_threshold, 255, cv2.THRESH_BINARY)
        return mask

    def signal(self, bgr, x0, y0):
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)

    def coverage(self, bgr, signal, x0, y0, zones):
        # Coverage from the compositing model I = B (1 - c) + L c, with the load's grey L
        # the median of its core: c = (B - I) / (B - L), right whatever the background
        # behind the load (the difference |I - B| alone would weigh the load by it).
        gray = signal
        load = _zone_medians(gray, zones)[1]
        if not math.isfinite(load):
            return None
        background = self._background(x0, y0, gray.shape[1], gray.shape[0]).astype(np.float32)
        span = background - np.float32(load)
        usable = np.abs(span) >= self.spec.difference_threshold
        weights = np.zeros(gray.shape, np.float32)
        np.divide(background - gray, span, out=weights, where=usable)
        np.clip(weights, 0.0, 1.0, out=weights)
        return weights, 1.0


def _make_detector(spec: Detection) -> tuple[Optional[_SignalDetector], Optional[np.ndarray]]:
    """The blob detector of a detection spec, or the template image (template matching)."""
    if isinstance(spec, ThresholdDetection):
        return _ThresholdDetector(spec), None
    if isinstance(spec, HsvDetection):
        return _HsvDetector(spec), None
    if isinstance(spec, BackgroundDetection):
        return _BackgroundDetector(spec), None
    if isinstance(spec, TemplateDetection):
        return None, _read_gray_image(spec.template_path, 'template')
    raise SlungVisionError(f'unknown detection {spec!r}')


class FrameTracker:
    """Track the load through the frames of one video, one frame at a time.

    Parameters
    ----------
    config : TrackerConfig
        Detection, geometry and gates.

    Notes
    -----
    The tracker keeps state between frames (reference area, radius and shape, the last
    positions), so one instance follows one video from its first frame.
    """

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self._detector, self._template = _make_detector(config.detection)
        self._kernels: dict[tuple[str, int], Optional[np.ndarray]] = {}
        self.reference_area_px: float = config.expected_area_px or math.nan
        self.reference_radius_px: float = math.nan
        self.reference_rectangularity: float = math.nan
        self._reference_scale = 0
        self._history: list[tuple[float, float]] = []   # last good (u, v), consecutive
        self._frame_size: Optional[tuple[int, int]] = None
        self._region: tuple[int, int, int, int] = (0, 0, 0, 0)

    # -- public -------------------------------------------------------------------

    def reconfigure(self, config: TrackerConfig) -> None:
        """Change the thresholds and gates while tracking; the track and references stay.

        Structural settings (detector kind, opening, margin, region) must not change.
        """
        old = self.config
        structural = ('opening_px', 'edge_margin_px', 'roi', 'camera_view')
        if type(config.detection) is not type(old.detection) \
                or any(getattr(config, name) != getattr(old, name) for name in structural):
            raise SlungVisionError('only thresholds and gates can change while tracking')
        if config.detection != old.detection:
            self._detector, self._template = _make_detector(config.detection)
        self.config = config

    def analyse(self, image: np.ndarray, frame_index: int = 0,
                time_s: float = math.nan) -> FrameMeasurement:
        """Measure the load in one frame.

        Parameters
        ----------
        image : numpy.ndarray
            BGR frame, shape (height, width, 3), uint8 (a grey (height, width) frame is
            accepted too).
        frame_index : int
            Index of the frame [-].
        time_s : float
            Time of the frame [s].

        Returns
        -------
        FrameMeasurement
            NaN angle and centroid and confidence 0 when the load is not found.
        """
        image = self._check_frame(image)
        blob, confidence = self._find(image)
        if blob is None or confidence < self.config.min_confidence:
            self._history.clear()
            return FrameMeasurement.lost_frame(frame_index, time_s)
        self._history = (self._history + [(blob.u_px, blob.v_px)])[-2:]
        self._update_reference(blob, confidence)
        angle = self._angle(blob.u_px, blob.v_px)
        axial = self.config.camera_view == 'axial'
        return FrameMeasurement(
            frame_index=frame_index, time_s=time_s,
            swing_angle_rad=angle if axial else math.nan,
            trailing_angle_rad=math.nan if axial else angle,
            centroid_u_px=blob.u_px, centroid_v_px=blob.v_px,
            confidence=float(confidence), area_px=blob.area_px)

    # -- geometry -----------------------------------------------------------------

    def _angle(self, u_px: float, v_px: float) -> float:
        if not self.config.pivot_known:
            return math.nan
        return self.config.angle_sign * math.atan2(u_px - self.config.pivot_u_px,
                                                   v_px - self.config.pivot_v_px)

    def _radius(self, u_px: float, v_px: float) -> float:
        if not self.config.pivot_known:
            return math.nan
        return math.hypot(u_px - self.config.pivot_u_px, v_px - self.config.pivot_v_px)

    def _check_frame(self, image: np.ndarray) -> np.ndarray:
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3):
            raise SlungVisionError(
                f'frame must be a uint8 image array, got {type(image).__name__} '
                f'{getattr(image, "dtype", "")} {getattr(image, "shape", "")}')
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        height, width = image.shape[:2]
        if self._frame_size is None:
            self._frame_size = (width, height)
            self._region = self._clip_region(width, height)
        elif self._frame_size != (width, height):
            raise SlungVisionError(
                f'frame {width}x{height} px differs from the first frame '
                f'{self._frame_size[0]}x{self._frame_size[1]} px')
        return image

    def _clip_region(self, width: int, height: int) -> tuple[int, int, int, int]:
        if self.config.roi is None:
            return 0, 0, width, height
        x, y, w, h = (int(v) for v in self.config.roi)
        if x + w > width or y + h > height:
            raise SlungVisionError(
                f'roi={self.config.roi!r} reaches outside the {width}x{height} px frame')
        return x, y, x + w, y + h

    def _search_window(self) -> tuple[int, int, int, int]:
        """The window to search first: around the prediction when tracking, else the region."""
        x0, y0, x1, y1 = self._region
        if not self._history or not math.isfinite(self.reference_area_px):
            return self._region
        u, v = self._predict()
        size = math.sqrt(self.reference_area_px)
        motion = 0.0
        if len(self._history) == 2:
            motion = math.hypot(self._history[1][0] - self._history[0][0],
                                self._history[1][1] - self._history[0][1])
        # Half a diagonal holds the blob about its centre; the motion covers the
        # prediction's error (its acceleration), the margin the edge-aware centroid.
        half = int(math.ceil(0.75 * size + 2.0 * motion + self.config.edge_margin_px + 8))
        return (max(x0, int(u) - half), max(y0, int(v) - half),
                min(x1, int(u) + half + 1), min(y1, int(v) + half + 1))

    def _predict(self) -> tuple[float, float]:
        if len(self._history) == 2:
            (u0, v0), (u1, v1) = self._history
            return 2.0 * u1 - u0, 2.0 * v1 - v0
        return self._history[-1]

    # -- search -------------------------------------------------------------------

    def _find(self, image: np.ndarray) -> tuple[Optional[_Blob], float]:
        window = self._search_window()
        found = self._find_in(image, window, window != self._region)
        if found[0] is None and window != self._region:
            # Lost in the window (or cut by its edge): search the whole region again.
            self._history.clear()
            found = self._find_in(image, self._region, False)
        return found

    def _scale(self) -> int:
        """Shrink factor of the candidate search: the measurement is always at full size.

        About 24 px of the load's size per coarse pixel, at most 4; before the load has
        been seen, from the frame size.
        """
        if math.isfinite(self.reference_area_px):
            return int(min(4, max(1, math.sqrt(self.reference_area_px) // 24)))
        width, height = self._frame_size
        return int(min(4, max(1, min(width, height) // 240)))

    def _kernel(self, kind: str, scale: int) -> Optional[np.ndarray]:
        """Structuring elements on the coarse grid of ``scale`` (cached)."""
        key = (kind, scale)
        if key not in self._kernels:
            # The margin in coarse pixels, plus one for the nearest-neighbour upsampling.
            margin = self.config.edge_margin_px if scale == 1 \
                else int(math.ceil(self.config.edge_margin_px / scale)) + 1
            if kind == 'open':
                opening = self.config.opening_px
                diameter = 0 if opening <= 1 else max(3, int(round(opening / scale)) | 1)
                self._kernels[key] = _disk(diameter) if diameter else None
            elif kind == 'region':
                self._kernels[key] = _disk(2 * margin + 1)
            elif kind == 'ring':
                # Holds the region's disk (the zones are nested; see _measure).
                width = 3 if scale == 1 else 2
                self._kernels[key] = np.maximum(_disk(2 * (margin + width) + 1),
                                                np.pad(_disk(2 * margin + 1), width))
            else:   # 'core' and 'thin'
                self._kernels[key] = _disk(3)
        return self._kernels[key]

    def _find_in(self, image: np.ndarray, window: tuple[int, int, int, int],
                 is_subwindow: bool) -> tuple[Optional[_Blob], float]:
        if self._template is not None:
            return self._find_template(image, window)
        scale = self._scale()
        x0, y0, x1, y1 = window
        # Whole coarse pixels only.
        x1 = x0 + (x1 - x0) // scale * scale
        y1 = y0 + (y1 - y0) // scale * scale
        if x1 - x0 < 4 * scale or y1 - y0 < 4 * scale:
            return None, 0.0
        # Every scale-th pixel (at the centre of its block): this grid only tells the
        # blobs apart; the measurement is at full size. Sampling is 4x cheaper than
        # area averaging and the load's contrast does not need the averaging.
        bgr = _sample_grid(image[y0:y1, x0:x1], scale) if scale > 1 else image[y0:y1, x0:x1]
        mask = self._detector.coarse_mask(bgr, x0, y0, scale)
        opening = self._kernel('open', scale)
        if opening is not None:
            # Cut the sling and thin clutter off the blobs before they are told apart.
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, opening)
        count, labels, stats, _ = _components(mask)
        height_c, width_c = mask.shape
        edge = int(math.ceil((self.config.edge_margin_px + 1) / scale)) + (1 if scale > 1 else 0)
        best: Optional[_Blob] = None
        best_confidence = 0.0
        best_cost = math.inf
        for label in range(1, count):
            left, top, width, height, area = stats[label].tolist()
            if not self._area_possible(area * scale * scale):
                continue
            # The edge-aware centroid needs the blob and its margin inside the window.
            if left < edge or top < edge or left + width > width_c - edge \
                    or top + height > height_c - edge:
                if is_subwindow:
                    return None, 0.0   # at the search window's edge: look at the whole region
                continue               # at the frame's or region's edge: maybe cut, not measurable
            blob = self._measure(image, labels, label, (left, top, width, height, area),
                                 x0, y0, scale)
            if blob is None:
                continue
            confidence, cost = self._score(blob, self._detector.min_contrast)
            if confidence > 0.0 and cost < best_cost:
                best, best_confidence, best_cost = blob, confidence, cost
        return best, best_confidence

    def _area_possible(self, area: float) -> bool:
        config = self.config
        if area < 0.5 * config.min_area_px:
            return False
        if config.max_area_px and area > 2.0 * config.max_area_px:
            return False
        if math.isfinite(self.reference_area_px):
            # The opened binary area is within a wide factor of the weighted area.
            ratio = area / self.reference_area_px
            if not 0.5 / (1.0 + config.area_tolerance) < ratio < 2.0 * (1.0 + config.area_tolerance):
                return False
        return True

    def _measure(self, image: np.ndarray, labels: np.ndarray, label: int,
                 box: tuple[int, int, int, int, int], x0: int, y0: int, scale: int
                 ) -> Optional[_Blob]:
        """Measure one coarse component at full resolution, on its own sub-window.

        Parameters
        ----------
        image : numpy.ndarray
            The BGR frame, shape (height, width, 3).
        labels : numpy.ndarray
            int32 component labels of the search window's coarse grid.
        label : int
            The component's label.
        box : tuple of int
            The component's (left, top, width, height, area) on the coarse grid
            [coarse px, coarse px^2].
        x0, y0 : int
            The search window's top-left corner in the frame [px].
        scale : int
            The coarse grid's step [px].
        """
        left, top, width, height, area = box
        pad = int(math.ceil((self.config.edge_margin_px + scale + 4) / scale))
        height_c, width_c = labels.shape
        cx0, cy0 = max(0, left - pad), max(0, top - pad)
        cx1, cy1 = min(width_c, left + width + pad), min(height_c, top + height + pad)
        component_c = (labels[cy0:cy1, cx0:cx1] == label).view(np.uint8)
        contours, _ = cv2.findContours(component_c, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        contour = max(contours, key=cv2.contourArea)
        (_, _), (side_a, side_b), _ = cv2.minAreaRect(contour)
        # The sub-window holds the whole component: its area is the component's.
        rectangularity = min(1.0, area / max(side_a * side_b, 1.0))
        # Ring, region (component + margin) and core on the coarse grid. They are nested
        # (the ring's disk holds the region's), so their 0/1 masks add up to the zone
        # codes 1 (ring), 2 (region), 3 (core); one nearest-neighbour upsampling brings
        # them to full size.
        core_c = cv2.erode(component_c, self._kernel('core', scale))
        if not cv2.countNonZero(core_c):
            core_c = component_c
        zones = cv2.dilate(component_c, self._kernel('ring', scale))
        zones += cv2.dilate(component_c, self._kernel('region', scale))
        zones += core_c
        if scale > 1:
            zones = _upsample(zones, scale)
        fx0, fy0 = x0 + cx0 * scale, y0 + cy0 * scale
        sub_height, sub_width = zones.shape
        bgr = image[fy0:fy0 + sub_height, fx0:fx0 + sub_width]
        signal = self._detector.signal(bgr, fx0, fy0)
        result = self._detector.coverage(bgr, signal, fx0, fy0, zones)
        if result is None:
            return None
        coverage, contrast = result
        half = cv2.compare(coverage, 0.5, cv2.CMP_GT)   # covered more than half, 0/255
        region = cv2.compare(zones, _ZONE_REGION, cv2.CMP_GE)
        ring = cv2.compare(zones, _ZONE_RING, cv2.CMP_EQ)
        removed = self._sling_stub(half)
        if removed is not None:
            # Keep the sling's stub (and its anti-aliased fringe) out of the centroid: it
            # joins one side of the box only, so it would pull the centroid toward the pivot.
            region = cv2.subtract(region, removed)
            ring = cv2.subtract(ring, removed)
        # Isolation: something as dark (bright, coloured) as the load on the ring around
        # it, beyond the sling's crossing, may also reach into the region and bias the
        # centroid (a hand closing in): it lowers the confidence.
        ring_count = cv2.countNonZero(ring)
        touched = cv2.countNonZero(cv2.bitwise_and(half, ring)) / ring_count if ring_count else 0.0
        isolation = max(0.0, 1.0 - touched / _RING_TOUCH_FRACTION)
        # The coverage on the region, zero elsewhere (copyTo zero-fills a new array).
        moments = cv2.moments(cv2.copyTo(coverage, region))
        if moments['m00'] <= 0.0:
            return None
        return _Blob(u_px=fx0 + moments['m10'] / moments['m00'],
                     v_px=fy0 + moments['m01'] / moments['m00'],
                     area_px=float(moments['m00']), rectangularity=rectangularity,
                     contrast=contrast, scale=scale, isolation=isolation)

    def _sling_stub(self, half: np.ndarray) -> Optional[np.ndarray]:
        """Mask (0/255, dilated by the anti-aliased fringe) of what an opening at full size
        cuts off the half-covered pixels ``half`` (0/255) and that runs out of the
        sub-window or is large: the sling. The slivers the opening cuts off the corners
        stay in, since they are symmetric about the centre."""
        opening = self.config.opening_px
        if opening <= 1:
            return None
        thin = cv2.subtract(half, cv2.morphologyEx(half, cv2.MORPH_OPEN, self._kernel('open', 1)))
        sub_h, sub_w = thin.shape
        # Most frames have only small pieces clear of the edge (corner slivers, noise). A
        # piece has at most its box's pixels, so the boxes of the pieces' outer contours
        # tell that at a third of the cost of labelling the pixels.
        contours, _ = cv2.findContours(thin, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if not any(w * h > 2 * opening or x == 0 or y == 0 or x + w == sub_w or y + h == sub_h
                   for x, y, w, h in map(cv2.boundingRect, contours)):
            return None
        _, piece_labels, piece_stats, _ = _components(thin)
        removed = None
        for piece, (x, y, w, h, area) in enumerate(piece_stats.tolist()[1:], start=1):
            if area > 2 * opening or x == 0 or y == 0 or x + w == sub_w or y + h == sub_h:
                if removed is None:
                    removed = np.zeros_like(thin)
                # Within the piece's box only: the pieces are few and small.
                box = (slice(y, y + h), slice(x, x + w))
                removed[box][piece_labels[box] == piece] = 255
        return None if removed is None else cv2.dilate(removed, self._kernel('thin', 1))

    def _find_template(self, image: np.ndarray, window: tuple[int, int, int, int]
                       ) -> tuple[Optional[_Blob], float]:
        template = self._template
        t_height, t_width = template.shape
        x0, y0, x1, y1 = window
        # The window must hold the template wherever its centre may be.
        x0, y0 = max(0, x0 - t_width // 2), max(0, y0 - t_height // 2)
        x1 = min(image.shape[1], x1 + t_width // 2)
        y1 = min(image.shape[0], y1 + t_height // 2)
        if x1 - x0 < t_width + 2 or y1 - y0 < t_height + 2:
            return None, 0.0
        gray = cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
        scores = cv2.matchTemplate(gray, template, cv2.TM_CCOEFF_NORMED)
        _, score, _, (px, py) = cv2.minMaxLoc(scores)
        spec: TemplateDetection = self.config.detection
        if not math.isfinite(score) or score < spec.min_score:
            return None, 0.0
        if px in (0, scores.shape[1] - 1) or py in (0, scores.shape[0] - 1):
            return None, 0.0   # best match at the edge: the load may be cut off
        du = _parabola_peak(scores[py, px - 1], scores[py, px], scores[py, px + 1])
        dv = _parabola_peak(scores[py - 1, px], scores[py, px], scores[py + 1, px])
        blob = _Blob(u_px=x0 + px + du + 0.5 * (t_width - 1),
                     v_px=y0 + py + dv + 0.5 * (t_height - 1),
                     area_px=float(t_width * t_height), rectangularity=1.0, contrast=math.inf)
        confidence = float(score) * self._radius_factor(blob)
        if self._history and self._jump_px(blob) > self._max_jump_px():
            return None, 0.0
        return blob, confidence

    # -- gates and confidence -----------------------------------------------------

    def _max_jump_px(self) -> float:
        if self.config.max_jump_px > 0.0:
            return self.config.max_jump_px
        motion = 0.0
        if len(self._history) == 2:
            motion = math.hypot(self._history[1][0] - self._history[0][0],
                                self._history[1][1] - self._history[0][1])
        size = math.sqrt(self.reference_area_px) if math.isfinite(self.reference_area_px) else 20.0
        return size + 2.0 * motion + 3.0

    def _jump_px(self, blob: _Blob) -> float:
        u, v = self._predict()
        return math.hypot(blob.u_px - u, blob.v_px - v)

    def _radius_factor(self, blob: _Blob) -> float:
        tolerance = self.config.radius_tolerance
        if tolerance <= 0.0 or not math.isfinite(self.reference_radius_px):
            return 1.0
        change = abs(self._radius(blob.u_px, blob.v_px) / self.reference_radius_px - 1.0)
        return max(0.0, 1.0 - (change / tolerance) ** 2)

    def _score(self, blob: _Blob, min_contrast: float) -> tuple[float, float]:
        """Confidence of a candidate and a cost to rank candidates (lower is better)."""
        config = self.config
        if blob.area_px < config.min_area_px or (config.max_area_px and blob.area_px > config.max_area_px):
            return 0.0, math.inf
        factors = []
        if math.isfinite(self.reference_area_px):
            change = abs(math.log(blob.area_px / self.reference_area_px)) \
                / math.log1p(config.area_tolerance)
            factors.append(1.0 - change ** 2)
        if math.isfinite(self.reference_rectangularity) and blob.scale == self._reference_scale:
            change = abs(blob.rectangularity - self.reference_rectangularity) / config.shape_tolerance
            factors.append(1.0 - change ** 2)
        factors.append(min(1.0, (blob.contrast - min_contrast) / max(min_contrast, 1e-9)))
        factors.append(self._radius_factor(blob))
        factors.append(blob.isolation)
        confidence = math.prod(min(1.0, max(0.0, factor)) for factor in factors)
        if min(factors) <= 0.0:
            return 0.0, math.inf
        if self._history:
            jump = self._jump_px(blob)
            if jump > self._max_jump_px():
                return 0.0, math.inf
            return confidence, jump
        # Acquisition: the strongest contrast (clutter is rarely as dark or as bright as
        # the load), then the largest.
        return confidence, -confidence * min(blob.contrast, 1e6) - 1e-9 * blob.area_px

    def _update_reference(self, blob: _Blob, confidence: float) -> None:
        weight = self.config.reference_update
        radius = self._radius(blob.u_px, blob.v_px)
        if blob.scale != self._reference_scale:
            # Rectangularity is measured on the coarse grid: a new grid, a new reference.
            self.reference_rectangularity = blob.rectangularity
            self._reference_scale = blob.scale
        if not math.isfinite(self.reference_area_px):
            self.reference_area_px = blob.area_px
            self.reference_radius_px = radius
            return
        if not math.isfinite(self.reference_radius_px):
            self.reference_radius_px = radius
        if confidence < 0.5:
            return  # only confident frames move the reference
        self.reference_area_px += weight * (blob.area_px - self.reference_area_px)
        self.reference_rectangularity += weight * (blob.rectangularity - self.reference_rectangularity)
        if math.isfinite(radius):
            self.reference_radius_px += weight * (radius - self.reference_radius_px)


def _parabola_peak(left: float, centre: float, right: float) -> float:
    """Sub-sample offset of the peak of a parabola through three samples, in [-0.5, 0.5]."""
    curvature = left - 2.0 * centre + right
    if curvature >= 0.0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))


def annotate(image: np.ndarray, measurement: FrameMeasurement, config: TrackerConfig) -> np.ndarray:
    """Draw the pivot, the centroid, the sling direction and the angle on a copy of a frame.

    Parameters
    ----------
    image : numpy.ndarray
        BGR frame, uint8.
    measurement : FrameMeasurement
        The frame's measurement.
    config : TrackerConfig
        For the pivot and the region of interest.

    Returns
    -------
    numpy.ndarray
        The annotated copy.
    """
    out = image.copy()
    if config.roi is not None:
        x, y, w, h = config.roi
        cv2.rectangle(out, (x, y), (x + w - 1, y + h - 1), (255, 200, 0), 1)
    pivot = None
    if config.pivot_known:
        pivot = (int(round(config.pivot_u_px)), int(round(config.pivot_v_px)))
        cv2.drawMarker(out, pivot, (255, 0, 255), cv2.MARKER_CROSS, 12, 1)
    if measurement.lost:
        cv2.putText(out, f'#{measurement.frame_index} LOST', (8, 20), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (0, 0, 255), 1, cv2.LINE_AA)
        return out
    centre = (int(round(measurement.centroid_u_px)), int(round(measurement.centroid_v_px)))
    if pivot is not None:
        cv2.line(out, pivot, centre, (0, 200, 0), 1, cv2.LINE_AA)
    cv2.drawMarker(out, centre, (0, 255, 0), cv2.MARKER_CROSS, 10, 1)
    angle = measurement.swing_angle_rad if config.camera_view == 'axial' \
        else measurement.trailing_angle_rad
    cv2.putText(out, f'#{measurement.frame_index} {math.degrees(angle):+.2f} deg '
                f'c={measurement.confidence:.2f}', (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (0, 160, 0), 1, cv2.LINE_AA)
    return out
