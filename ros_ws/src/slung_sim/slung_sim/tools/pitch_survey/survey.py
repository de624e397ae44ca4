"""One roll-pitch-yaw run per tunnel speed, each reduced to what the paper describes.

The paper's 42-inch runs end in "an approximately conical oscillation" that "does
amplify, until the model hits the walls at above 30 mph". :func:`survey_run` runs the
free model (swing, pitch and yaw free, started at the trailing angle with a small swing
and yaw) at one speed, and :func:`summarise` reduces it to the figures that say whether
and how it is conical: the trailing angle, the swing and the pitch amplitudes about
their means, the conical amplitude (the orbit's minor semi-axis, as the monitor takes
it) at the start and the end and its growth rate, the yaw's regime, and the wall
contact. Nothing here imports rclpy; ``slung-pitch-survey`` is the command.
"""
from __future__ import annotations

import enum
import math
from typing import NamedTuple

import numpy as np

from slung_sim.monitor.conical import orbit_semi_axes_rad
from slung_sim.monitor.divergence import DetectorConfig
from slung_sim.physics import analysis
from slung_sim.physics.pendulum.integrate import StepStatus
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.physics.spatial.equilibrium import at_trailing_angle
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.spatial.simulate import SpatialTrajectory, simulate_spatial
from slung_sim.physics.walls.closed import make_closed_section
from slung_sim.physics.yaw.dynamics import FourLegSling, Scheme, YawConfig

#: Swing periods each conical amplitude is taken over (as the monitor: monitor.conical).
ORBIT_PERIODS: int = 2
#: A conical amplitude below this is a planar swing [rad] (0.1 deg).
PLANAR_LIMIT_RAD: float = math.radians(0.1)
#: A growth rate above this is growing [1/s]: the divergence monitor's threshold.
GROWTH_THRESHOLD_PER_S: float = DetectorConfig().growth_rate_threshold_per_s


class YawRegime(enum.StrEnum):
    """What the yaw did over the run's last quarter."""

    NARROW = "narrow"          # oscillating about the narrow side windward
    BROADSIDE = "broadside"    # oscillating about the broad side windward
    SPINNING = "spinning"      # turned through more than a half turn


class SurveyRow(NamedTuple):
    """One speed's run, summarised (angles in rad, rates per s).

    The orbit's growth rate is that of its major semi-axis over each window
    (:func:`~slung_sim.monitor.conical.orbit_semi_axes_rad`): a conical amplitude can
    grow while the orbit shrinks, when nearly equal roll and pitch frequencies trade
    energy.
    """

    speed_m_s: float
    trailing_pitch_rad: float
    status: StepStatus
    end_time_s: float
    swing_amplitude_rad: float
    pitch_amplitude_rad: float
    conical_start_rad: float
    conical_end_rad: float
    conical_growth_rate_per_s: float
    orbit_growth_rate_per_s: float
    yaw_regime: YawRegime

    @property
    def conical(self) -> bool:
        """Whether the orbit at the end is open (not a planar swing)."""
        return bool(self.conical_end_rad > PLANAR_LIMIT_RAD)


class SurveySetup(NamedTuple):
    """What every run of a survey shares."""

    config: ExperimentConfig
    legs: FourLegSling | None
    initial_swing_rad: float
    initial_yaw_rad: float
    drag_coefficient: float
    side_walls_only: bool = False


def survey_run(setup: SurveySetup, speed_m_s: float) -> tuple[SpatialTrajectory, float]:
    """The free model's run at one speed, and its trailing angle [rad].

    The run starts at rest at the trailing angle, displaced by the setup's swing and yaw,
    with forces at every RK4 stage (Scheme.STAGED). ``side_walls_only`` (wall model
    ``closed``) keeps the 3-D box and takes the floor and ceiling away.
    """
    config = setup.config.replace(freestream_speed_m_s=float(speed_m_s),
                                  initial_angle_rad=setup.initial_swing_rad,
                                  initial_rate_rad_s=0.0, forcing="none")
    yaw = YawConfig(four_leg_sling=setup.legs, initial_yaw_rad=setup.initial_yaw_rad)
    pitch = at_trailing_angle(config, YawConfig(four_leg_sling=setup.legs),
                              PitchConfig(mode=PitchMode.FREE,
                                          drag_coefficient=setup.drag_coefficient))
    walls = make_closed_section(config, yaw, floor_and_ceiling=False) \
        if setup.side_walls_only else None
    return simulate_spatial(config, yaw, pitch, Scheme.STAGED, walls), pitch.initial_pitch_rad


