"""Where things move in a video: the records of ``detector: auto``'s survey.

Pure numpy/OpenCV; no rclpy. A :class:`MotionSurvey` holds frames spread over the
video, aligned to the first one when the camera moves, each compared with a
brightness-normalised median background (:func:`normalised_median`), and the moving
blobs found in each (:func:`moving_blobs`). ``slung_vision.autodetect.survey_motion``
makes one; ``autodetect.choose_detection`` looks in it for the blob that swings like a
pendulum. How it decides is in docs/vision.md ("How auto decides").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from slung_vision.tracking.config import EMPTY_VIEW_PERCENTILES
from slung_vision.tracking.imaging import disk
from slung_vision.video import Frame, percentile_stack

#: Opening of the survey's moving masks [survey px]: cuts a sling (as wide as a few
#: pixels once JPEG spreads its colour) off the load's blob.
SURVEY_OPENING_PX: int = 5

#: Frames sampled over the video for the survey [-].
SURVEY_FRAMES: int = 32

#: Least share of the sampled frames in which the pendulum-like blob must be seen [-].
MIN_SUPPORT_FRACTION: float = 0.25

#: Least rectangularity (area over minimum-area rectangle) of a moving blob [-]: a box,
#: even blurred, is above it; a sling or a streak is not.
MIN_RECTANGULARITY: float = 0.45

@dataclass(frozen=True)
class MovingBlob:
    """A blob that differs from the background in one sampled frame (full-size pixels)."""

    sample: int
    u_px: float
    v_px: float
    area_px: float
    rectangularity: float
    at_edge: bool = False


@dataclass
class MotionSurvey:
    """Where things move in a video, from frames spread over it.

    Attributes
    ----------
    frames : list of Frame
        The sampled frames (full size, BGR).
    gains : numpy.ndarray
        Each sample's global brightness relative to the background [-].
    noise_grey : float
        Robust scale of a frame's difference from the background [grey levels].
    threshold_grey : float
        The difference that counts as moving [grey levels].
    blobs : list of list of MovingBlob
        The moving blobs of each sample.
    greys : numpy.ndarray
        The samples in grey, scaled to the background's brightness, uint8 (n, h, w).
    differences : numpy.ndarray
        Each sample's difference from the background (largest over B, G, R), uint8, on
        the survey grid (full size / ``scale``).
    scale : int
        Step of the survey grid [px].
    polarity : str
        What sets the moving blobs apart: ``'dark'``, ``'bright'`` (grey) or
        ``'saturated'`` (colour).
    min_support_fraction : float
        Least share of the samples the pendulum must be seen in (see
        :data:`MIN_COLOURED_SUPPORT_FRACTION`) [-].
    """

    frames: list[Frame]
    gains: np.ndarray
    noise_grey: float
    threshold_grey: float
    blobs: list[list[MovingBlob]] = field(default_factory=list)
    greys: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0), np.uint8))
    differences: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0), np.uint8))
    scale: int = 1
    polarity: str = 'dark'
    min_support_fraction: float = MIN_SUPPORT_FRACTION
    _median: np.ndarray | None = field(default=None, repr=False)

    @property
    def background_grey(self) -> np.ndarray:
        """The median view (full size, grey uint8), computed when first asked."""
        if self._median is None:
            self._median = percentile_stack(self.greys, 50.0)
        return self._median

    def background_for(self, polarity: str) -> np.ndarray:
        """The empty view for a load of this polarity, grey uint8.

        The median holds the load where it stays more than half of the time (a swing
        narrower than about twice the load); a dark load only darkens a pixel, so the
        75th percentile is the background there (the 25th for a bright load), at the
        cost of a bias of about 0.7 noise standard deviations.
        """
        return percentile_stack(self.greys, EMPTY_VIEW_PERCENTILES[polarity])

    def motion_away_fraction(self, u_px: float, v_px: float, distance_px: float) -> float:
        """Share of the samples with a moving blob farther than ``distance_px`` from (u, v)."""
        if not self.blobs:
            return 0.0
        away = sum(any(math.hypot(b.u_px - u_px, b.v_px - v_px) > distance_px for b in blobs)
                   for blobs in self.blobs)
        return away / len(self.blobs)

    @property
    def moving_fraction(self) -> float:
        """Share of the samples with any moving blob [-]."""
        return sum(bool(b) for b in self.blobs) / len(self.blobs) if self.blobs else 0.0


def normalised_median(greys: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel median of grey frames after scaling each to a common global brightness.

    Each frame's gain is the median ratio of the frame to the running median (twice:
    a first median, then the gains against it), so a flicker or an auto-exposure step
    does not blur the background.

    Returns
    -------
    tuple
        (median as float32 (height, width), gains shape (n,)).
    """
    stack = np.stack([g.astype(np.float32) for g in greys])
    step = max(1, min(stack.shape[1:]) // 60)
    levels = np.median(stack[:, ::step, ::step].reshape(len(greys), -1), axis=1)
    gains = levels / max(float(np.median(levels)), 1e-6)
    for _ in range(2):
        median = np.median(stack / np.maximum(gains, 1e-6)[:, None, None], axis=0)
        sparse = median[::step, ::step]
        usable = sparse >= 20.0
        if not np.any(usable):
            break
        gains = np.array([float(np.median(frame[::step, ::step][usable] / sparse[usable]))
                          for frame in stack])
    median = np.median(stack / np.maximum(gains, 1e-6)[:, None, None], axis=0)
    return median.astype(np.float32), gains


def moving_blobs(index: int, moving: np.ndarray, min_area_px: float, scale: int
                  ) -> list[MovingBlob]:
    """The blobs of one sample's moving mask (survey grid), in full-size pixels."""
    height, width = moving.shape
    mask = cv2.morphologyEx(moving.astype(np.uint8) * 255, cv2.MORPH_OPEN, disk(SURVEY_OPENING_PX))
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8,
                                                                        ltype=cv2.CV_32S)
    found = []
    for label in range(1, count):
        area = float(stats[label, cv2.CC_STAT_AREA]) * scale * scale
        if area < min_area_px or area > 0.25 * width * height * scale * scale:
            continue
        x, y, w, h = (int(v) for v in stats[label, :4])
        contours, _ = cv2.findContours((labels[y:y + h, x:x + w] == label).astype(np.uint8),
                                       cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        (_, _), (side_a, side_b), _ = cv2.minAreaRect(max(contours, key=cv2.contourArea))
        rectangularity = min(1.0, stats[label, cv2.CC_STAT_AREA] / max(side_a * side_b, 1.0))
        if rectangularity >= MIN_RECTANGULARITY:
            at_edge = x <= 1 or y <= 1 or x + w >= width - 1 or y + h >= height - 1
            found.append(MovingBlob(index, (float(centroids[label, 0]) + 0.5) * scale - 0.5,
                                    (float(centroids[label, 1]) + 0.5) * scale - 0.5, area,
                                    rectangularity, at_edge))
    return found
