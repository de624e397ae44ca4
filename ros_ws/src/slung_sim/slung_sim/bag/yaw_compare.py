"""The model's yaw against the tracked yaw: the seed paper's yaw observations, measured.

Pure numpy/scipy; no rclpy. The paper saw, on video, a yaw oscillation at about half
the roll frequency with its extremes at the extremes of the swing. Given the swing and
the yaw of a reference ``a`` (a simulated run, a render's truth) and of ``b`` (what
vision tracked), :func:`compare_yaw`

1. aligns ``b`` on ``a`` by the swing (``compare_traces``: the swing is the better
   conditioned signal, and one clock offset holds for both angles);
2. compares the yaws on ``b``'s samples with that offset removed, each difference
   folded as ``b``'s yaw is known (whole turns, half turns, or the magnitude folded
   into [0, pi/2]): RMS and maximum;
3. gives for each trace the yaw/roll frequency ratio (dominant frequencies, the
   project's one estimator) and where in the swing the yaw's extremes fall: the swing's
   phase at each yaw extreme (from the analytic signal of the swing), folded into
   [0, 90] deg: 0 is at a swing extreme, 90 at the bottom of the swing; the median over
   the yaw extremes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from slung_sim.bag.compare import Comparison, Trace, clean_trace, compare_traces
from slung_sim.errors import SlungSimError

#: The yaw codes of LoadState (YAW_UNAMBIGUOUS, YAW_MODULO_HALF_TURN, YAW_MAGNITUDE_ONLY).
YAW_UNAMBIGUOUS, YAW_MODULO_HALF_TURN, YAW_MAGNITUDE_ONLY = 0, 1, 2

#: A yaw extreme must stand out of the yaw's own spread by this fraction to count [-].
EXTREME_PROMINENCE = 0.3


@dataclass(frozen=True)
class YawSignature:
    """What one trace's yaw does against its swing.

    Attributes
    ----------
    swing_frequency_rad_s, yaw_frequency_rad_s : float
        Dominant frequencies [rad/s] (NaN with under two cycles).
    frequency_ratio : float
        Yaw over swing [-]; the paper saw about 0.5.
    extreme_phase_deg : float
        Median swing phase at the yaw's extremes, folded into [0, 90] [deg]: 0 = the yaw
        turns at the swing's extremes (the paper's observation); NaN without extremes.
    extremes : int
        Yaw extremes found [-].
    """

    swing_frequency_rad_s: float
    yaw_frequency_rad_s: float
    frequency_ratio: float
    extreme_phase_deg: float
    extremes: int


@dataclass(frozen=True)
class YawComparison:
    """The result of :func:`compare_yaw`.

    Attributes
    ----------
    swing : Comparison
        The swings compared (and the clock offset of ``b``).
    time_s : numpy.ndarray
        ``b``'s yaw sample times on ``a``'s clock, where both have a yaw [s].
    a_yaw_rad, b_yaw_rad : numpy.ndarray
        The yaws there; ``a``'s folded as ``b``'s is known [rad].
    yaw_error_rad : numpy.ndarray
        ``b - a``, folded [rad].
    yaw_rms_error_rad, yaw_max_error_rad : float
        RMS and maximum of its magnitude [rad].
    yaw_ambiguity : int
        How ``b``'s yaw is known (the YAW_* codes).
    a_signature, b_signature : YawSignature
        Each trace's yaw against its swing.
    """

    swing: Comparison
    time_s: np.ndarray
    a_yaw_rad: np.ndarray
    b_yaw_rad: np.ndarray
    yaw_error_rad: np.ndarray
    yaw_rms_error_rad: float
    yaw_max_error_rad: float
    yaw_ambiguity: int
    a_signature: YawSignature
    b_signature: YawSignature

    def summary(self) -> dict[str, float | str | int]:
        """The scalar results, for a report or JSON (angles in degrees)."""
        out: dict[str, float | str | int] = {
            f'swing_{key}': value for key, value in self.swing.summary().items()}
        out.update({
            'yaw_ambiguity': ('unambiguous', 'modulo half turn', 'magnitude only')[
                self.yaw_ambiguity],
            'yaw_rms_error_deg': math.degrees(self.yaw_rms_error_rad),
            'yaw_max_error_deg': math.degrees(self.yaw_max_error_rad),
            'yaw_samples': int(self.time_s.size),
        })
        for name, sig in (('a', self.a_signature), ('b', self.b_signature)):
            out[f'{name}_yaw_roll_frequency_ratio'] = sig.frequency_ratio
            out[f'{name}_yaw_extreme_swing_phase_deg'] = sig.extreme_phase_deg
            out[f'{name}_yaw_extremes'] = sig.extremes
        return out


def fold_yaw(yaw_rad: np.ndarray, ambiguity: int) -> np.ndarray:
    """Yaws as a source with ``ambiguity`` gives them: unchanged, modulo pi into
    [-pi/2, pi/2), or |yaw| folded into [0, pi/2]."""
    yaw = np.asarray(yaw_rad, dtype=float)
    if ambiguity == YAW_UNAMBIGUOUS:
        return yaw
    half = (yaw + 0.5 * math.pi) % math.pi - 0.5 * math.pi
    if ambiguity == YAW_MODULO_HALF_TURN:
        return half
    if ambiguity == YAW_MAGNITUDE_ONLY:
        return np.abs(half)
    raise SlungSimError(f'yaw_ambiguity {ambiguity!r} is not one of 0, 1, 2')


def folded_difference(b_rad: np.ndarray, a_rad: np.ndarray, ambiguity: int) -> np.ndarray:
    """``b - a`` for yaws known as ``ambiguity`` says: wrapped into (-pi, pi] for whole
    turns, into (-pi/2, pi/2] for half turns, plain for folded magnitudes."""
    difference: np.ndarray = np.asarray(b_rad, dtype=float) - np.asarray(a_rad, dtype=float)
    if ambiguity == YAW_MAGNITUDE_ONLY:
        return difference
    period = 2.0 * math.pi if ambiguity == YAW_UNAMBIGUOUS else math.pi
    wrapped: np.ndarray = difference - period * np.round(difference / period)
    return wrapped


def yaw_signature(swing: Trace, yaw: Trace) -> YawSignature:
    """The yaw/roll frequency ratio and the swing phase at the yaw's extremes."""
    from slung_sim.physics.analysis import dominant_frequency_rad_s

    swing, yaw = clean_trace(swing), clean_trace(yaw)
    step_s = float(np.median(np.diff(swing.time_s)))
    grid = np.arange(max(swing.time_s[0], yaw.time_s[0]),
                     min(swing.time_s[-1], yaw.time_s[-1]), step_s)
    if grid.size < 16:
        nan = math.nan
        return YawSignature(nan, nan, nan, nan, 0)
    theta = np.interp(grid, swing.time_s, swing.value)
    psi = np.interp(grid, yaw.time_s, np.unwrap(yaw.value))
    swing_frequency = float(dominant_frequency_rad_s(grid, theta))
    yaw_frequency = float(dominant_frequency_rad_s(grid, psi))
    ratio = yaw_frequency / swing_frequency if swing_frequency > 0.0 else math.nan
    phase = np.angle(signal.hilbert(theta - theta.mean()))
    centred = psi - psi.mean()
    spread = float(np.std(centred))
    extremes = np.array([], dtype=int)
    if spread > 0.0:
        period_samples = (2.0 * math.pi / yaw_frequency / step_s
                          if math.isfinite(yaw_frequency) and yaw_frequency > 0.0 else 4.0)
        distance = max(1, int(0.25 * period_samples))
        prominence = EXTREME_PROMINENCE * spread
        highs, _ = signal.find_peaks(centred, prominence=prominence, distance=distance)
        lows, _ = signal.find_peaks(-centred, prominence=prominence, distance=distance)
        extremes = np.sort(np.concatenate([highs, lows]))
    # The Hilbert phase is poor within a quarter period of the ends.
    margin = int(0.25 * 2.0 * math.pi / swing_frequency / step_s) \
        if math.isfinite(swing_frequency) and swing_frequency > 0.0 else 0
    margin = max(margin, 1)
    extremes = extremes[(extremes >= margin) & (extremes < grid.size - margin)]
    if extremes.size == 0:
        return YawSignature(swing_frequency, yaw_frequency, ratio, math.nan, 0)
    # Each extreme between samples: the vertex of the parabola through its three, and
    # the swing's phase there (interpolated on the unwrapped phase).
    before, at, after = centred[extremes - 1], centred[extremes], centred[extremes + 1]
    curvature = before - 2.0 * at + after
    shift = np.where(curvature != 0.0, 0.5 * (before - after) / np.where(
        curvature != 0.0, curvature, 1.0), 0.0)
    unwrapped = np.unwrap(phase)
    at_extremes = np.interp(extremes + np.clip(shift, -0.5, 0.5),
                            np.arange(unwrapped.size), unwrapped)
    # Phase 0 or pi: a swing extreme; pi/2: the bottom. Folded into [0, pi/2].
    folded = np.abs(np.remainder(at_extremes + 0.5 * math.pi, math.pi) - 0.5 * math.pi)
    return YawSignature(swing_frequency, yaw_frequency, ratio,
                        float(np.degrees(np.median(folded))), int(extremes.size))