def _orbit_windows(run: SpatialTrajectory) -> list[slice]:
    """Consecutive windows of ORBIT_PERIODS swing periods over the run."""
    t, swing = run.time_s, run.swing_angle_rad
    frequency = analysis.dominant_frequency_rad_s(t, swing) if t.size >= 64 else math.nan
    if not (math.isfinite(frequency) and frequency > 0.0):
        return []
    dt = float(t[1] - t[0])
    width = max(8, round(ORBIT_PERIODS * 2.0 * math.pi / frequency / dt))
    return [slice(start, start + width) for start in range(0, t.size - width + 1, width)]


def _log_slope_per_s(times_s: np.ndarray, values: np.ndarray) -> float:
    """Slope of log(values) against time (NaN with fewer than three positive values)."""
    if values.size < 3 or not np.all(values > 0.0):
        return math.nan
    return float(np.polyfit(times_s, np.log(values), 1)[0])


def _yaw_regime(yaw_rad: np.ndarray) -> YawRegime:
    tail = yaw_rad[3 * yaw_rad.size // 4:]
    if tail.size == 0 or float(np.ptp(tail)) > math.pi:
        return YawRegime.SPINNING
    # The box is the same turned by pi: fold the mean yaw into [0, pi/2].
    folded = abs(math.remainder(float(np.mean(tail)), math.pi))
    return YawRegime.BROADSIDE if folded > 0.25 * math.pi else YawRegime.NARROW


def summarise(speed_m_s: float, trailing_pitch_rad: float, run: SpatialTrajectory) -> SurveyRow:
    """Reduce one run to its :class:`SurveyRow`."""
    windows = _orbit_windows(run)
    axes = np.array([orbit_semi_axes_rad(run.swing_angle_rad[w], run.pitch_angle_rad[w])
                     for w in windows]).reshape(-1, 2)
    majors, amplitudes = axes[:, 0], axes[:, 1]
    centres = np.array([run.time_s[w].mean() for w in windows])
    nan = math.nan
    last = windows[-1] if windows else slice(0, run.time_s.size)
    swing, pitch = run.swing_angle_rad[last], run.pitch_angle_rad[last]
    return SurveyRow(
        speed_m_s=float(speed_m_s), trailing_pitch_rad=float(trailing_pitch_rad),
        status=run.status, end_time_s=float(run.time_s[-1]),
        swing_amplitude_rad=float(np.max(np.abs(swing - swing.mean()))),
        pitch_amplitude_rad=float(np.max(np.abs(pitch - pitch.mean()))),
        conical_start_rad=float(amplitudes[0]) if amplitudes.size else nan,
        conical_end_rad=float(amplitudes[-1]) if amplitudes.size else nan,
        conical_growth_rate_per_s=_log_slope_per_s(centres, amplitudes),
        orbit_growth_rate_per_s=_log_slope_per_s(centres, majors),
        yaw_regime=_yaw_regime(run.yaw_angle_rad))


def survey_speed(setup: SurveySetup, speed_m_s: float) -> SurveyRow:
    """Run and summarise one speed (a picklable unit of work for a process pool)."""
    run, trailing = survey_run(setup, speed_m_s)
    return summarise(speed_m_s, trailing, run)


def conical_onset_m_s(rows: list[SurveyRow]) -> float:
    """The lowest speed whose orbit ends open and amplifying (its conical amplitude and its
    major semi-axis both growing faster than the monitor's threshold), or in a wall
    contact; NaN if none."""
    for row in sorted(rows, key=lambda r: r.speed_m_s):
        growing = row.conical and row.conical_growth_rate_per_s > GROWTH_THRESHOLD_PER_S \
            and row.orbit_growth_rate_per_s > GROWTH_THRESHOLD_PER_S
        if growing or row.status is StepStatus.WALL_CONTACT:
            return row.speed_m_s
    return math.nan
