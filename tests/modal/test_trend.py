"""Margin trends against exact lines and parabolas, the band's coverage, the ZW margin."""
import math

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.modal.trend import MarginKind, fit_margin, flutter_margin


def test_an_exact_stiffness_line_gives_its_zero():
    speeds = np.linspace(1.0, 3.0, 6)
    stiffness = 6.0 - 0.5 * speeds ** 2          # zero at sqrt(12)
    trend = fit_margin(MarginKind.STATIC, speeds, stiffness, np.full(6, 1e-3))
    assert trend.zero_speed_m_s == pytest.approx(math.sqrt(12.0), rel=1e-12)
    low, high = trend.band_m_s
    assert low < math.sqrt(12.0) < high
    assert trend.margin_at(0.5 * math.sqrt(12.0)) == pytest.approx(0.5)


def test_the_band_covers_the_truth_about_as_often_as_it_says():
    rng = np.random.default_rng(7)
    speeds = np.linspace(1.0, 3.0, 6)
    truth = math.sqrt(12.0)
    hits = 0
    trials = 400
    for _ in range(trials):
        values = 6.0 - 0.5 * speeds ** 2 + rng.normal(0.0, 0.05, speeds.size)
        trend = fit_margin(MarginKind.STATIC, speeds, values, np.full(speeds.size, 0.05))
        hits += trend.band_m_s[0] < truth < trend.band_m_s[1]
    # 95 % nominal; binomial sd over 400 trials is ~1.1 %.
    assert 0.91 < hits / trials < 0.99


def test_underestimated_errors_are_scaled_by_the_scatter():
    rng = np.random.default_rng(8)
    speeds = np.linspace(1.0, 3.0, 8)
    values = 6.0 - 0.5 * speeds ** 2 + rng.normal(0.0, 0.05, speeds.size)
    trend = fit_margin(MarginKind.STATIC, speeds, values, np.full(speeds.size, 0.005))
    assert trend.scatter_scale > 3.0
    assert trend.band_m_s[0] < math.sqrt(12.0) < trend.band_m_s[1]


def test_a_damping_parabola_gives_its_onset():
    speeds = np.linspace(0.5, 2.0, 6)
    zeta = 0.05 * (1.0 - (speeds / 2.5) ** 2)
    trend = fit_margin(MarginKind.DAMPING, speeds, zeta, np.full(6, 1e-5), degree=2)
    assert trend.zero_speed_m_s == pytest.approx(2.5, rel=1e-9)


def test_no_trend_toward_zero_predicts_nothing():
    speeds = np.linspace(1.0, 3.0, 5)
    trend = fit_margin(MarginKind.STATIC, speeds, 6.0 + 0.0 * speeds, np.full(5, 1e-3))
    assert math.isnan(trend.zero_speed_m_s)
    assert trend.band_m_s[1] == math.inf


@pytest.mark.parametrize("speeds,values,match", [
    ([1.0, 2.0], [1.0, 0.5], "at least 3"),
    ([1.0, 1.0, 2.0], [1.0, 0.9, 0.5], "distinct"),
    ([1.0, 2.0, 3.0], [1.0, math.nan, 0.5], "finite"),
])
def test_bad_trends_are_refused(speeds, values, match):
    with pytest.raises(SlungSimError, match=match):
        fit_margin(MarginKind.STATIC, speeds, values, [0.1] * len(values))


def test_flutter_margin_sign_and_zero():
    stable = flutter_margin((-0.1, 2.0), (-0.2, 3.0))
    neutral = flutter_margin((-0.1, 2.0), (0.0, 3.0))
    growing = flutter_margin((-0.1, 2.0), (0.05, 3.0))
    assert stable > 0.0 > growing
    assert abs(neutral) < 1e-9 * stable
    # Symmetric in the two modes.
    assert flutter_margin((-0.2, 3.0), (-0.1, 2.0)) == pytest.approx(stable, rel=1e-12)