def stated_ambiguity(codes: np.ndarray, name: str) -> int:
    """The one yaw ambiguity a trace states (its YAW_* codes, NaN rows ignored); a trace
    that mixes them is refused (its yaws cannot be compared on one footing)."""
    values = np.asarray(codes, dtype=float)
    found = sorted({int(v) for v in values[np.isfinite(values)]})
    if not found:
        return YAW_UNAMBIGUOUS
    if len(found) > 1 or found[0] not in (YAW_UNAMBIGUOUS, YAW_MODULO_HALF_TURN,
                                          YAW_MAGNITUDE_ONLY):
        raise SlungSimError(f'{name}: yaw_ambiguity takes the values {found}; one of 0, 1 or '
                            '2 throughout is needed to compare its yaw')
    return found[0]


def compare_yaw(a_swing: Trace, a_yaw: Trace, b_swing: Trace, b_yaw: Trace,
                b_yaw_ambiguity: int = YAW_UNAMBIGUOUS, step_s: float | None = None,
                max_lag_s: float | None = None) -> YawComparison:
    """Compare ``b``'s yaw with ``a``'s, aligned by the swing (see the module docstring)."""
    swing = compare_traces(a_swing, b_swing, step_s=step_s, max_lag_s=max_lag_s)
    a_clean, b_clean = clean_trace(a_yaw), clean_trace(b_yaw)
    time_s = b_clean.time_s - swing.lag_s
    inside = (time_s >= a_clean.time_s[0]) & (time_s <= a_clean.time_s[-1])
    if np.count_nonzero(inside) < 8:
        raise SlungSimError(f'yaw traces {a_yaw.name!r} and {b_yaw.name!r} overlap in '
                            f'{np.count_nonzero(inside)} samples once aligned by the swing')
    time_s = time_s[inside]
    # a's yaw unwrapped before interpolating (a whole-turn jump is not a motion).
    a_value = fold_yaw(np.interp(time_s, a_clean.time_s, np.unwrap(a_clean.value)),
                       b_yaw_ambiguity)
    b_value = b_clean.value[inside]
    error = folded_difference(b_value, a_value, b_yaw_ambiguity)
    return YawComparison(
        swing=swing, time_s=time_s, a_yaw_rad=a_value, b_yaw_rad=b_value,
        yaw_error_rad=error, yaw_rms_error_rad=float(np.sqrt(np.mean(error ** 2))),
        yaw_max_error_rad=float(np.max(np.abs(error))), yaw_ambiguity=int(b_yaw_ambiguity),
        a_signature=yaw_signature(a_swing, a_yaw),
        b_signature=yaw_signature(b_swing, b_yaw) if b_yaw_ambiguity == YAW_UNAMBIGUOUS
        else _folded_signature(b_swing, b_yaw, b_yaw_ambiguity))


def _folded_signature(swing: Trace, yaw: Trace, ambiguity: int) -> YawSignature:
    """A folded yaw's signature: modulo a half turn it is unwrapped by half turns first;
    a folded magnitude has twice its yaw's frequency wherever the yaw crosses zero, so
    its frequency ratio is not the yaw's and is left NaN."""
    if ambiguity == YAW_MODULO_HALF_TURN:
        clean = clean_trace(yaw)
        unwrapped = 0.5 * np.unwrap(2.0 * clean.value)
        return yaw_signature(swing, Trace(clean.time_s, unwrapped, yaw.name))
    signature = yaw_signature(swing, yaw)
    return YawSignature(signature.swing_frequency_rad_s, math.nan, math.nan,
                        signature.extreme_phase_deg, signature.extremes)
