"""Counts of an encoder channel to an angle.

``angle = sign * (counts - zero_offset_counts) * 2 pi / counts_per_revolution``, after
the counter's own wrap (a 16-bit quadrature counter, say) is undone by
:class:`CounterUnwrap`: a step of more than half the wrap is taken as a wrap.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from slung_sim.errors import SlungSimError


@dataclass(frozen=True)
class EncoderGeometry:
    """How a channel's counts map to an angle.

    Attributes
    ----------
    counts_per_revolution : float
        Counts in one full turn of the shaft (4 x lines for quadrature) [counts/rev].
    sign : int
        +1 or -1: -1 when the counter increases as the load swings toward -y.
    zero_offset_counts : float
        Counts at the zero angle (the load hanging at rest) [counts].
    """

    counts_per_revolution: float
    sign: int = 1
    zero_offset_counts: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.counts_per_revolution) and self.counts_per_revolution > 0):
            raise SlungSimError(f'counts_per_revolution={self.counts_per_revolution!r} '
                                'must be finite and > 0')
        if self.sign not in (1, -1):
            raise SlungSimError(f'sign={self.sign!r} must be 1 or -1')
        if not math.isfinite(self.zero_offset_counts):
            raise SlungSimError(f'zero_offset_counts={self.zero_offset_counts!r} must be finite')

    @property
    def resolution_rad(self) -> float:
        """One count as an angle [rad]."""
        return 2.0 * math.pi / self.counts_per_revolution

    def angle_rad(self, counts: float) -> float:
        """The angle of ``counts`` (unwrapped) [rad]."""
        return self.sign * (counts - self.zero_offset_counts) * self.resolution_rad

    def rate_rad_s(self, counts_per_s: float) -> float:
        """A count rate as an angular rate [rad/s]."""
        return self.sign * counts_per_s * self.resolution_rad

    def counts_for_angle(self, angle_rad: float) -> float:
        """The (unwrapped) counts at ``angle_rad``: the inverse of :meth:`angle_rad`."""
        return self.zero_offset_counts + self.sign * angle_rad / self.resolution_rad


class CounterUnwrap:
    """Undo a counter's wrap: a step of more than half of ``wrap`` is a wrap.

    ``wrap = 0`` means the counter does not wrap (a 64-bit count, a signed integer
    printed as text); the values pass through.
    """

    def __init__(self, wrap: int = 0) -> None:
        if wrap < 0:
            raise SlungSimError(f'wrap={wrap!r} must be >= 0 (0: no wrap)')
        self.wrap = int(wrap)
        self._last: int | None = None
        self._turns = 0

    def __call__(self, value: int) -> int:
        if self.wrap and self._last is not None:
            step = value - self._last
            if step > self.wrap // 2:
                self._turns -= 1
            elif step < -(self.wrap // 2):
                self._turns += 1
        self._last = value
        return value + self._turns * self.wrap

    def peek(self, value: int) -> int:
        """What :meth:`__call__` would return, without taking the value."""
        turns = self._turns
        if self.wrap and self._last is not None:
            step = value - self._last
            if step > self.wrap // 2:
                turns -= 1
            elif step < -(self.wrap // 2):
                turns += 1
        return value + turns * self.wrap

    def reset(self) -> None:
        """Forget the history (a device that restarted)."""
        self._last = None
        self._turns = 0
