"""The pure divergence detector on analytic signals and on the physics' own traces."""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_interfaces.msg import DivergenceStatus
from slung_sim.errors import SlungSimError
from slung_sim.monitor import divergence
from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_INSUFFICIENT_DATA,
    STATE_STABLE,
    TRIGGER_AMPLITUDE,
    TRIGGER_GROWTH_RATE,
    DetectorConfig,
    DivergenceDetector,
    detect_over_trace,
    time_to_threshold_s,
)
from slung_sim.physics.cases import case_config
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.presets import load_preset

NOISE_RAD = math.radians(0.5)


def test_state_and_trigger_codes_are_the_message_constants() -> None:
    assert divergence.STATE_INSUFFICIENT_DATA == DivergenceStatus.STATE_INSUFFICIENT_DATA
    assert divergence.STATE_STABLE == DivergenceStatus.STATE_STABLE
    assert divergence.STATE_GROWING == DivergenceStatus.STATE_GROWING
    assert divergence.STATE_DIVERGED == DivergenceStatus.STATE_DIVERGED
    assert divergence.TRIGGER_NONE == DivergenceStatus.TRIGGER_NONE
    assert divergence.TRIGGER_AMPLITUDE == DivergenceStatus.TRIGGER_AMPLITUDE
    assert divergence.TRIGGER_GROWTH_RATE == DivergenceStatus.TRIGGER_GROWTH_RATE


