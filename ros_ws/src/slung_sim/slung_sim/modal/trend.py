"""The margin trend: fit modal estimates against speed, extrapolate where the margin vanishes.

Three margins (docs/physics.md, "Predicting divergence"):

* **static** (stiffness loss): the softening mode's ``|s|^2`` against ``U^2`` is a
  straight line when the aerodynamic stiffness goes as the dynamic pressure; it reaches
  0 at the divergence speed;
* **damping**: the destabilised mode's damping ratio against ``U`` (a line, or a
  parabola from four speeds on) reaches 0 at an oscillatory onset;
* **flutter margin** of two coupled modes (Zimmerman and Weissenburger): ``F``, a
  quadratic in the dynamic pressure for quasi-steady airloads, reaches 0 at flutter.

Each is a weighted linear least-squares fit ``f(U) = phi(U) . c``; the zero of ``f`` is
the predicted speed, and the band is where the fit's confidence band ``f +- t se_f``
crosses zero (Fieller's interval for a line). The weights are the estimates' own
standard errors; when the points scatter more than those allow, the covariance is
scaled by the reduced chi-square.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import scipy.optimize
import scipy.stats

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import ModeEstimate

#: Confidence of the band [-].
CONFIDENCE: float = 0.95
#: Extrapolation looks this many times beyond the highest speed measured at most [-].
EXTRAPOLATION_FACTOR: float = 4.0


class MarginKind(enum.Enum):
    """What vanishes at the predicted speed."""

    STATIC = "static"
    DAMPING = "damping"
    FLUTTER = "flutter"


class MarginTrend(NamedTuple):
    """A fitted margin against speed and where it reaches zero.

    Attributes
    ----------
    kind : MarginKind
    speeds_m_s, values, stderrs : ndarray
        The points fitted: speed [m/s], margin [its unit], standard error.
    coefficients, covariance : ndarray
        Of the basis ``phi(U)`` (see :func:`basis`).
    degree : int
        Highest power of the basis variable (U^2 for STATIC and FLUTTER, U for DAMPING).
    zero_speed_m_s : float
        Where the fit reaches 0 (NaN: it does not within EXTRAPOLATION_FACTOR x the top
        speed).
    band_m_s : tuple of float
        (low, high) where the confidence band reaches 0 (high is inf when the band never
        does: the trend does not rule out no onset at all).
    confidence : float
    scatter_scale : float
        The reduced chi-square's square root applied to the errors (1: none needed).
    """

    kind: MarginKind
    speeds_m_s: np.ndarray
    values: np.ndarray
    stderrs: np.ndarray
    coefficients: np.ndarray
    covariance: np.ndarray
    degree: int
    zero_speed_m_s: float
    band_m_s: tuple[float, float]
    confidence: float
    scatter_scale: float

    def value_at(self, speed_m_s: float | np.ndarray) -> np.ndarray:
        """The fit at speeds [m/s]."""
        return np.asarray(basis(self.kind, self.degree, speed_m_s) @ self.coefficients)

    def stderr_at(self, speed_m_s: float | np.ndarray) -> np.ndarray:
        """The fit's standard error at speeds [m/s]."""
        rows = basis(self.kind, self.degree, speed_m_s)
        variance = np.einsum("ij,jk,ik->i", rows, self.covariance, rows)
        return np.asarray(np.sqrt(np.maximum(variance, 0.0)))

    def margin_at(self, speed_m_s: float) -> float:
        """``1 - U / U_zero`` [-]: the fraction of the predicted speed still to go (NaN
        with no predicted zero)."""
        return 1.0 - speed_m_s / self.zero_speed_m_s if math.isfinite(self.zero_speed_m_s) \
            else math.nan


def basis(kind: MarginKind, degree: int, speed_m_s: float | np.ndarray) -> np.ndarray:
    """Rows ``phi(U)``: powers 0..degree of U^2 (STATIC, FLUTTER) or of U (DAMPING)."""
    speed = np.atleast_1d(np.asarray(speed_m_s, dtype=float))
    variable = speed if kind is MarginKind.DAMPING else speed * speed
    return np.vander(variable, degree + 1, increasing=True)


def _roots(function: Callable[[np.ndarray], np.ndarray], low: float, high: float,
           count: int = 400) -> list[float]:
    """Sign changes of ``function`` (vectorised) on [low, high], refined by brentq."""
    grid = np.linspace(low, high, count)
    values = function(grid)

    def scalar(x: float) -> float:
        return float(function(np.array([x]))[0])
    found = []
    for i in np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0.0):
        if values[i] == 0.0:
            found.append(float(grid[i]))
        elif values[i + 1] != 0.0:
            found.append(float(scipy.optimize.brentq(scalar, grid[i], grid[i + 1],
                                                     xtol=1e-12)))
    return found


