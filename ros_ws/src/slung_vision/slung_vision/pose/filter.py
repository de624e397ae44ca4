"""A causal filter on a pose estimator's angles, and the estimator wrapped with it.

Pure numpy; no rclpy. :class:`AlphaBetaFilter` is a constant-velocity alpha-beta
tracker per angle (a steady-state Kalman filter for a constant-velocity model), one
frame a step. Yaw is unwrapped against the prediction by its period (2 pi unambiguous,
pi modulo a half turn; a folded magnitude is filtered as it is). A lost frame passes
through as lost and the filter coasts on its prediction; after more than
``max_gap_frames`` lost frames in a row it restarts from the next measurement.

Delay: the alpha-beta tracker follows a ramp without lag in steady state, so its delay
tends to 0 frames at low frequency (:attr:`AlphaBetaFilter.delay_frames` is 0); at a
frequency f [cycles a frame] its phase delay is :meth:`AlphaBetaFilter.delay_frames_at`.
With the default gains (alpha 0.5, beta 1/6): 0.035 frames at 0.01 cycles a frame, 0.14
at 0.02, 0.64 at 0.05 (where it also overshoots, gain 1.16); a 0.7 Hz swing at 30 fps
(0.023) is delayed ~0.17 frames. White noise on the angles is reduced by
:meth:`AlphaBetaFilter.noise_ratio` (0.64 RMS out over RMS in).
:class:`NoFilter` passes the measurements unchanged (delay 0).
"""
from __future__ import annotations

import cmath
import math
from typing import Protocol

import numpy as np

from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseEstimator, PoseMeasurement, PoseStatus, YawAmbiguity

_ANGLES = ('roll_rad', 'pitch_rad', 'yaw_rad')


class PoseFilter(Protocol):
    """A causal filter on measurements, one frame a call."""

    @property
    def delay_frames(self) -> float: ...

    def update(self, measurement: PoseMeasurement) -> PoseMeasurement: ...


class NoFilter:
    """Measurements unchanged, delay 0."""

    @property
    def delay_frames(self) -> float:
        """0 frames."""
        return 0.0

    def update(self, measurement: PoseMeasurement) -> PoseMeasurement:
        """``measurement`` itself."""
        return measurement


def _period_rad(ambiguity: YawAmbiguity) -> float:
    if ambiguity is YawAmbiguity.UNAMBIGUOUS:
        return 2.0 * math.pi
    if ambiguity is YawAmbiguity.MODULO_HALF_TURN:
        return math.pi
    return math.inf