def exponential_swing(growth_rate_per_s: float, amplitude_rad: float = 0.2,
                      frequency_rad_s: float = 4.5, duration_s: float = 40.0,
                      dt_s: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(round(duration_s / dt_s) + 1) * dt_s
    return t, amplitude_rad * np.exp(growth_rate_per_s * t) * np.cos(frequency_rad_s * t)


@pytest.mark.parametrize('growth_rate_per_s', [-0.02, 0.0, 0.01, 0.03])
def test_estimates_match_an_exponential_envelope(growth_rate_per_s: float) -> None:
    t, x = exponential_swing(growth_rate_per_s)
    trace = detect_over_trace(t, x, DetectorConfig(amplitude_threshold_rad=5.0))
    assert trace.frequency_rad_s[-1] == pytest.approx(4.5, rel=2e-3)
    assert trace.growth_rate_per_s[-1] == pytest.approx(growth_rate_per_s, abs=5e-4)
    expected = STATE_GROWING if growth_rate_per_s >= 0.004 else STATE_STABLE
    assert trace.state[-1] == expected


def test_time_to_threshold_is_that_of_the_exponential() -> None:
    assert time_to_threshold_s(0.1, 0.05, 0.4) == pytest.approx(math.log(4.0) / 0.05)
    assert time_to_threshold_s(0.5, 0.05, 0.4) == 0.0
    assert time_to_threshold_s(0.1, -0.01, 0.4) == math.inf
    assert math.isnan(time_to_threshold_s(math.nan, 0.01, 0.4))
    t, x = exponential_swing(0.02, amplitude_rad=0.1)
    trace = detect_over_trace(t, x, DetectorConfig(amplitude_threshold_rad=1.0))
    # The predicted crossing time plus the current time is the true crossing time.
    true_crossing_s = math.log(1.0 / 0.1) / 0.02
    predicted = t[-1] + trace.time_to_threshold_s[-1]
    assert predicted == pytest.approx(true_crossing_s, rel=0.03)


def test_amplitude_threshold_sets_diverged_and_latches() -> None:
    t, x = exponential_swing(0.05, amplitude_rad=0.1, duration_s=60.0)
    config = DetectorConfig(amplitude_threshold_rad=0.8)
    trace = detect_over_trace(t, x, config)
    first = trace.first_time_in(STATE_DIVERGED)
    crossing_s = math.log(0.8 / 0.1) / 0.05
    # Found within one period of the envelope reaching the threshold.
    assert crossing_s - 0.1 <= first <= crossing_s + 2 * math.pi / 4.5
    after = trace.time_s >= first
    assert np.all(trace.state[after] == STATE_DIVERGED)
    assert np.all(trace.trigger[after] == TRIGGER_AMPLITUDE)
    growing = trace.first_time_in(STATE_GROWING)
    assert growing < first
    assert trace.trigger[np.searchsorted(trace.time_s, growing)] == TRIGGER_GROWTH_RATE


def test_growth_hysteresis_holds_between_clear_and_threshold() -> None:
    config = DetectorConfig(growth_rate_threshold_per_s=0.01, growth_rate_clear_per_s=0.002)
    dt_s = 0.002
    t = np.arange(int(90.0 / dt_s) + 1) * dt_s
    # Envelope growth 0.03 1/s for 30 s, then 0.006 1/s: between clear and threshold.
    log_envelope = 0.03 * np.minimum(t, 30.0) + 0.006 * np.maximum(t - 30.0, 0.0)
    x = 0.1 * np.exp(log_envelope) * np.cos(4.5 * t)
    after_strong = detect_over_trace(t, x, config)
    assert after_strong.state[np.searchsorted(t, 29.0)] == STATE_GROWING
    assert after_strong.growth_rate_per_s[-1] == pytest.approx(0.006, abs=5e-4)
    assert after_strong.state[-1] == STATE_GROWING          # held by the hysteresis
    alone = detect_over_trace(*exponential_swing(0.006, duration_s=60.0), config)
    assert alone.state[-1] == STATE_STABLE                  # never reached the threshold


def test_nan_samples_are_skipped_and_counted() -> None:
    t, x = exponential_swing(0.0)
    holes = x.copy()
    lost = np.zeros(t.size, dtype=bool)
    lost[1000:1400] = True       # a lost track for 0.8 s
    lost[5000::97] = True        # and scattered lost frames
    holes[lost] = np.nan
    trace = detect_over_trace(t, holes)
    assert trace.nan_sample_count == int(lost.sum())
    assert trace.state[-1] == STATE_STABLE
    assert trace.growth_rate_per_s[-1] == pytest.approx(0.0, abs=5e-4)


def test_repeated_samples_are_ignored_and_time_going_back_clears() -> None:
    t, x = exponential_swing(0.0, duration_s=20.0)
    detector = DivergenceDetector(DetectorConfig())
    for ti, xi in zip(t, x):
        detector.update(ti, xi)
        detector.update(ti, xi)            # a re-sent state after a timeout
    assert detector.repeated_sample_count == t.size
    assert detector.verdict.state == STATE_STABLE
    verdict = detector.update(0.0, x[0])  # the source restarted
    assert detector.window_reset_count == 1
    assert verdict.state == STATE_INSUFFICIENT_DATA
    assert verdict.window_sample_count == 1


def test_streaming_and_whole_trace_verdicts_agree() -> None:
    t, x = exponential_swing(0.01, duration_s=20.0)
    trace = detect_over_trace(t, x)
    detector = DivergenceDetector(DetectorConfig())
    states = [detector.update(ti, xi).state for ti, xi in zip(t, x)]
    np.testing.assert_array_equal(trace.state, states)
    changes = [states[i] for i in range(1, len(states)) if states[i] != states[i - 1]]
    assert [v.state for v in trace.transitions] == changes
    assert changes, 'the trace should go from INSUFFICIENT_DATA to a verdict'


@pytest.mark.parametrize('bad, reason', [
    (dict(window_s=0.0), 'window_s'),
    (dict(growth_rate_clear_per_s=0.01, growth_rate_threshold_per_s=0.005),
     'growth_rate_clear_per_s'),
    (dict(growth_rate_threshold_per_s=-0.01), 'growth_rate_threshold_per_s'),
    (dict(min_amplitude_rad=1.0, amplitude_threshold_rad=0.5), 'min_amplitude_rad'),
    (dict(amplitude_confirm_samples=0), 'amplitude_confirm_samples'),
    (dict(min_cycles=math.nan), 'min_cycles'),
    (dict(no_such_setting=1.0), 'no_such_setting'),
])
def test_bad_settings_are_rejected_with_their_reason(bad: dict, reason: str) -> None:
    with pytest.raises(SlungSimError, match=reason):
        DetectorConfig.from_parameters(bad)


def test_round_trip_of_parameters() -> None:
    config = DetectorConfig(window_s=12.0, min_cycles=4.0)
    assert DetectorConfig.from_parameters(config.to_parameters()) == config
    # An integer given for a float parameter (YAML "window_s: 12") is that float.
    assert DetectorConfig.from_parameters({'window_s': 12}).window_s == 12.0


# -- the physics' own traces: the paper's cases ------------------------------------------
@pytest.fixture(scope='module')
def base():
    return load_preset('conex_42in')


def case_trace(case: int, base, **changes):
    config = case_config(case, base.replace(**changes) if changes else base,
                         gain_s=base.forcing_gain_s if case == 4 else None)
    trajectory = simulate(config)
    assert trajectory.ok, trajectory.message
    return trajectory


@pytest.mark.slow
@pytest.mark.parametrize('case', [1, 2])
@pytest.mark.parametrize('start_deg', [30.0, 5.0])
def test_no_false_alarm_on_stable_cases_with_noise(base, case: int, start_deg: float) -> None:
    trajectory = case_trace(case, base, initial_angle_rad=math.radians(start_deg))
    for seed in range(5):
        noisy = trajectory.swing_angle_rad + np.random.default_rng(seed).normal(
            0.0, NOISE_RAD, trajectory.swing_angle_rad.size)
        trace = detect_over_trace(trajectory.time_s, noisy)
        assert math.isnan(trace.alert_time_s), (seed, trace.transitions)
        assert trace.state[-1] == STATE_STABLE


#: Case 3 starts at 5 deg: from the preset's 30 deg the swing's own frequency is detuned
#: from the sine's by the large amplitude and it grows only 4% in 50 s, which no growth
#: threshold can tell from noise; near resonance from 5 deg it grows by half in 20 s.
#: Case 4 from the preset's start, with the preset's gain.
@pytest.mark.slow
@pytest.mark.parametrize('case, start_deg', [(3, 5.0), (4, 30.0)])
def test_amplifying_cases_are_flagged_with_and_without_noise(base, case: int,
                                                             start_deg: float) -> None:
    trajectory = case_trace(case, base, initial_angle_rad=math.radians(start_deg))
    for seed in (None, 0, 1):
        angle = trajectory.swing_angle_rad
        if seed is not None:
            angle = angle + np.random.default_rng(seed).normal(0.0, NOISE_RAD, angle.size)
        trace = detect_over_trace(trajectory.time_s, angle)
        assert trace.alert_time_s < 15.0, (seed, trace.transitions)
        assert trace.state[-1] in (STATE_GROWING, STATE_DIVERGED)