def fit_margin(kind: MarginKind, speeds_m_s: Sequence[float], values: Sequence[float],
               stderrs: Sequence[float], degree: int = 1,
               confidence: float = CONFIDENCE) -> MarginTrend:
    """Fit a margin that is positive below its onset and extrapolate its zero.

    Raises
    ------
    SlungSimError
        Fewer distinct speeds than ``degree + 2`` (a fit needs one spare point for its
        error), or non-finite values.
    """
    speed = np.asarray(speeds_m_s, dtype=float)
    value = np.asarray(values, dtype=float)
    error = np.asarray(stderrs, dtype=float)
    if np.unique(speed).size < degree + 2:
        raise SlungSimError(f"a {kind.value} trend of degree {degree} needs at least "
                            f"{degree + 2} distinct speeds, not {np.unique(speed).size}")
    if not (np.all(np.isfinite(speed)) and np.all(np.isfinite(value))):
        raise SlungSimError(f"a {kind.value} trend needs finite speeds and values")
    # An error of 0 (a noise-free fit) would be an infinite weight: floor it.
    floor = 1e-9 * max(float(np.max(np.abs(value))), 1e-300)
    error = np.where(np.isfinite(error) & (error > floor), error, floor)
    design = basis(kind, degree, speed)
    weighted = design / error[:, None]
    coefficients, *_ = np.linalg.lstsq(weighted, value / error, rcond=None)
    normal = np.linalg.pinv(weighted.T @ weighted)
    dof = speed.size - (degree + 1)
    chi_sq = float(np.sum(((design @ coefficients - value) / error) ** 2)) / dof
    scale = math.sqrt(max(1.0, chi_sq))
    covariance = normal * scale * scale
    # With the scatter estimated from the points, Student's t on the points' dof.
    quantile = float(scipy.stats.t.ppf(0.5 + 0.5 * confidence, dof)) if chi_sq > 1.0 \
        else float(scipy.stats.norm.ppf(0.5 + 0.5 * confidence))
    top = float(np.max(speed)) * EXTRAPOLATION_FACTOR
    low_speed = float(np.min(speed))
    trend = MarginTrend(kind, speed, value, error, coefficients, covariance, degree,
                        math.nan, (math.nan, math.inf), confidence, scale)

    def centre(u: np.ndarray) -> np.ndarray:
        return trend.value_at(u)

    def lower(u: np.ndarray) -> np.ndarray:
        return np.asarray(centre(u) - quantile * trend.stderr_at(u))

    def upper(u: np.ndarray) -> np.ndarray:
        return np.asarray(centre(u) + quantile * trend.stderr_at(u))
    zeros = _roots(centre, low_speed, top)
    zero = zeros[0] if zeros and float(centre(np.array([low_speed]))[0]) > 0.0 else math.nan
    low_roots, high_roots = _roots(lower, 0.0, top), _roots(upper, low_speed, top)
    band_low = low_roots[0] if low_roots else (
        0.0 if float(lower(np.array([0.0]))[0]) <= 0.0 else math.nan)
    band_high = high_roots[0] if high_roots else math.inf
    return trend._replace(zero_speed_m_s=zero, band_m_s=(band_low, band_high))


def static_trend(speeds_m_s: Sequence[float], modes: Sequence[ModeEstimate],
                 confidence: float = CONFIDENCE) -> MarginTrend:
    """|s|^2 of the softening mode against U^2: the static divergence speed."""
    return fit_margin(MarginKind.STATIC, speeds_m_s,
                      [m.natural_frequency_sq_rad2_s2 for m in modes],
                      [m.natural_frequency_sq_stderr_rad2_s2 for m in modes], 1, confidence)


def damping_trend(speeds_m_s: Sequence[float], modes: Sequence[ModeEstimate],
                  confidence: float = CONFIDENCE) -> MarginTrend:
    """Damping ratio against U (a parabola from four speeds): an oscillatory onset."""
    degree = 2 if len(modes) >= 4 else 1
    return fit_margin(MarginKind.DAMPING, speeds_m_s, [m.damping_ratio for m in modes],
                      [m.damping_ratio_stderr for m in modes], degree, confidence)


def flutter_margin(first: tuple[float, float], second: tuple[float, float]) -> float:
    """Zimmerman and Weissenburger's flutter margin of two modes, each (sigma, omega)
    [1/s, rad/s]: the Routh-Hurwitz test of their quartic ``s^4 + a3 s^3 + a2 s^2 + a1 s
    + a0``, ``F = (a1 a2 a3 - a1^2 - a0 a3^2) / a3^2`` [rad^4/s^4]: positive while both
    decay, 0 at flutter."""
    roots = [complex(*first), complex(first[0], -first[1]), complex(*second),
             complex(second[0], -second[1])]
    _, a3, a2, a1, a0 = np.real(np.poly(roots))
    return float((a1 * a2 * a3 - a1 * a1 - a0 * a3 * a3) / (a3 * a3))


def flutter_margin_stderr(first: ModeEstimate, second: ModeEstimate) -> tuple[float, float]:
    """(F, its standard error) of two identified modes (their errors independent)."""
    point = np.array([first.growth_rate_per_s, first.frequency_rad_s,
                      second.growth_rate_per_s, second.frequency_rad_s])

    def margin(p: np.ndarray) -> float:
        return flutter_margin((p[0], p[1]), (p[2], p[3]))
    value = margin(point)
    gradient = np.zeros(4)
    for i in range(4):
        step = 1e-6 * max(abs(point[i]), 1e-3)
        up, down = point.copy(), point.copy()
        up[i] += step
        down[i] -= step
        gradient[i] = (margin(up) - margin(down)) / (2.0 * step)
    covariance = np.zeros((4, 4))
    covariance[:2, :2], covariance[2:, 2:] = first.covariance, second.covariance
    return value, float(math.sqrt(max(float(gradient @ covariance @ gradient), 0.0)))


def flutter_trend(speeds_m_s: Sequence[float], pairs: Sequence[tuple[ModeEstimate, ModeEstimate]],
                  confidence: float = CONFIDENCE) -> MarginTrend:
    """F against the dynamic pressure (a parabola in U^2, a line from three speeds)."""
    values = [flutter_margin_stderr(a, b) for a, b in pairs]
    degree = 2 if len(pairs) >= 4 else 1
    return fit_margin(MarginKind.FLUTTER, speeds_m_s, [v for v, _ in values],
                      [e for _, e in values], degree, confidence)
