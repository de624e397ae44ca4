"""slung_sim.bag.yaw_compare against signals whose answers are known exactly."""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_sim.bag.compare import Trace
from slung_sim.bag.yaw_compare import (
    YAW_MAGNITUDE_ONLY,
    YAW_MODULO_HALF_TURN,
    YAW_UNAMBIGUOUS,
    compare_yaw,
    fold_yaw,
    folded_difference,
    stated_ambiguity,
    yaw_signature,
)
from slung_sim.errors import SlungSimError

OMEGA = 2.0 * math.pi * 0.8          # the swing [rad/s]
SWING_RAD = math.radians(8.0)
YAW_RAD = math.radians(30.0)


def traces(phase_rad: float, step_s: float = 1e-3, duration_s: float = 30.0,
           offset_s: float = 0.0, yaw_mean_rad: float = 0.0) -> tuple[Trace, Trace]:
    """A swing and a yaw at half its frequency, the yaw's phase ``phase_rad``; sampled on
    a clock ``offset_s`` ahead."""
    time_s = np.arange(0.0, duration_s, step_s)
    swing = SWING_RAD * np.sin(OMEGA * time_s)
    yaw = yaw_mean_rad + YAW_RAD * np.sin(0.5 * OMEGA * time_s + phase_rad)
    return (Trace(time_s + offset_s, swing, 'swing'), Trace(time_s + offset_s, yaw, 'yaw'))


def test_yaw_extremes_at_the_swing_extremes_give_phase_zero() -> None:
    # sin(w t / 2 + pi/4) turns at w t = pi/2 + 2 k pi, where sin(w t) = +-1.
    signature = yaw_signature(*traces(math.pi / 4))
    assert signature.frequency_ratio == pytest.approx(0.5, abs=1e-3)
    assert signature.extreme_phase_deg == pytest.approx(0.0, abs=0.5)
    assert signature.extremes >= 20


def test_yaw_extremes_at_the_bottom_of_the_swing_give_ninety() -> None:
    # sin(w t / 2) turns at w t = pi + 2 k pi, where the swing passes through zero.
    signature = yaw_signature(*traces(0.0))
    assert signature.extreme_phase_deg == pytest.approx(90.0, abs=0.5)


def test_a_camera_trace_with_its_clock_offset_and_folded_yaw_matches() -> None:
    a_swing, a_yaw = traces(math.pi / 4, yaw_mean_rad=math.radians(80.0))
    # The camera: 30 fps, its clock 0.123 s ahead, its yaw known modulo half a turn (the
    # yaw crosses 90 deg, so the fold matters).
    b_swing, b_yaw = traces(math.pi / 4, step_s=1 / 30, offset_s=0.123,
                            yaw_mean_rad=math.radians(80.0))
    b_yaw = Trace(b_yaw.time_s, fold_yaw(b_yaw.value, YAW_MODULO_HALF_TURN), 'camera yaw')
    assert np.ptp(b_yaw.value) > math.radians(150.0)    # it does wrap
    result = compare_yaw(a_swing, a_yaw, b_swing, b_yaw, YAW_MODULO_HALF_TURN,
                         max_lag_s=0.3)
    assert result.swing.clock_offset_s == pytest.approx(0.123, abs=1e-4)
    # Only the interpolation of a between its 1 ms samples and the lag's error remain.
    assert result.yaw_rms_error_rad < 1e-3
    assert result.b_signature.frequency_ratio == pytest.approx(0.5, abs=2e-3)
    assert result.b_signature.extreme_phase_deg == pytest.approx(0.0, abs=1.0)


def test_a_magnitude_only_yaw_is_compared_folded() -> None:
    a_swing, a_yaw = traces(math.pi / 4)
    b_yaw = Trace(a_yaw.time_s, fold_yaw(a_yaw.value, YAW_MAGNITUDE_ONLY), 'width')
    result = compare_yaw(a_swing, a_yaw, a_swing, b_yaw, YAW_MAGNITUDE_ONLY, max_lag_s=0.3)
    assert result.yaw_max_error_rad < 1e-9
    assert math.isnan(result.b_signature.frequency_ratio)


def test_a_wrong_yaw_shows_as_error() -> None:
    a_swing, a_yaw = traces(math.pi / 4)
    wrong = Trace(a_yaw.time_s, a_yaw.value + math.radians(3.0), 'biased')
    result = compare_yaw(a_swing, a_yaw, a_swing, wrong, YAW_UNAMBIGUOUS, max_lag_s=0.3)
    assert math.degrees(result.yaw_rms_error_rad) == pytest.approx(3.0, abs=1e-6)


def test_folded_differences() -> None:
    tenth = math.radians(10.0)
    assert folded_difference(np.array([math.pi - tenth]), np.array([-math.pi + tenth]),
                             YAW_UNAMBIGUOUS)[0] == pytest.approx(-2 * tenth)
    assert folded_difference(np.array([0.5 * math.pi - tenth]),
                             np.array([-0.5 * math.pi + tenth]),
                             YAW_MODULO_HALF_TURN)[0] == pytest.approx(-2 * tenth)
    assert fold_yaw(np.array([math.radians(170.0)]), YAW_MAGNITUDE_ONLY)[0] \
        == pytest.approx(tenth)


def test_a_trace_that_mixes_ambiguities_is_refused() -> None:
    assert stated_ambiguity(np.array([1.0, 1.0, math.nan]), 'x') == YAW_MODULO_HALF_TURN
    with pytest.raises(SlungSimError, match='one of 0, 1 or 2 throughout'):
        stated_ambiguity(np.array([0.0, 2.0]), 'x')
