"""Between sightings: a pendulum-aware prediction of the angle, and a gate on re-sightings.

Pure numpy; no rclpy. :class:`SwingPredictor` fits the last tracked stretch of the
angle with a sinusoid about a mean, ``theta = C + A cos(w t) + B sin(w t)`` (the small-
swing pendulum; ``w`` by a search over the periods the track allows, then linear least
squares), when the load stops being found. While the fit holds, a frame without the load
is marked **occluded** and gets the model's angle as ``predicted_angle_rad``: never as a
measurement (its swing and trailing angles stay NaN). A re-sighting farther from the
prediction than the gate is not accepted as the load (a distractor, a person, a decoy);
the gate opens again after :data:`GATE_RELEASE_FRAMES` refused frames in a row, for a
model that has gone stale. How it is used is in docs/vision.md ("Occlusion").
"""
from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from slung_vision.tracking.config import FrameMeasurement

#: Tracked stretch the model is fitted to, at most [s].
FIT_WINDOW_S: float = 8.0

#: Least tracked samples, and least periods they must span, for a model [-].
MIN_FIT_SAMPLES: int = 20
MIN_FIT_PERIODS: float = 1.0

#: Largest RMS residual of a usable model [rad] (about 1 deg).
MAX_FIT_RMS_RAD: float = math.radians(1.0)

#: Longest gap predicted, in periods of the model [-]: beyond, the phase is a guess.
MAX_GAP_PERIODS: float = 3.0

#: Half-width of the gate on a re-sighting: this plus 3 x the model's RMS residual, plus
#: the drift of a 2 % error of the period over the gap [rad].
GATE_RAD: float = math.radians(4.0)

#: A gate that refused this many re-sightings in a row opens (the model is stale) [-].
GATE_RELEASE_FRAMES: int = 10


class SwingModel(NamedTuple):
    """``theta(t) = mean + a cos(w (t - t0)) + b sin(w (t - t0))`` fitted to a stretch."""

    omega_rad_s: float
    mean_rad: float
    a_rad: float
    b_rad: float
    t0_s: float
    rms_rad: float
    last_s: float

    def angle_rad(self, time_s: float) -> float:
        phase = self.omega_rad_s * (time_s - self.t0_s)
        return self.mean_rad + self.a_rad * math.cos(phase) + self.b_rad * math.sin(phase)

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.omega_rad_s


def fit_swing(time_s: np.ndarray, angle_rad: np.ndarray) -> SwingModel | None:
    """The sinusoid about a mean that fits a tracked stretch best, or None.

    The angular frequency is searched on a grid of periods from 4 samples to the
    stretch's length over :data:`MIN_FIT_PERIODS`, then refined by a finer grid about
    the best; for each, the mean and the two amplitudes are linear least squares.
    """
    if time_s.size < MIN_FIT_SAMPLES:
        return None
    t0 = float(time_s[-1])
    t = time_s - t0
    span = float(t[-1] - t[0])
    step = float(np.median(np.diff(time_s)))
    if span <= 0.0 or step <= 0.0:
        return None

    def solve(omega: float) -> tuple[float, np.ndarray]:
        design = np.column_stack([np.ones_like(t), np.cos(omega * t), np.sin(omega * t)])
        coefficients, *_ = np.linalg.lstsq(design, angle_rad, rcond=None)
        residual = angle_rad - design @ coefficients
        return float(np.sqrt(np.mean(residual ** 2))), coefficients

    longest, shortest = span / MIN_FIT_PERIODS, 4.0 * step
    if longest <= shortest:
        return None
    omegas = 2.0 * math.pi / np.geomspace(longest, shortest, 200)
    rms = [solve(float(w))[0] for w in omegas]
    best = int(np.argmin(rms))
    low, high = omegas[max(0, best - 1)], omegas[min(len(omegas) - 1, best + 1)]
    fine = np.linspace(low, high, 41)
    errors = [solve(float(w))[0] for w in fine]
    omega = float(fine[int(np.argmin(errors))])
    error, (mean, a, b) = solve(omega)
    return SwingModel(omega, float(mean), float(a), float(b), t0, error, t0)


