"""Frequency, envelope, growth and damping on signals with known answers."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis

DT = 0.001


def signal(duration=20.0, omega=4.43, growth=0.0, phase=0.3, amplitude=0.5, dt=DT):
    t = np.arange(round(duration / dt) + 1) * dt
    return t, amplitude * np.exp(growth * t) * np.cos(omega * t + phase)


@pytest.mark.parametrize("omega", [2.0, 3.7, 4.4321, 4.51, 9.99])
@pytest.mark.parametrize("phase", [0.0, 1.1])
def test_dominant_frequency_beats_the_bin_width(omega, phase):
    t, x = signal(duration=10.0, omega=omega, phase=phase)
    bin_width = 2 * math.pi / t[-1]
    estimate = analysis.dominant_frequency_rad_s(t, x)
    assert abs(estimate - omega) < 1e-2 * bin_width  # a hundredth of a bin


def test_dominant_frequency_with_noise_and_an_offset():
    t, x = signal(duration=30.0, omega=3.7)
    noisy = x + 0.2 + np.random.default_rng(3).normal(0.0, 0.05, t.size)
    assert analysis.dominant_frequency_rad_s(t, noisy) == pytest.approx(3.7, rel=1e-3)


def test_non_uniform_sampling_is_resampled():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.5, 1.5, 20000)) * DT
    x = np.sin(4.2 * t)
    assert analysis.dominant_frequency_rad_s(t, x) == pytest.approx(4.2, rel=1e-4)
    grid, _, dt = analysis.uniform_samples(t, x)
    assert np.allclose(np.diff(grid), dt)


@pytest.mark.parametrize("t,x", [
    (np.arange(10) * DT, np.sin(np.arange(10))),            # too few samples
    (np.arange(1000) * DT, np.zeros(1000)),                  # no variation
    signal(duration=1.0, omega=4.4),                         # < two cycles
])
def test_degenerate_windows_give_nan(t, x):
    assert math.isnan(analysis.dominant_frequency_rad_s(t, x))


def test_degenerate_windows_give_nan_for_envelope_and_growth():
    t, x = signal(duration=0.5)
    assert math.isnan(analysis.growth_rate(t, x).growth_rate_per_s)
    assert math.isnan(analysis.damping_ratio(t, x))
    assert math.isnan(analysis.logarithmic_decrement(t, x))
    assert math.isnan(analysis.amplitude_at(t, x, 0.5))
    assert analysis.peak_envelope(t[:2], x[:2])[0].size == 0
    assert math.isnan(analysis.mean_period_s(t, x))


@pytest.mark.parametrize("t,x,message", [
    (np.zeros(5), np.zeros(4), "one length"),
    (np.zeros((2, 3)), np.zeros((2, 3)), "1-D"),
    (np.arange(5.0), np.array([0, 1, np.nan, 1, 0]), "non-finite"),
    (np.array([0.0, 1.0, 1.0, 2.0]), np.zeros(4), "strictly increase"),
])
def test_malformed_input_raises(t, x, message):
    for function in (analysis.dominant_frequency_rad_s, analysis.peak_envelope,
                     analysis.growth_rate, analysis.damping_ratio):
        with pytest.raises(SlungSimError, match=message):
            function(t, x)


@pytest.mark.parametrize("growth", [-0.05, 0.0, 0.02])
def test_envelope_growth_rate_and_factor(growth):
    omega = 4.4
    t, x = signal(duration=30.0, omega=omega, growth=growth)
    peak_times, amplitudes = analysis.peak_envelope(t, x)
    # Peaks of A e^{s t} cos(w t) sit a hair off the cosine's: compare with the envelope.
    np.testing.assert_allclose(amplitudes, 0.5 * np.exp(growth * peak_times), rtol=2e-4)
    assert peak_times.size == pytest.approx(2 * 30.0 * omega / (2 * math.pi), abs=2)
    rate = analysis.growth_rate(t, x)
    assert rate.growth_rate_per_s == pytest.approx(growth, abs=1e-5)
    assert rate.growth_factor_per_cycle == pytest.approx(math.exp(growth * 2 * math.pi / omega),
                                                         rel=1e-4)


@pytest.mark.parametrize("zeta", [0.001, 0.02, 0.1])
def test_logarithmic_decrement_and_damping_ratio_of_a_damped_oscillator(zeta):
    omega_n = 4.5
    omega_d = omega_n * math.sqrt(1 - zeta ** 2)
    t = np.arange(40001) * DT
    x = np.exp(-zeta * omega_n * t) * np.cos(omega_d * t)
    delta = 2 * math.pi * zeta / math.sqrt(1 - zeta ** 2)
    assert analysis.logarithmic_decrement(t, x) == pytest.approx(delta, rel=2e-3)
    assert analysis.damping_ratio(t, x) == pytest.approx(zeta, rel=2e-3)


def test_amplitude_at_takes_the_latest_peak_before_the_query():
    t, x = signal(duration=20.0, growth=0.01)
    peak_times, amplitudes = analysis.peak_envelope(t, x)
    query = 0.5 * (peak_times[5] + peak_times[6])
    assert analysis.amplitude_at(t, x, query) == amplitudes[5]
    assert math.isnan(analysis.amplitude_at(t, x, 0.1))


def test_hysteresis_keeps_noise_from_splitting_half_cycles():
    t, x = signal(duration=20.0, omega=4.4)
    noisy = x + np.random.default_rng(7).normal(0.0, 0.005, t.size)
    clean_times, _ = analysis.peak_envelope(t, x)
    noisy_times, noisy_amplitudes = analysis.peak_envelope(t, noisy)
    assert noisy_times.size == clean_times.size
    np.testing.assert_allclose(noisy_amplitudes, 0.5, atol=0.02)
    assert analysis.peak_envelope(t, noisy, hysteresis_fraction=0.0)[0].size > clean_times.size


def test_zero_crossings_and_mean_period():
    t, x = signal(duration=20.0, omega=4.4, phase=0.7)
    times, directions = analysis.zero_crossing_times(t, x)
    expected = (np.arange(-1, 30) * math.pi + math.pi / 2 - 0.7) / 4.4
    expected = expected[(expected > 0) & (expected < 20.0)]
    np.testing.assert_allclose(times, expected, atol=1e-7)
    assert set(directions) == {-1, 1}
    assert analysis.mean_period_s(t, x) == pytest.approx(2 * math.pi / 4.4, rel=1e-9)
