"""Exact synthetic yaw traces, the paper's two yaw modes, for the yaw monitor's tests.

Shared by the offline tests and ``trace_publisher.py`` (which puts them into
LoadState's yaw_angle_rad), so the live test knows the trace it judges.

- ``oscillation``: a yaw oscillation growing at a known rate,
  ``psi = A0 exp(sigma t) cos(omega t)``;
- ``turn``: the static turn from narrow side windward toward broadside,
  ``tan psi = tan(psi0) exp(sigma t)``: ``psi0 exp(sigma t)`` at small yaw (the static
  divergence), ``pi/2`` as ``t -> inf``; it crosses ``psi_c`` at
  ``ln(tan psi_c / tan psi0) / sigma``;
- ``none``: NaN throughout (a camera or an encoder: no yaw measured);
- ``locked``: 0 throughout (a simulator with yaw locked).
"""
from __future__ import annotations

import math

import numpy as np

OSCILLATION_AMPLITUDE_RAD = 0.05
OSCILLATION_GROWTH_PER_S = 0.03
#: About half the 42-inch tunnel's roll frequency (3.7 rad/s), as the paper observed.
OSCILLATION_FREQUENCY_RAD_S = 1.85
TURN_START_RAD = 0.01
TURN_GROWTH_PER_S = 0.5

YAW_KINDS = ('oscillation', 'turn', 'none', 'locked')


def yaw_trace(kind: str, time_s: np.ndarray) -> np.ndarray:
    """The yaw [rad] of trace ``kind`` at ``time_s`` [s]."""
    if kind == 'oscillation':
        return (OSCILLATION_AMPLITUDE_RAD * np.exp(OSCILLATION_GROWTH_PER_S * time_s)
                * np.cos(OSCILLATION_FREQUENCY_RAD_S * time_s))
    if kind == 'turn':
        return np.arctan(math.tan(TURN_START_RAD) * np.exp(TURN_GROWTH_PER_S * time_s))
    if kind == 'none':
        return np.full(time_s.shape, math.nan)
    if kind == 'locked':
        return np.zeros(time_s.shape)
    raise ValueError(f'yaw trace {kind!r}: one of {YAW_KINDS}')


def oscillation_crossing_s(threshold_rad: float) -> float:
    """When the growing oscillation's envelope reaches ``threshold_rad`` [s]."""
    return math.log(threshold_rad / OSCILLATION_AMPLITUDE_RAD) / OSCILLATION_GROWTH_PER_S


def turn_crossing_s(threshold_rad: float) -> float:
    """When the turn's yaw reaches ``threshold_rad`` (< pi/2) [s]."""
    return math.log(math.tan(threshold_rad) / math.tan(TURN_START_RAD)) / TURN_GROWTH_PER_S