class SwingPredictor:
    """Marks frames without the load as occluded while a fitted swing predicts it, and
    gates re-sightings on the prediction (see the module).

    Parameters
    ----------
    camera_view : str
        ``'axial'`` (the swing angle) or ``'side'`` (the trailing angle).
    in_view : callable, optional
        ``in_view(angle_rad) -> bool``: whether the load at that angle would be wholly
        in the frame; a prediction out of view is not an occlusion (the frame is only
        lost).
    """

    def __init__(self, camera_view: str,
                 in_view: Callable[[float], bool] | None = None) -> None:
        self.camera_view = camera_view
        self._in_view = in_view
        self._samples: deque[tuple[float, float]] = deque()
        self._model: SwingModel | None = None
        self._gap_frames = 0
        self._refused_in_a_row = 0
        #: Frames marked occluded, and re-sightings refused by the gate [-].
        self.occluded = 0
        self.refused = 0

    def _angle(self, m: FrameMeasurement) -> float:
        return m.view_angle_rad(self.camera_view)

    def filter(self, measurement: FrameMeasurement) -> FrameMeasurement:
        """The frame's measurement as reported: as it is, or lost and marked occluded with
        the model's angle, or refused by the gate (then lost, occluded)."""
        angle = self._angle(measurement)
        time_s = measurement.time_s
        if measurement.lost or not math.isfinite(angle):
            return self._predicted(measurement, time_s) if measurement.lost else measurement
        if self._gap_frames and self._model is not None and self._usable(time_s):
            predicted = self._model.angle_rad(time_s)
            if abs(angle - predicted) > self._gate_rad(time_s) \
                    and self._refused_in_a_row < GATE_RELEASE_FRAMES:
                self._refused_in_a_row += 1
                self.refused += 1
                lost = FrameMeasurement.lost_frame(measurement.frame_index, time_s)
                return self._predicted(lost, time_s)
        if self._refused_in_a_row >= GATE_RELEASE_FRAMES:
            self._samples.clear()   # the gate opened: the old stretch no longer holds
        self._gap_frames = 0
        self._refused_in_a_row = 0
        self._model = None
        self._samples.append((time_s, angle))
        while self._samples and self._samples[0][0] < time_s - FIT_WINDOW_S:
            self._samples.popleft()
        return measurement

    def _usable(self, time_s: float) -> bool:
        model = self._model
        return (model is not None and model.rms_rad <= MAX_FIT_RMS_RAD
                and time_s - model.last_s <= MAX_GAP_PERIODS * model.period_s)

    def _gate_rad(self, time_s: float) -> float:
        assert self._model is not None
        model = self._model
        amplitude = math.hypot(model.a_rad, model.b_rad)
        drift = 0.02 * model.omega_rad_s * (time_s - model.last_s) * amplitude
        return GATE_RAD + 3.0 * model.rms_rad + drift

    def _predicted(self, lost: FrameMeasurement, time_s: float) -> FrameMeasurement:
        if self._gap_frames == 0:
            self._model = self._fit()
        self._gap_frames += 1
        if not self._usable(time_s):
            return lost
        assert self._model is not None
        predicted = self._model.angle_rad(time_s)
        if self._in_view is not None and not self._in_view(predicted):
            return lost
        self.occluded += 1
        return replace(lost, occluded=True, predicted_angle_rad=predicted)

    def _fit(self) -> SwingModel | None:
        if len(self._samples) < MIN_FIT_SAMPLES:
            return None
        data = np.array(self._samples)
        model = fit_swing(data[:, 0], data[:, 1])
        if model is None or data[-1, 0] - data[0, 0] < MIN_FIT_PERIODS * model.period_s:
            return None
        return model
