"""What the tracker is told: the detection specs, :class:`TrackerConfig`, and what it
answers per frame, :class:`FrameMeasurement`.

Pure Python/numpy; every value is checked here, at the boundary, with a
:class:`~slung_vision.errors.SlungVisionError` naming it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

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
            raise SlungVisionError(
                f"threshold polarity={self.polarity!r}: expected 'dark' or 'bright'")
        check_range('threshold level', self.level, 0.0, 255.0)
        check_range('min_contrast', self.min_contrast, 0.0, 255.0)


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
            check_range(f'{name} hue', triple[0], 0, 179)
            check_range(f'{name} saturation', triple[1], 0, 255)
            check_range(f'{name} value', triple[2], 0, 255)
        if self.lower[1] > self.upper[1] or self.lower[2] > self.upper[2]:
            raise SlungVisionError(
                f'hsv lower={self.lower!r} is above upper={self.upper!r} in S or V')


#: The per-pixel percentile of sampled frames that is the empty view, by the load's
#: polarity: a dark load only darkens a pixel, so the 75th percentile is the background
#: wherever the load covers it in fewer than three quarters of the frames (the 25th for
#: a bright one); the median when the polarity is not known.
EMPTY_VIEW_PERCENTILES: dict[str, float] = {'dark': 75.0, 'bright': 25.0, 'either': 50.0}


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
    load_polarity : str
        ``dark`` or ``bright``: the load is darker (brighter) than its background, as
        ``auto`` finds it; ``either`` when not known. It chooses the percentile of the
        sampled frames a background learned from the video is
        (:attr:`empty_view_percentile`).

    Notes
    -----
    The signal is ``|frame - background|`` (graded, so the centroid is edge-aware as for
    a threshold). A model that learns the background while the video plays (MOG2) is not
    offered: a swinging load covers the same pixels again and again and soon becomes
    background itself.
    """

    background_path: str = ''
    background_image: np.ndarray | None = field(default=None, compare=False, repr=False)
    difference_threshold: float = 30.0
    load_polarity: str = 'either'

    def __post_init__(self) -> None:
        check_range('difference_threshold', self.difference_threshold, 1.0, 255.0)
        if self.load_polarity not in EMPTY_VIEW_PERCENTILES:
            raise SlungVisionError(f'load_polarity={self.load_polarity!r} must be one of '
                                   f'{", ".join(EMPTY_VIEW_PERCENTILES)}')
        image = self.background_image
        if image is not None and (not isinstance(image, np.ndarray) or image.dtype != np.uint8
                                  or image.ndim != 2):
            raise SlungVisionError('background_image must be a grey (height, width) uint8 array')

    @property
    def empty_view_percentile(self) -> float:
        """The percentile of sampled frames that is the empty view for this load [0..100]
        (:func:`slung_vision.video.learn_background`)."""
        return EMPTY_VIEW_PERCENTILES[self.load_polarity]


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
        check_range('template min_score', self.min_score, 1e-6, 1.0)


Detection = ThresholdDetection | HsvDetection | BackgroundDetection | TemplateDetection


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
    expected_radius_px : float
        Pivot-to-centroid distance when known [px] (``detector: auto`` measures it
        from the motion); 0 learns it at the first detection.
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
    roi: tuple[int, int, int, int] | None = None
    camera_view: str = 'axial'
    angle_sign: int = 1
    opening_px: int = 5
    edge_margin_px: int = 3
    min_area_px: float = 30.0
    max_area_px: float = 0.0
    expected_area_px: float = 0.0
    expected_radius_px: float = 0.0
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
        check_range('opening_px', self.opening_px, 0, 101)
        check_range('edge_margin_px', self.edge_margin_px, 0, 50)
        check_range('min_area_px', self.min_area_px, 1.0, 1e8)
        check_range('max_area_px', self.max_area_px, 0.0, 1e8)
        if self.max_area_px and self.max_area_px < self.min_area_px:
            raise SlungVisionError(
                f'max_area_px={self.max_area_px!r} is below min_area_px={self.min_area_px!r}')
        check_range('expected_area_px', self.expected_area_px, 0.0, 1e8)
        check_range('expected_radius_px', self.expected_radius_px, 0.0, 1e8)
        check_range('area_tolerance', self.area_tolerance, 1e-3, 10.0)
        check_range('shape_tolerance', self.shape_tolerance, 1e-3, 1.0)
        check_range('radius_tolerance', self.radius_tolerance, 0.0, 10.0)
        check_range('max_jump_px', self.max_jump_px, 0.0, 1e6)
        check_range('min_confidence', self.min_confidence, 0.0, 1.0)
        check_range('reference_update', self.reference_update, 0.0, 1.0)

    @property
    def axial(self) -> bool:
        """True for an axial camera (the angle is the swing angle), False for a side one."""
        return self.camera_view == 'axial'

    @property
    def pivot_known(self) -> bool:
        """True when the pivot pixel is given."""
        return math.isfinite(self.pivot_u_px)

    def with_pivot(self, pivot_u_px: float, pivot_v_px: float) -> TrackerConfig:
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
    occluded : bool
        The load was not found (the frame is lost) while the swing fitted to the
        frames before predicts it (:mod:`slung_vision.tracking.occlusion`).
    predicted_angle_rad : float
        That prediction of the view's angle [rad]: a model's, never a measurement;
        NaN unless occluded.
    """

    frame_index: int
    time_s: float
    swing_angle_rad: float
    trailing_angle_rad: float
    centroid_u_px: float
    centroid_v_px: float
    confidence: float
    area_px: float
    occluded: bool = False
    predicted_angle_rad: float = math.nan

    @property
    def lost(self) -> bool:
        """True when the load was not found in this frame."""
        return self.confidence <= 0.0

    def view_angle_rad(self, camera_view: str) -> float:
        """The angle this camera view measures: swing (axial) or trailing (side) [rad]."""
        return self.swing_angle_rad if camera_view == 'axial' else self.trailing_angle_rad

    @classmethod
    def lost_frame(cls, frame_index: int, time_s: float) -> FrameMeasurement:
        """The measurement of a frame where the load was not found."""
        nan = math.nan
        return cls(frame_index, time_s, nan, nan, nan, nan, 0.0, nan)


#: Column order of the CSV written by ``slung-track`` (``occluded`` 0/1 and
#: ``predicted_angle_rad`` since issue 24; a CSV written before lacks them).
MEASUREMENT_COLUMNS: tuple[str, ...] = (
    'frame_index', 'time_s', 'swing_angle_rad', 'trailing_angle_rad',
    'centroid_u_px', 'centroid_v_px', 'confidence', 'area_px', 'occluded',
    'predicted_angle_rad')

#: The columns a ``slung-track`` CSV has always had (the others are optional).
REQUIRED_MEASUREMENT_COLUMNS: tuple[str, ...] = MEASUREMENT_COLUMNS[:8]


def check_range(name: str, value: float, low: float, high: float) -> None:
    if not (isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)
            and low <= value <= high):
        raise SlungVisionError(f'{name}={value!r} must be a finite number in [{low}, {high}]')
