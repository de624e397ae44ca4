"""One line from an encoder device to a raw sample, or the reason it is not one.

The default format is ``<time_us>,<counts>``: the device's sample time in integer
microseconds and the counter, both decimal integers. Any other format is a regular
expression with named groups: ``counts`` (required), one of ``time_us``, ``time_ms``
or ``time_s`` (required), and ``yaw_counts`` (optional, a second channel). The whole
line must match (``re.fullmatch``, surrounding whitespace stripped).
"""
from __future__ import annotations

import math
import re
from typing import NamedTuple

from slung_sim.errors import SlungSimError

#: The documented default line format.
DEFAULT_LINE_FORMAT: str = 'time_us,counts'

_DEFAULT_PATTERN = r'(?P<time_us>[+-]?\d+)\s*,\s*(?P<counts>[+-]?\d+)'

#: Device-time groups and their scale to seconds.
_TIME_GROUPS: dict[str, float] = {'time_us': 1e-6, 'time_ms': 1e-3, 'time_s': 1.0}

#: Longest line accepted [characters]; longer is garbage (a stuck stream).
MAX_LINE_LENGTH: int = 256


class RawSample(NamedTuple):
    """One parsed device line.

    Attributes
    ----------
    device_time_s : float
        The device's sample time [s] on its own clock (before any wrap correction).
    device_time_ticks : int or None
        The raw integer time when the format gives one (for counter-wrap handling).
    counts : int
        The swing channel's counter [counts].
    yaw_counts : int or None
        The second channel's counter, when the format has one [counts].
    """

    device_time_s: float
    device_time_ticks: int | None
    counts: int
    yaw_counts: int | None


class LineFormat:
    """A compiled line format; :meth:`parse` turns a line into a :class:`RawSample`."""

    def __init__(self, line_format: str = DEFAULT_LINE_FORMAT) -> None:
        pattern = _DEFAULT_PATTERN if line_format == DEFAULT_LINE_FORMAT else line_format
        try:
            self._regex = re.compile(pattern)
        except re.error as exc:
            raise SlungSimError(f'line_format={line_format!r}: not a regular expression '
                                f'({exc})') from None
        groups = set(self._regex.groupindex)
        time_groups = [g for g in _TIME_GROUPS if g in groups]
        if 'counts' not in groups or len(time_groups) != 1:
            raise SlungSimError(
                f'line_format={line_format!r}: needs a named group "counts" and exactly one '
                f'of {", ".join(_TIME_GROUPS)} (e.g. r"(?P<time_us>\\d+),(?P<counts>-?\\d+)"), '
                f'or {DEFAULT_LINE_FORMAT!r}')
        self._time_group = time_groups[0]
        self._time_scale = _TIME_GROUPS[self._time_group]
        self.has_yaw = 'yaw_counts' in groups
        self.text = line_format

    @property
    def tick_s(self) -> float | None:
        """Seconds per integer device-time tick, or None when time is given in seconds."""
        return None if self._time_group == 'time_s' else self._time_scale

    def parse(self, line: str) -> RawSample | str:
        """The sample on ``line``, or a one-line reason why it is garbage."""
        text = line.strip()
        if len(text) > MAX_LINE_LENGTH:
            return f'line of {len(text)} characters (over {MAX_LINE_LENGTH})'
        match = self._regex.fullmatch(text)
        if match is None:
            return f'does not match {self.text!r}: {text[:60]!r}'
        try:
            counts = int(match.group('counts'))
            yaw = match.group('yaw_counts') if self.has_yaw else None
            yaw_counts = int(yaw) if yaw is not None else None
            time_text = match.group(self._time_group)
            if self._time_group == 'time_s':
                ticks = None
                time_s = float(time_text)
            else:
                ticks = int(time_text)
                time_s = ticks * self._time_scale
        except (TypeError, ValueError):
            return f'a field is not a number: {text[:60]!r}'
        if not math.isfinite(time_s):
            return f'device time is not finite: {text[:60]!r}'
        return RawSample(time_s, ticks, counts, yaw_counts)


def format_default_line(time_us: int, counts: int) -> str:
    """The default format's line for one sample (what a device sends), with newline."""
    return f'{int(time_us)},{int(counts)}\n'
