"""The pitch about its trailing angle and the conical amplitude (slung_sim.monitor.conical),
against closed forms: a planar swing has conical amplitude 0, an ellipse of semi-axes
a >= b (any tilt) has b, a growing cone is GROWING, and the pitch monitor judges the
pitch about its running mean."""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_sim.monitor.conical import (
    ConicalWatch,
    RunningMean,
    conical_amplitude_rad,
)
from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_INSUFFICIENT_DATA,
    STATE_STABLE,
    DetectorConfig,
)
from slung_sim.monitor.watched_angle import (
    PITCH_DETECTOR_DEFAULTS,
    WatchedAngle,
    detect_angle_over_trace,
)

OMEGA = 4.5      # about the 42-inch roll frequency [rad/s]


def _ellipse(a: float, b: float, tilt: float, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Two whole periods of an ellipse of semi-axes a, b turned by ``tilt``."""
    phase = np.linspace(0.0, 4.0 * math.pi, n, endpoint=False)
    x, y = a * np.cos(phase), b * np.sin(phase)
    c, s = math.cos(tilt), math.sin(tilt)
    return c * x - s * y, s * x + c * y


@pytest.mark.parametrize('tilt', [0.0, 0.3, -1.1, 0.5 * math.pi])
def test_the_conical_amplitude_of_an_ellipse_is_its_minor_semi_axis(tilt: float) -> None:
    swing, pitch = _ellipse(0.3, 0.07, tilt)
    assert conical_amplitude_rad(swing, pitch) == pytest.approx(0.07, rel=1e-12)
    # ...whichever axis is the swing's, and with the mean taken off.
    assert conical_amplitude_rad(pitch + 0.06, swing) == pytest.approx(0.07, rel=1e-12)


@pytest.mark.parametrize('tilt', [0.0, 0.2, 0.5 * math.pi])
def test_a_planar_swing_has_conical_amplitude_zero(tilt: float) -> None:
    swing, pitch = _ellipse(0.3, 0.0, tilt)
    assert conical_amplitude_rad(swing, pitch + 0.05) == pytest.approx(0.0, abs=1e-9)
    assert math.isnan(conical_amplitude_rad([0.1, 0.2], [0.0, 0.0]))


def test_the_running_mean_is_the_window_mean() -> None:
    mean = RunningMean(window_s=2.0)
    t = np.arange(0.0, 10.0, 0.01)
    values = 0.06 + 0.01 * np.sin(3.0 * t)
    for time_s, value in zip(t, values):
        latest = mean.update(float(time_s), float(value))
    window = values[t >= t[-1] - 2.0]
    assert latest == pytest.approx(float(np.mean(window)), abs=1e-15)
    assert mean.update(10.5, math.nan) == latest           # NaN is skipped
    assert math.isnan(RunningMean(1.0).mean)
    mean.update(0.0, 1.0)                                   # time went back: cleared
    assert mean.mean == 1.0


def _run(watch: ConicalWatch, swing_amp, pitch_amp, duration_s: float = 30.0,
         dt: float = 0.005, trailing: float = 0.06):
    verdict = watch.verdict
    for time_s in np.arange(0.0, duration_s, dt):
        swing = swing_amp(time_s) * math.cos(OMEGA * time_s)
        pitch = trailing + pitch_amp(time_s) * math.sin(OMEGA * time_s)
        verdict = watch.update(float(time_s), swing, pitch)
    return verdict


def test_a_steady_cone_is_stable_with_its_minor_semi_axis() -> None:
    verdict = _run(ConicalWatch(DetectorConfig()), lambda t: 0.3, lambda t: 0.08)
    assert verdict.state == STATE_STABLE
    assert verdict.amplitude_rad == pytest.approx(0.08, rel=2e-3)
    assert abs(verdict.growth_rate_per_s) < 1e-3
    assert verdict.mean_pitch_rad == pytest.approx(0.06, abs=2e-3)


def test_a_planar_swing_is_stable_at_zero() -> None:
    verdict = _run(ConicalWatch(DetectorConfig()), lambda t: 0.3, lambda t: 0.0)
    assert verdict.state == STATE_STABLE
    assert verdict.amplitude_rad == pytest.approx(0.0, abs=1e-6)


def test_an_opening_cone_is_growing_and_then_diverged() -> None:
    sigma = 0.05
    config = DetectorConfig(amplitude_threshold_rad=0.35)
    watch = ConicalWatch(config)
    verdict = _run(watch, lambda t: 0.3, lambda t: 0.06 * math.exp(sigma * t),
                   duration_s=25.0)
    assert verdict.state == STATE_GROWING
    assert verdict.growth_rate_per_s == pytest.approx(sigma, rel=0.05)
    # Past the threshold (the minor semi-axis, the pitch's, reaches 0.35 rad): DIVERGED.
    verdict = _run(ConicalWatch(config), lambda t: 0.6, lambda t: 0.06 * math.exp(sigma * t),
                   duration_s=40.0)
    assert verdict.state == STATE_DIVERGED


def test_no_pitch_is_insufficient_data() -> None:
    watch = ConicalWatch(DetectorConfig())
    for time_s in np.arange(0.0, 20.0, 0.01):
        verdict = watch.update(float(time_s), 0.3 * math.cos(OMEGA * time_s), math.nan)
    assert verdict.state == STATE_INSUFFICIENT_DATA and math.isnan(verdict.amplitude_rad)


def test_the_pitch_is_judged_about_its_trailing_angle() -> None:
    """A steady pitch oscillation of 1 deg about a 6 deg trailing angle: amplitude 1 deg
    (not 7), stable; a growing one is GROWING."""
    t = np.arange(0.0, 40.0, 0.005)
    trailing = math.radians(6.0)
    steady = trailing + math.radians(1.0) * np.sin(OMEGA * t)
    trace = detect_angle_over_trace(t, steady, WatchedAngle.PITCH)
    assert trace.state[-1] == STATE_STABLE
    assert trace.amplitude_rad[-1] == pytest.approx(math.radians(1.0), rel=0.02)
    growing = trailing + math.radians(0.5) * np.exp(0.05 * t) * np.sin(OMEGA * t)
    trace = detect_angle_over_trace(t, growing, WatchedAngle.PITCH)
    assert trace.state[-1] == STATE_GROWING
    assert WatchedAngle.from_name('pitch') is WatchedAngle.PITCH
    assert WatchedAngle.PITCH.message_field == 'pitch_angle_rad'
    assert WatchedAngle.PITCH.status_topic == '/slung/divergence/pitch'
    assert WatchedAngle.PITCH.detector_defaults == PITCH_DETECTOR_DEFAULTS


def test_the_swing_frequency_may_be_given() -> None:
    """The swing monitor hands its detector's frequency on: the same amplitude."""
    config = DetectorConfig()
    given, estimated = ConicalWatch(config), ConicalWatch(config)
    for time_s in np.arange(0.0, 30.0, 0.005):
        swing = 0.3 * math.cos(OMEGA * time_s)
        pitch = 0.06 + 0.08 * math.sin(OMEGA * time_s)
        a = given.update(float(time_s), swing, pitch, OMEGA)
        b = estimated.update(float(time_s), swing, pitch)
    assert a.state == b.state == STATE_STABLE
    assert a.amplitude_rad == pytest.approx(b.amplitude_rad, rel=2e-3)
    assert a.amplitude_rad == pytest.approx(0.08, rel=2e-3)


def test_the_orbit_semi_axes_are_the_ellipses_whatever_its_tilt():
    from slung_sim.monitor.conical import orbit_semi_axes_rad
    phase = np.linspace(0.0, 4.0 * np.pi, 4000, endpoint=False)   # two whole periods
    tilt = 0.4
    a, b = 0.09, 0.03
    u, v = a * np.cos(phase), b * np.sin(phase)
    swing = u * math.cos(tilt) - v * math.sin(tilt)
    pitch = u * math.sin(tilt) + v * math.cos(tilt) + 0.1
    axes = orbit_semi_axes_rad(swing, pitch)
    assert axes.major_rad == pytest.approx(a, rel=1e-12)
    assert axes.minor_rad == pytest.approx(b, rel=1e-12)
    assert conical_amplitude_rad(swing, pitch) == axes.minor_rad
