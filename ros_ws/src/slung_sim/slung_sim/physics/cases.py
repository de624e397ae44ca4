"""The paper's demonstration sequence, Cases 1 to 5, on any base configuration.

:func:`case_config` makes each case's configuration, :func:`run_case` and
:func:`run_case5` run them (Case 5's sweeps in the batch stepper), :func:`summarize`
gives each run's frequency, amplitude at the end, growth factor and verdict. What each
case adds, how Case 4's gain is matched and what the results are: docs/physics.md,
"The five cases".
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics import analysis
from slung_sim.physics.arrays import FloatArray
from slung_sim.physics.batch.pendulum import BatchResult, simulate_batch
from slung_sim.physics.pendulum.integrate import StepStatus, Trajectory, simulate

if TYPE_CHECKING:
    from slung_sim.physics.presets import ExperimentConfig

#: A run whose amplitude grows by more than 1% over its duration is amplifying.
AMPLIFYING_GROWTH_FACTOR: float = 1.01

CASE_TITLES: dict[int, str] = {
    1: "pendulum, no walls",
    2: "pendulum + walls",
    3: "pendulum + sine yaw force, no walls",
    4: "walls + wall-derivative yaw force",
}

#: Case 5 sweeps: tunnel widths [m] from the 42-inch to the 9-ft tunnel.
DEFAULT_TUNNEL_WIDTHS_M: tuple[float, ...] = (1.0668, 1.25, 1.5, 2.0, 2.7432)
#: Case 5 box widths, as multiples of the base box width [-].
DEFAULT_BOX_WIDTH_SCALES: tuple[float, ...] = (0.5, 0.75, 1.0, 1.25)
#: Case 5 flatness values H / w [-]: a flat plate up to a tall box.
DEFAULT_FLATNESS_VALUES: tuple[float, ...] = (0.05, 0.25, 0.5, 0.75, 1.0)


def _walled(base: ExperimentConfig, wall_model: str | None) -> str:
    if wall_model is not None:
        return wall_model
    return base.wall_model if base.wall_model != "none" else "paper"


def matched_wall_derivative_gain_s(config: ExperimentConfig, target_peak_force_n: float) -> float:
    """The wall_derivative gain [s] whose peak force over the first swing is the target.

    The first swing is one period of the walls-only run (``config`` without forcing),
    from the configuration's start; its peak ``|dF_wall/dt| = |dF/dy * l cos(theta) theta'|``
    [N/s] sets ``gain = target / peak``.

    Raises
    ------
    SlungSimError
        If the walls exert no force (no walls, or no flow), so no gain can match.
    """
    walls_only = config.replace(forcing="none")
    period = 1.2 * walls_only.pendulum.exact_period_s(abs(walls_only.initial_angle_rad))
    steps = math.ceil(period / walls_only.dt_s)
    run = simulate(walls_only.replace(duration_s=steps * walls_only.dt_s))
    rate_of_force = np.abs(run.wall_stiffness_n_per_m * walls_only.centre_distance_m
                           * np.cos(run.swing_angle_rad) * run.swing_rate_rad_s)
    peak = float(np.nanmax(rate_of_force))
    if not peak > 0.0:
        raise SlungSimError(f"wall_model={config.wall_model!r} exerts no force on this load "
                            f"(freestream_speed_m_s={config.freestream_speed_m_s!r}), so no "
                            f"wall_derivative gain can give a {target_peak_force_n!r} N peak")
    return float(target_peak_force_n) / peak


def case_config(case: int, base: ExperimentConfig, *, wall_model: str | None = None,
                gain_s: float | None = None) -> ExperimentConfig:
    """The configuration of Case 1, 2, 3 or 4 built on ``base``.

    Parameters
    ----------
    case : int
        1 to 4.
    base : ExperimentConfig
        Geometry, flow, start, dt and duration (and Case 3's amplitude).
    wall_model : str, optional
        For Cases 2 and 4; default the base's (``paper`` if it has none).
    gain_s : float, optional
        Case 4's gain [s]; default :func:`matched_wall_derivative_gain_s` to Case 3's
        amplitude.
    """
    walls = _walled(base, wall_model)
    if case == 1:
        return base.replace(wall_model="none", forcing="none")
    if case == 2:
        return base.replace(wall_model=walls, forcing="none")
    if case == 3:
        return base.replace(wall_model="none", forcing="sine")
    if case == 4:
        walled = base.replace(wall_model=walls)
        gain = gain_s if gain_s is not None else matched_wall_derivative_gain_s(
            walled, base.forcing_amplitude_n)
        return walled.replace(forcing="wall_derivative", forcing_gain_s=gain)
    raise SlungSimError(f"case={case!r} must be 1, 2, 3 or 4 (Case 5 is run_case5)")


def case_on_preset(case: int, preset: str | None,
                   duration_s: float | None = None) -> ExperimentConfig:
    """Case ``case`` on a preset name or file (None: the defaults, the 1/11 CONEX in the
    42-inch tunnel), its run length optionally overridden [s].

    The one recipe of ``slung-render --case`` and ``slung-encoder-log --case``, so that a
    video and an encoder log of the same case show the same motion.
    """
    from slung_sim.physics import presets
    base = (presets.load_preset(preset) if preset
            else presets.ExperimentConfig.from_parameters({}))
    if duration_s is not None:
        base = base.replace(duration_s=float(duration_s))
    return case_config(case, base)


def verdict(status: int, growth_factor: float) -> str:
    """``blew up``, ``wall contact``, ``amplifying`` or ``stable``."""
    if status == StepStatus.BLEW_UP:
        return "blew up"
    if status == StepStatus.WALL_CONTACT:
        return "wall contact"
    return "amplifying" if growth_factor > AMPLIFYING_GROWTH_FACTOR else "stable"


@dataclass(frozen=True)
class RunSummary:
    """One table row.

    Attributes
    ----------
    label : str
        Case and what varies (e.g. ``"5 tunnel_width_m=1.0668"``).
    wall_model : str
        The wall model used.
    frequency_rad_s : float
        Dominant frequency [rad/s].
    amplitude_at_end_rad : float
        Amplitude at the end of the run [rad] (NaN if it stopped early).
    growth_factor : float
        ``amplitude_at_end / first peak`` [-].
    verdict : str
        See :func:`verdict`.
    status : int
        StepStatus.
    """

    label: str
    wall_model: str
    frequency_rad_s: float
    amplitude_at_end_rad: float
    growth_factor: float
    verdict: str
    status: int


def summarize(label: str, trajectory: Trajectory) -> RunSummary:
    """The table row of one trajectory."""
    t, angle = trajectory.time_s, trajectory.swing_angle_rad
    status = int(trajectory.status)
    if trajectory.ok:
        _, peaks = analysis.peak_envelope(t, angle)
        end = analysis.amplitude_at(t, angle, trajectory.end_time_s)
        growth = end / peaks[0] if peaks.size else math.nan
    else:
        end, growth = math.nan, math.nan
    frequency = analysis.dominant_frequency_rad_s(t, angle) if t.size >= 16 else math.nan
    return RunSummary(label, trajectory.config.wall_model, frequency, end, growth,
                      verdict(status, growth), status)


@dataclass
class CaseRun:
    """A case's configuration, trajectory and table row."""

    case: int
    config: ExperimentConfig
    trajectory: Trajectory
    summary: RunSummary


def run_case(case: int, base: ExperimentConfig, *, wall_model: str | None = None,
             gain_s: float | None = None) -> CaseRun:
    """Run Case 1, 2, 3 or 4 (see :func:`case_config`)."""
    config = case_config(case, base, wall_model=wall_model, gain_s=gain_s)
    trajectory = simulate(config)
    return CaseRun(case, config, trajectory, summarize(str(case), trajectory))


@dataclass
class SweepResult:
    """One Case 5 sweep.

    Attributes
    ----------
    parameter : str
        ``tunnel_width_m``, ``box_width_m`` or ``flatness``.
    values : ndarray, shape (n,)
        The swept values.
    configs : list of ExperimentConfig
        The runs.
    batch : BatchResult
        Their results (amplitude_at_end_rad, status, ...).
    """

    parameter: str
    values: FloatArray
    configs: list[ExperimentConfig]
    batch: BatchResult

    def summaries(self) -> list[RunSummary]:
        """Table rows, one per swept value."""
        rows = []
        for i, value in enumerate(self.values):
            end = float(self.batch.amplitude_at_end_rad[i])
            growth = end / float(self.batch.first_peak_rad[i])
            status = int(self.batch.status[i])
            rows.append(RunSummary(f"5 {self.parameter}={value:.4g}", self.configs[i].wall_model,
                                   float(self.batch.frequency_rad_s[i]), end, growth,
                                   verdict(status, growth), status))
        return rows


def case5_configs(base: ExperimentConfig, gain_s: float, *, wall_model: str | None = None,
                  tunnel_widths_m: Sequence[float] = DEFAULT_TUNNEL_WIDTHS_M,
                  box_width_scales: Sequence[float] = DEFAULT_BOX_WIDTH_SCALES,
                  flatness_values: Sequence[float] = DEFAULT_FLATNESS_VALUES
                  ) -> dict[str, tuple[FloatArray, list[ExperimentConfig]]]:
    """Case 4 configurations over tunnel width, box width and flatness, one gain."""
    case4 = base.replace(wall_model=_walled(base, wall_model), forcing="wall_derivative",
                         forcing_gain_s=float(gain_s))
    widths = np.asarray(tunnel_widths_m, dtype=float)
    boxes = np.asarray(box_width_scales, dtype=float) * base.box_width_m
    flatness = np.asarray(flatness_values, dtype=float)
    return {
        "tunnel_width_m": (widths, [case4.replace(tunnel_width_m=float(w)) for w in widths]),
        "box_width_m": (boxes, [case4.replace(box_width_m=float(w)) for w in boxes]),
        "flatness": (flatness, [case4.replace(box_height_m=float(f) * base.box_width_m)
                                for f in flatness]),
    }


def run_case5(base: ExperimentConfig, gain_s: float | None = None, *,
              wall_model: str | None = None, staged_forces: bool = True,
              **sweeps: Sequence[float]) -> dict[str, SweepResult]:
    """Run the three Case 5 sweeps with the batch stepper.

    The sweeps integrate the continuous equation (forces at every RK4 stage): a sweep
    never runs through the node graph, so it need not share the nodes' held-force
    scheme and its 0.27%-in-50-s apparent damping. Cases 1 to 4 use that scheme, so the
    42-inch point of the tunnel-width sweep is Case 4 without it.

    Parameters
    ----------
    base : ExperimentConfig
        The 42-inch preset, typically.
    gain_s : float, optional
        The fixed gain [s]; default Case 4's matched gain on ``base``.
    wall_model : str, optional
        Default the base's (``paper`` if none).
    staged_forces : bool
        False runs the sweeps with the nodes' held-force scheme instead.
    **sweeps
        ``tunnel_widths_m``, ``box_width_scales``, ``flatness_values`` overrides.
    """
    if gain_s is None:
        gain_s = case_config(4, base, wall_model=wall_model).forcing_gain_s
    results = {}
    for name, (values, configs) in case5_configs(base, gain_s, wall_model=wall_model,
                                                 **sweeps).items():
        results[name] = SweepResult(name, values, configs,
                                    simulate_batch(configs, staged_forces=staged_forces))
    return results
