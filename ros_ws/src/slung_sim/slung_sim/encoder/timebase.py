"""Device time to host (ROS) time: a drift-aware fit to the lower envelope of arrivals.

A sample taken at device time ``d`` reaches the host at ``h = a + b d + delay``, where
``a + b d`` is the host time of the sampling instant (``b - 1`` is the device clock's
drift, typically 10-200 ppm for a crystal) and ``delay >= delay_min`` is the transport
(USB frames, a UART FIFO, the host scheduler): positive, skewed, with long tails. The
arrival time itself is therefore a poor stamp (jitter of milliseconds, always late).

:class:`DeviceClockFit` keeps the sample of least ``h - d`` in each block of
``block_s`` of device time (the least-delayed arrival of that block), and fits
``h = a + b d`` by least squares through the minima of the completed blocks over the
last ``window_s``: the lower envelope of the arrivals, so the stamp is the sampling instant
plus only the transport's minimum delay (``transport_latency_s``, when known, is
subtracted as well). Until four blocks exist the slope is taken as 1 (offset
through the least-delayed arrival), as it is when a fit gives a drift over 1 %.
Block minima far above the fit (a block whose every line was late: a stalled host)
are left out of it. Drift over the
window is tracked because the fit is refreshed with every block; a device that
restarts (its time jumps back) is handled by :meth:`reset` from the stream.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from slung_sim.errors import SlungSimError

#: A block's minimum is replaced only by an arrival this much less delayed [s].
_IMPROVEMENT_S: float = 1e-7


#: Fewest blocks through which a slope (drift) is fitted [-].
_MIN_BLOCKS_FOR_SLOPE: int = 4
#: Largest plausible clock rate error, 1 % [-].
MAX_DRIFT: float = 0.01

#: A block minimum more than this many median absolute deviations (and more than
#: ``_OUTLIER_FLOOR_S``) above the fit is left out of it.
_OUTLIER_SPREADS: float = 5.0
_OUTLIER_FLOOR_S: float = 2e-4


def _line(d: np.ndarray, h: np.ndarray) -> tuple[float, float]:
    """Least-squares ``(slope, offset)`` of ``h = offset + slope d``."""
    d_mean = d.mean()
    spread = float(np.sum((d - d_mean) ** 2))
    slope = float(np.sum((d - d_mean) * (h - h.mean())) / spread) if spread > 0 else 1.0
    return slope, float(h.mean() - slope * d_mean)


class DeviceClockFit:
    """Windowed least squares of host arrival time on device time, lower envelope.

    Parameters
    ----------
    block_s : float
        Device-time length of a block; one minimum is kept per block [s].
    window_s : float
        Device-time span of the blocks fitted [s].
    transport_latency_s : float
        Known minimum transport delay, subtracted from the fit [s].
    """

    def __init__(self, block_s: float = 0.5, window_s: float = 30.0,
                 transport_latency_s: float = 0.0) -> None:
        if not (math.isfinite(block_s) and block_s > 0.0):
            raise SlungSimError(f'clock_block_s={block_s!r} must be finite and > 0')
        if not (math.isfinite(window_s) and window_s >= 2.0 * block_s):
            raise SlungSimError(f'clock_window_s={window_s!r} must be at least two blocks '
                                f'({2.0 * block_s!r} s)')
        if not (math.isfinite(transport_latency_s) and transport_latency_s >= 0.0):
            raise SlungSimError(f'transport_latency_s={transport_latency_s!r} must be >= 0')
        self.block_s = float(block_s)
        self.max_blocks = math.ceil(window_s / block_s)
        self.transport_latency_s = float(transport_latency_s)
        self.reset()

    def reset(self) -> None:
        """Forget every arrival (a device that restarted or was replaced)."""
        self._device_ref: float | None = None
        self._host_ref = 0.0
        # Completed blocks' minima: (device - ref, host - ref).
        self._minima: deque[tuple[float, float]] = deque(maxlen=self.max_blocks)
        self._block_index: int | None = None
        self._block_min: tuple[float, float] | None = None
        self._offset = 0.0
        self._slope = 1.0
        self.samples = 0

    @property
    def ready(self) -> bool:
        """Whether any arrival has been seen."""
        return self._device_ref is not None

    @property
    def device_drift_ppm(self) -> float:
        """How fast the device clock runs against the host's, ``(1 / b - 1) 1e6`` [ppm]."""
        return (1.0 / self._slope - 1.0) * 1e6

    @property
    def slope(self) -> float:
        """Host seconds per device second, b [-]."""
        return self._slope

    def add(self, device_time_s: float, host_time_s: float) -> None:
        """Take the arrival of the sample of ``device_time_s`` at ``host_time_s``."""
        if self._device_ref is None:
            self._device_ref = device_time_s
            self._host_ref = host_time_s
        d = device_time_s - self._device_ref
        h = host_time_s - self._host_ref
        self.samples += 1
        block = math.floor(d / self.block_s)
        if block != self._block_index:
            if self._block_min is not None:
                self._minima.append(self._block_min)
            self._block_index = block
            self._block_min = (d, h)
            self._refit()
        elif self._block_min is not None and (
                h - self._slope * d
                < self._block_min[1] - self._slope * self._block_min[0] - _IMPROVEMENT_S):
            # Least delayed so far in this block (residuals about the current slope, so
            # the drift within a block does not make every sample a new minimum).
            self._block_min = (d, h)
            if len(self._minima) < _MIN_BLOCKS_FOR_SLOPE:
                self._refit()

    def _refit(self) -> None:
        if len(self._minima) < _MIN_BLOCKS_FOR_SLOPE:
            # Too few blocks to tell drift from a late block: slope 1 through the
            # least-delayed arrival so far.
            points = list(self._minima)
            if self._block_min is not None:
                points.append(self._block_min)
            self._slope = 1.0
            self._offset = float(min(h - d for d, h in points))
            return
        # Completed blocks only: the block still filling holds its first arrival as its
        # minimum until a less delayed one comes, and the newest point of the line has
        # the most leverage where the stamps are read.
        array = np.asarray(self._minima)
        d, h = array[:, 0], array[:, 1]
        slope, offset = _line(d, h)
        # A block whose least-delayed arrival was still late (lines buffered while the
        # port was closed, a stalled host) lies above the envelope: drop such blocks
        # and fit again. Delays are one-sided, so only the positive side is cut.
        residual = h - (offset + slope * d)
        spread = float(np.median(np.abs(residual - np.median(residual))))
        keep = residual <= np.median(residual) + max(_OUTLIER_SPREADS * spread,
                                                     _OUTLIER_FLOOR_S)
        if 2 <= np.count_nonzero(keep) < keep.size:
            slope, offset = _line(d[keep], h[keep])
        if abs(slope - 1.0) > MAX_DRIFT:
            # No crystal drifts by 1 %: the blocks are late bursts, not drift.
            slope, offset = 1.0, float(np.min(h - d))
        self._slope = slope
        self._offset = offset

    def host_time_s(self, device_time_s: float) -> float:
        """The host time of the instant the device sampled at ``device_time_s`` [s]."""
        if self._device_ref is None:
            raise SlungSimError('device clock fit: no arrival yet')
        d = device_time_s - self._device_ref
        return (self._host_ref + self._offset + self._slope * d
                - self.transport_latency_s)
