"""Small image computations the detectors and the tracker share (one helper each).

Pure numpy/OpenCV. Structuring elements, reading an image, the zone medians of a
blob's sub-window, the coarse sampling grid and its upsampling, connected components
and the sub-sample peak of a correlation.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError


def disk(diameter_px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (diameter_px, diameter_px))


def read_gray_image(path: str, what: str) -> np.ndarray:
    if not Path(path).is_file():
        raise SlungVisionError(f'{what} image {path!r} does not exist')
    image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if image is None or image.size == 0:
        raise SlungVisionError(f'{what} image {path!r} cannot be read as an image')
    return image


#: The 256 levels of a uint8 signal [grey levels].
LEVELS: np.ndarray = np.arange(256, dtype=np.float32)


#: Codes of the zones image of a blob's sub-window (see :func:`zone_medians`).
ZONE_RING, ZONE_REGION, ZONE_CORE = 1, 2, 3


def zone_medians(signal: np.ndarray, zones: np.ndarray) -> tuple[float, float]:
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
    return histogram_median(histogram[:, ZONE_RING]), histogram_median(histogram[:, ZONE_CORE])


def histogram_median(counts: np.ndarray) -> float:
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
    return 0.5 * float(low + high)


def sample_grid(image: np.ndarray, scale: int) -> np.ndarray:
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


def upsample(image: np.ndarray, scale: int) -> np.ndarray:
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
        words: np.ndarray = image.astype(word)
        return np.repeat((words * copies).view(np.uint8), scale, axis=0)
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def components(mask: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """8-connected components of a mask with their stats, as ``connectedComponentsWithStats``.

    Grana's algorithm, named: with this OpenCV the default one gathers the stats at
    about three times the cost (80 us instead of 28 on a 140x140 sub-window).
    """
    return cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_GRANA)


def parabola_peak(left: float, centre: float, right: float) -> float:
    """Sub-sample offset of the peak of a parabola through three samples, in [-0.5, 0.5]."""
    curvature = left - 2.0 * centre + right
    if curvature >= 0.0:
        return 0.0
    return float(np.clip(0.5 * (left - right) / curvature, -0.5, 0.5))