class AlphaBetaFilter:
    """Constant-velocity alpha-beta tracker on roll, pitch and yaw (module docstring).

    Parameters
    ----------
    alpha, beta : float
        Position and velocity gains, 0 < alpha < 1, 0 < beta < 4 - 2 alpha (stable);
        the default beta is Benedict-Bordner's alpha^2 / (2 - alpha).
    max_gap_frames : int
        Lost frames in a row after which the filter restarts.
    """

    def __init__(self, alpha: float = 0.5, beta: float | None = None,
                 max_gap_frames: int = 2) -> None:
        beta = alpha * alpha / (2.0 - alpha) if beta is None else beta
        if not (0.0 < alpha < 1.0 and 0.0 < beta < 4.0 - 2.0 * alpha):
            raise SlungVisionError(f'alpha-beta filter: alpha={alpha!r}, beta={beta!r} must '
                                   'satisfy 0 < alpha < 1, 0 < beta < 4 - 2 alpha')
        if int(max_gap_frames) != max_gap_frames or max_gap_frames < 0:
            raise SlungVisionError(f'alpha-beta filter: max_gap_frames={max_gap_frames!r} '
                                   'must be a non-negative integer')
        self.alpha, self.beta, self.max_gap_frames = float(alpha), float(beta), max_gap_frames
        self._value: np.ndarray | None = None
        self._rate = np.zeros(3)
        self._gap = 0

    def reset(self) -> None:
        """Forget the state."""
        self._value, self._rate, self._gap = None, np.zeros(3), 0

    def _response(self, frequency_per_frame: float) -> complex:
        """H(e^{j w}) of the measurement-to-estimate transfer function."""
        a, b = self.alpha, self.beta
        z = cmath.exp(1j * 2.0 * math.pi * frequency_per_frame)
        # x_k = (1-a)(x + v)_{k-1} + a z_k ; v_k = v_{k-1} + b (z_k - x_{k-1} - v_{k-1})
        transition = np.array([[1.0 - a, 1.0 - a], [-b, 1.0 - b]])
        gain = np.array([a, b])
        state = np.linalg.solve(np.eye(2) - transition / z, gain)
        return complex(state[0])

    def delay_frames_at(self, frequency_per_frame: float) -> float:
        """The filter's phase delay at ``frequency_per_frame`` (cycles a frame) [frames]."""
        if not 0.0 < frequency_per_frame < 0.5:
            raise SlungVisionError('frequency_per_frame must lie in (0, 0.5)')
        phase = cmath.phase(self._response(frequency_per_frame))
        return -phase / (2.0 * math.pi * frequency_per_frame)

    def noise_ratio(self) -> float:
        """RMS of the filtered white noise over that of the input."""
        frequencies = (np.arange(4096) + 0.5) / 8192.0
        power = [abs(self._response(float(f))) ** 2 for f in frequencies]
        return math.sqrt(float(np.mean(power)))

    @property
    def delay_frames(self) -> float:
        """0: the tracker follows a ramp without lag (group delay at low frequency)."""
        return 0.0

    def update(self, measurement: PoseMeasurement) -> PoseMeasurement:
        """The filtered measurement of this frame (lost frames pass through as lost)."""
        if measurement.status is not PoseStatus.OK:
            self._gap += 1
            if self._value is not None:
                self._value = self._value + self._rate
            if self._gap > self.max_gap_frames:
                self.reset()
            return measurement
        self._gap = 0
        period = _period_rad(measurement.yaw_ambiguity)
        raw = np.array([getattr(measurement, name) for name in _ANGLES], dtype=float)
        known = np.isfinite(raw)
        if self._value is None or not np.array_equal(np.isfinite(self._value), known):
            self._value, self._rate = raw.copy(), np.zeros(3)
            return measurement
        predicted = self._value + self._rate
        residual = raw - predicted
        if math.isfinite(period):
            residual[2] = (residual[2] + 0.5 * period) % period - 0.5 * period
        residual[~known] = 0.0
        self._value = predicted + self.alpha * residual
        self._rate = self._rate + self.beta * residual
        out = self._value.copy()
        if math.isfinite(period):
            out[2] = (out[2] + 0.5 * period) % period - 0.5 * period
        out[~known] = math.nan
        return measurement._replace(roll_rad=float(out[0]), pitch_rad=float(out[1]),
                                    yaw_rad=float(out[2]))


class FilteredEstimator:
    """A :class:`~slung_vision.pose.base.PoseEstimator` with a :class:`PoseFilter` on its
    output; its delay is the two delays added."""

    def __init__(self, estimator: PoseEstimator, pose_filter: PoseFilter) -> None:
        self._estimator, self._filter = estimator, pose_filter

    @property
    def estimator(self) -> PoseEstimator:
        """The unfiltered estimator."""
        return self._estimator

    @property
    def delay_frames(self) -> float:
        """The estimator's delay plus the filter's [frames]."""
        return self._estimator.delay_frames + self._filter.delay_frames

    @property
    def yaw_ambiguity(self) -> YawAmbiguity:
        """The estimator's."""
        return self._estimator.yaw_ambiguity

    @property
    def measures_swing(self) -> bool:
        """The estimator's."""
        return self._estimator.measures_swing

    def measure(self, image: np.ndarray, frame_index: int) -> PoseMeasurement:
        """The filtered measurement of one frame."""
        return self._filter.update(self._estimator.measure(image, frame_index))
