"""Drag coefficient from the steady trailing angle of the sling, as the paper estimated it.

Pure numpy; no rclpy. Seen from the side, a load in a steady stream hangs back at the
trailing angle phi where drag and weight balance about the pivot:

    D = m g tan(phi),   C_D = m g tan(phi) / (q S_ref),   q = rho U^2 / 2.

(The sling is a two-force member carrying the resultant of weight and drag, and the
load's centre lies on the sling line, so the centroid's angle about the pivot in a side
view is phi.) ``S_ref`` is whatever reference area the coefficient is quoted on; for a
box facing the stream, usually its frontal area ``box_width_m * box_height_m``.
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from slung_vision.errors import SlungVisionError

#: Standard gravity [m/s^2].
STANDARD_GRAVITY_M_S2: float = 9.80665


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)
            and value > 0.0):
        raise SlungVisionError(f'{name}={value!r} must be finite and > 0')
    return float(value)


def dynamic_pressure_pa(air_density_kg_m3: float, freestream_speed_m_s: float) -> float:
    """Dynamic pressure ``q = rho U^2 / 2`` [Pa].

    Parameters
    ----------
    air_density_kg_m3 : float
        rho > 0 [kg/m^3].
    freestream_speed_m_s : float
        U > 0 [m/s].
    """
    return 0.5 * _positive('air_density_kg_m3', air_density_kg_m3) \
        * _positive('freestream_speed_m_s', freestream_speed_m_s) ** 2


def _check_trailing_angle(trailing_angle_rad: float) -> float:
    if not (isinstance(trailing_angle_rad, (int, float, np.floating))
            and math.isfinite(trailing_angle_rad)
            and 0.0 <= trailing_angle_rad < 0.5 * math.pi):
        raise SlungVisionError(
            f'trailing_angle_rad={trailing_angle_rad!r} must be finite and in [0, pi/2): the load '
            'trails downstream (a negative angle means the side camera sees downstream on its '
            'left; flip angle_sign)')
    return float(trailing_angle_rad)


def drag_coefficient(mass_kg: float, trailing_angle_rad: float, dynamic_pressure: float,
                     reference_area_m2: float,
                     gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """``C_D = m g tan(phi) / (q S_ref)`` [-].

    Parameters
    ----------
    mass_kg : float
        Load mass m > 0 [kg].
    trailing_angle_rad : float
        Steady trailing angle phi in [0, pi/2) [rad].
    dynamic_pressure : float
        q > 0 [Pa].
    reference_area_m2 : float
        S_ref > 0 [m^2].
    gravity_m_s2 : float
        g > 0 [m/s^2].

    Raises
    ------
    SlungVisionError
        A non-finite or out-of-range input, named with its value.
    """
    weight = _positive('mass_kg', mass_kg) * _positive('gravity_m_s2', gravity_m_s2)
    phi = _check_trailing_angle(trailing_angle_rad)
    return weight * math.tan(phi) / (_positive('dynamic_pressure_pa', dynamic_pressure)
                                     * _positive('reference_area_m2', reference_area_m2))


def trailing_angle_rad(mass_kg: float, drag_coefficient_value: float, dynamic_pressure: float,
                       reference_area_m2: float,
                       gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> float:
    """The inverse: the trailing angle ``atan(C_D q S_ref / (m g))`` a given C_D gives [rad]."""
    if not (math.isfinite(drag_coefficient_value) and drag_coefficient_value >= 0.0):
        raise SlungVisionError(
            f'drag_coefficient={drag_coefficient_value!r} must be finite and >= 0')
    weight = _positive('mass_kg', mass_kg) * _positive('gravity_m_s2', gravity_m_s2)
    return math.atan(drag_coefficient_value * _positive('dynamic_pressure_pa', dynamic_pressure)
                     * _positive('reference_area_m2', reference_area_m2) / weight)


@dataclass(frozen=True)
class DragResult:
    """A drag estimate over a window of frames (the fields of ``DragEstimate``).

    Attributes
    ----------
    trailing_angle_rad : float
        Mean trailing angle [rad]; NaN when no valid frame.
    trailing_angle_std_rad : float
        Its standard deviation over the frames [rad]; NaN with fewer than 2 frames.
    dynamic_pressure_pa, reference_area_m2, mass_kg : float
        The inputs used [Pa], [m^2], [kg].
    drag_coefficient : float
        C_D [-]; NaN when no valid frame.
    sample_count : int
        Valid (finite) frames averaged [-].
    """

    trailing_angle_rad: float
    trailing_angle_std_rad: float
    dynamic_pressure_pa: float
    reference_area_m2: float
    mass_kg: float
    drag_coefficient: float
    sample_count: int


def estimate_drag(trailing_angles_rad: Iterable[float], mass_kg: float, dynamic_pressure: float,
                  reference_area_m2: float,
                  gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> DragResult:
    """C_D from the mean of per-frame trailing angles; NaN (lost) frames are skipped.

    Parameters
    ----------
    trailing_angles_rad : iterable of float
        Per-frame trailing angles, shape (n,) [rad]; NaN for lost frames.
    mass_kg, dynamic_pressure, reference_area_m2, gravity_m_s2 : float
        As in :func:`drag_coefficient`.

    Returns
    -------
    DragResult
        NaN angle and coefficient (and count 0) when no frame is valid.
    """
    angles = np.asarray(list(trailing_angles_rad), dtype=float)
    # Check the constants even when there is nothing to average.
    _positive('mass_kg', mass_kg)
    _positive('dynamic_pressure_pa', dynamic_pressure)
    _positive('reference_area_m2', reference_area_m2)
    _positive('gravity_m_s2', gravity_m_s2)
    valid = angles[np.isfinite(angles)]
    if valid.size == 0:
        return DragResult(math.nan, math.nan, float(dynamic_pressure), float(reference_area_m2),
                          float(mass_kg), math.nan, 0)
    mean = float(valid.mean())
    spread = float(valid.std(ddof=1)) if valid.size > 1 else math.nan
    coefficient = drag_coefficient(mass_kg, mean, dynamic_pressure, reference_area_m2, gravity_m_s2)
    return DragResult(mean, spread, float(dynamic_pressure), float(reference_area_m2),
                      float(mass_kg), coefficient, int(valid.size))


class DragWindow:
    """A sliding window of trailing angles for a running drag estimate (the node's).

    Parameters
    ----------
    window_s : float
        Length of the window [s], > 0.
    mass_kg, dynamic_pressure, reference_area_m2, gravity_m_s2 : float
        As in :func:`drag_coefficient`.
    """

    def __init__(self, window_s: float, mass_kg: float, dynamic_pressure: float,
                 reference_area_m2: float, gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> None:
        self.window_s = _positive('drag_window_s', window_s)
        self.constants = (mass_kg, dynamic_pressure, reference_area_m2, gravity_m_s2)
        estimate_drag([], *self.constants)   # checks the constants now, not at the first frame
        self._samples: deque[tuple[float, float]] = deque()

    def add(self, time_s: float, trailing_angle: float) -> None:
        """Add one frame (NaN when lost) and forget frames older than the window."""
        self._samples.append((float(time_s), float(trailing_angle)))
        while self._samples and self._samples[0][0] < time_s - self.window_s:
            self._samples.popleft()

    def estimate(self) -> DragResult | None:
        """The estimate over the window, or None before the first frame."""
        if not self._samples:
            return None
        return estimate_drag((angle for _, angle in self._samples), *self.constants)
