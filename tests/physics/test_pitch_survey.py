"""slung-pitch-survey: its summaries against orbits whose answers are known exactly."""
import math

import numpy as np
import pytest

from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.spatial.simulate import SpatialTrajectory
from slung_sim.tools.pitch_survey.cli import main
from slung_sim.tools.pitch_survey.survey import (
    GROWTH_THRESHOLD_PER_S,
    SurveyRow,
    YawRegime,
    conical_onset_m_s,
    summarise,
)

OMEGA = 4.0     # swing frequency [rad/s]
DT = 0.001


def orbit(growth_per_s: float, minor_rad: float, yaw_rad: np.ndarray | None = None,
          duration_s: float = 40.0, trailing_rad: float = 0.1) -> SpatialTrajectory:
    t = np.arange(0.0, duration_s, DT)
    envelope = np.exp(growth_per_s * t)
    swing = 0.05 * envelope * np.cos(OMEGA * t)
    pitch = trailing_rad + minor_rad * envelope * np.sin(OMEGA * t)
    yaw = np.zeros_like(t) if yaw_rad is None else yaw_rad
    nan = np.full_like(t, np.nan)
    return SpatialTrajectory(t, swing, nan, pitch, nan, yaw, nan, nan, nan, nan, nan,
                             StepStatus.OK, "")


def test_an_elliptic_orbit_gives_its_minor_semi_axis_and_its_growth():
    row = summarise(5.0, 0.1, orbit(growth_per_s=0.02, minor_rad=0.01))
    # Each window holds two whole periods; its minor semi-axis is that of the ellipse
    # at the window's middle to within the envelope's change across it.
    periods = 2 * 2 * math.pi / OMEGA
    spread = math.exp(0.02 * periods)
    middle_last = row.end_time_s - periods / 2
    expected = 0.01 * math.exp(0.02 * middle_last)
    assert expected / spread < row.conical_end_rad < expected * spread
    assert row.conical_growth_rate_per_s == pytest.approx(0.02, rel=0.02)
    assert row.orbit_growth_rate_per_s == pytest.approx(0.02, rel=0.02)
    assert row.conical and row.yaw_regime is YawRegime.NARROW


def test_a_planar_swing_is_not_conical():
    row = summarise(5.0, 0.1, orbit(growth_per_s=0.0, minor_rad=0.0))
    assert row.conical_end_rad < 1e-9 and not row.conical


def test_the_yaw_regime_folds_the_half_turn():
    t = np.arange(0.0, 40.0, DT)
    assert summarise(5.0, 0.1, orbit(0.0, 0.01, yaw_rad=np.full_like(t, math.pi))
                     ).yaw_regime is YawRegime.NARROW
    assert summarise(5.0, 0.1, orbit(0.0, 0.01, yaw_rad=np.full_like(t, -math.pi / 2))
                     ).yaw_regime is YawRegime.BROADSIDE
    assert summarise(5.0, 0.1, orbit(0.0, 0.01, yaw_rad=0.5 * t)
                     ).yaw_regime is YawRegime.SPINNING


def _row(speed: float, end: float, growth: float, status: StepStatus,
         orbit_growth: float = 1.0) -> SurveyRow:
    return SurveyRow(speed, 0.0, status, 10.0, 0.0, 0.0, end, end, growth, orbit_growth,
                     YawRegime.NARROW)


def test_the_onset_is_the_first_open_growing_orbit_or_contact():
    rows = [_row(2.0, 0.0, 0.5, StepStatus.OK), _row(4.0, 0.01, -0.1, StepStatus.OK),
            _row(5.0, 0.01, 0.5 * GROWTH_THRESHOLD_PER_S, StepStatus.OK),
            _row(6.0, 0.01, 2.0 * GROWTH_THRESHOLD_PER_S, StepStatus.OK),
            _row(8.0, 0.0, 0.0, StepStatus.WALL_CONTACT)]
    assert conical_onset_m_s(rows) == 6.0
    # A conical amplitude growing in a shrinking orbit (roll and pitch trading energy).
    trading = [_row(6.0, 0.01, 1.0, StepStatus.OK, orbit_growth=-0.05)]
    assert math.isnan(conical_onset_m_s(trading))
    assert conical_onset_m_s(rows[:3] + rows[4:]) == 8.0
    assert math.isnan(conical_onset_m_s(rows[:2]))


def test_the_command_runs_a_short_survey(tmp_path, capsys):
    assert main(["--speeds", "6:8:2", "--duration-s", "3", "--workers", "1",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "conical onset" in out
    assert (tmp_path / "pitch_survey.json").exists() and (tmp_path / "pitch_survey.png").exists()


@pytest.mark.parametrize("args, reason", [
    (["--speeds", "6:8"], "must be A:B:N"),
    (["--wall-model", "walls"], "wall_model"),
    (["--workers", "0"], "--workers 0"),
    (["--four-leg", "1,2"], "--four-leg"),
])
def test_bad_input_is_one_line(args, reason, capsys, tmp_path):
    assert main([*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert reason in err and "\n" not in err
