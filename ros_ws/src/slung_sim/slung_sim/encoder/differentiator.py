"""Rates from sampled angles: a centred local-polynomial (Savitzky-Golay) fit.

Sample ``i`` gets the slope at its own time of the least-squares polynomial of degree
``order`` through the ``2 half_width + 1`` samples centred on it, fitted on the
samples' actual times (so jitter and a missing sample do not bias it; on a uniform
grid this is exactly the Savitzky-Golay derivative filter). Its **delay** is therefore
``half_width`` samples: sample ``i`` is given out when sample ``i + half_width``
arrives (5 ms with the default 11-sample window at 1 kHz). The state given out
describes sample ``i``'s own instant, so angle, rate and stamp agree; it is just
``half_width`` samples old when published.

After a reset (start, a gap, a device restart) the first ``half_width`` samples are
fitted on a window cut short on the left, and :meth:`flush` gives out the last
``half_width`` with windows cut short on the right, so every sample is given out once,
in order. A window of one sample has no rate (NaN).

Accuracy (``docs/nodes.md``): for a quantisation step ``q`` (uniform error of variance
``q^2 / 12``) the rate noise is ``q / sqrt(12) * ||w||``, with ``w`` the derivative
weights (:func:`derivative_weights`; ``||w|| = 1 / (dt sqrt(sum k^2))`` on a full
uniform window, 0.0953 / dt for 11 samples); the bias of degree 2 is
``theta''' dt^2 sum k^4 / (6 sum k^2)``.
"""
from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple, cast

import numpy as np

from slung_sim.errors import SlungSimError

#: Windows whose weights are kept [-].
_WEIGHT_CACHE_SIZE: int = 256


class DifferentiatedSample(NamedTuple):
    """One sample with its rate.

    Attributes
    ----------
    sample_index : int
        The sample's index in the stream since the start [-].
    time_s : float
        Its time, on the clock the samples were given on [s].
    value : float
        Its value, as given (not smoothed) [unit].
    rate : float
        d value / d time at its time [unit/s]; NaN from a window of one sample.
    window : int
        Samples in the window that gave the rate [-].
    """

    sample_index: int
    time_s: float
    value: float
    rate: float
    window: int


def derivative_weights(offsets_s: np.ndarray, order: int) -> np.ndarray:
    """Weights ``w`` with ``rate = w . values`` for samples at ``offsets_s`` from the
    evaluation time, for a least-squares polynomial of degree ``order`` (at most the
    number of samples less one). Shape (m,) [1/s]."""
    offsets = np.asarray(offsets_s, dtype=np.float64)
    degree = min(order, offsets.size - 1)
    if degree < 1:
        return np.full(offsets.size, math.nan)
    scale = float(np.max(np.abs(offsets))) or 1.0
    vandermonde = np.vander(offsets / scale, degree + 1, increasing=True)
    return cast(np.ndarray, np.linalg.pinv(vandermonde)[1] / scale)


class LocalPolynomialDifferentiator:
    """The centred local-polynomial rate of each sample; see the module docstring.

    Parameters
    ----------
    half_width : int
        Samples each side of the centre; the window is ``2 half_width + 1`` [-].
    order : int
        Degree of the polynomial (1 or 2 give the same centred slope on a uniform
        grid; 2 follows curvature on a cut window) [-].
    """

    def __init__(self, half_width: int = 5, order: int = 2) -> None:
        if half_width < 1:
            raise SlungSimError(f'rate_window_samples: half width {half_width!r} must be '
                                '>= 1 (a window of at least 3 samples)')
        if not 1 <= order <= 2 * half_width:
            raise SlungSimError(f'rate_polynomial_order={order!r} must be in 1 .. '
                                f'{2 * half_width} (the window less one)')
        self.half_width = int(half_width)
        self.order = int(order)
        self._history: deque[tuple[int, float, float]] = deque(maxlen=2 * half_width + 1)
        self._next_index = 0
        self._next_out = 0
        self._start = 0
        self._weights: dict[tuple[int, ...], np.ndarray] = {}

    def push(self, time_s: float, value: float) -> list[DifferentiatedSample]:
        """Take one sample; return those whose window is now complete (0 or 1)."""
        index = self._next_index
        self._next_index += 1
        self._history.append((index, time_s, value))
        out: list[DifferentiatedSample] = []
        if index - self._next_out >= self.half_width:
            out.append(self._fit(self._next_out, index))
            self._next_out += 1
        return out

    def flush(self) -> list[DifferentiatedSample]:
        """Give out the pending samples with windows cut short on the right; then start
        afresh (the next sample begins a new window)."""
        last = self._next_index - 1
        out = [self._fit(i, last) for i in range(self._next_out, self._next_index)]
        self._history.clear()
        self._next_out = self._next_index
        self._start = self._next_index
        return out

    @property
    def pending(self) -> int:
        """Samples taken but not yet given out [-]."""
        return self._next_index - self._next_out

    def _fit(self, centre: int, last: int) -> DifferentiatedSample:
        low = max(centre - self.half_width, self._start)
        high = min(centre + self.half_width, last)
        window = [(t, v) for i, t, v in self._history if low <= i <= high]
        centre_time, centre_value = next(
            (t, v) for i, t, v in self._history if i == centre)
        times = np.fromiter((t for t, _ in window), dtype=np.float64, count=len(window))
        values = np.fromiter((v for _, v in window), dtype=np.float64, count=len(window))
        offsets = times - centre_time
        # Device clocks tick in whole microseconds, so the same few windows recur:
        # their weights are kept (keyed by the offsets in 0.1 us).
        key = tuple(np.rint(offsets * 1e7).astype(np.int64).tolist())
        weights = self._weights.get(key)
        if weights is None:
            weights = derivative_weights(offsets, self.order)
            if len(self._weights) >= _WEIGHT_CACHE_SIZE:
                self._weights.clear()
            self._weights[key] = weights
        rate = float(weights @ (values - centre_value)) if len(window) > 1 else math.nan
        return DifferentiatedSample(centre, centre_time, centre_value, rate, len(window))
