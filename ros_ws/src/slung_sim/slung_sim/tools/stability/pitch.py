"""``slung-stability --pitch free``: the 6-state roll-pitch-yaw modes, their onsets, table,
JSON and plots (the CLI is :mod:`slung_sim.tools.stability.cli`).

At each speed the trailing equilibrium (phi, theta, psi; rates 0) of each branch
(``narrow`` psi = 0, followed up in speed; ``broadside`` psi = 90 deg, followed down
from the top speed until it merges into the narrow one, as
:func:`slung_sim.physics.stability.modes.analyse` does) is found by Newton's method
(:func:`~slung_sim.physics.spatial.modes.find_spatial_equilibrium`), and the
eigenvalues and eigenvectors of the complex-step Jacobian of
:meth:`~slung_sim.physics.spatial.dynamics.SpatialModel.derivative` give the modes
(:func:`~slung_sim.physics.spatial.modes.spatial_jacobian`). A mode is ``roll``,
``pitch`` or ``yaw`` by its largest share of the kinetic energy (the mass matrix's
diagonal). The static divergence (a real eigenvalue crossing 0, refined on det J) and
the first oscillatory instability (a complex pair crossing, refined on its growth) use
:mod:`slung_sim.physics.stability.modes`' tolerances.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.optimize import brentq

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import MPH_M_S, ExperimentConfig
from slung_sim.physics.spatial.dynamics import SpatialModel, SpatialState
from slung_sim.physics.spatial.equilibrium import trailing_pitch_of
from slung_sim.physics.spatial.modes import find_spatial_equilibrium, spatial_jacobian
from slung_sim.physics.spatial.parameters import PitchConfig, PitchMode
from slung_sim.physics.stability.modes import (
    BRANCH_GUESSES,
    GROWTH_TOLERANCE_ABSOLUTE_PER_S,
    GROWTH_TOLERANCE_RELATIVE,
    MERGED_YAW_RAD,
)
from slung_sim.physics.yaw.dynamics import YawConfig

#: An equilibrium guess whose accelerations are below this is taken as found [rad/s^2]
#: (Newton's matrix is singular there with a swivel and no stream).
RESIDUAL_TOLERANCE: float = 1e-10
_AXES = ("roll", "pitch", "yaw")


def _tolerance(value: complex) -> float:
    return GROWTH_TOLERANCE_ABSOLUTE_PER_S + GROWTH_TOLERANCE_RELATIVE * abs(value)


class SpatialMode(NamedTuple):
    """One eigenvalue with Im >= 0: growth [1/s], frequency [rad/s], the axis with the
    largest share of its kinetic energy, and each axis's share (roll, pitch, yaw) [-]."""

    eigenvalue: complex
    growth_rate_per_s: float
    frequency_rad_s: float
    dominant: str
    shares: tuple[float, float, float]

    @property
    def unstable(self) -> bool:
        """Growth above the tolerance."""
        return self.growth_rate_per_s > _tolerance(self.eigenvalue)

    @property
    def oscillatory(self) -> bool:
        """A complex pair."""
        return self.frequency_rad_s > _tolerance(self.eigenvalue)


class SpatialPoint(NamedTuple):
    """The 6-state model linearised at one trailing equilibrium and speed."""

    speed_m_s: float
    swing_angle_rad: float
    pitch_angle_rad: float
    yaw_angle_rad: float
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    modes: tuple[SpatialMode, ...]

    @property
    def statically_divergent(self) -> bool:
        """A real eigenvalue above the tolerance."""
        return any(m.unstable and not m.oscillatory for m in self.modes)

    @property
    def oscillatory_growth_per_s(self) -> float:
        """Largest growth among complex pairs [1/s] (-inf if none)."""
        return max((m.growth_rate_per_s for m in self.modes if m.oscillatory),
                   default=-math.inf)

    @property
    def largest_growth_per_s(self) -> float:
        """Largest real part of all eigenvalues [1/s]."""
        return float(np.max(self.eigenvalues.real))

    def frequency_of(self, dominant: str) -> float:
        """Frequency of the oscillatory mode dominated by ``dominant`` [rad/s] (NaN)."""
        found = [m.frequency_rad_s for m in self.modes if m.oscillatory and m.dominant == dominant]
        return max(found) if found else math.nan

    @property
    def pitch_mode(self) -> SpatialMode | None:
        """The mode with the largest pitch share (oscillatory ones first)."""
        if not self.modes:
            return None
        return max(self.modes, key=lambda m: (m.oscillatory, m.shares[1]))


class PitchOnset(NamedTuple):
    """Where a branch loses stability: speed [m/s], the mode there, a note."""

    speed_m_s: float
    mode: SpatialMode | None
    note: str


class PitchBranch(NamedTuple):
    """One equilibrium branch over the speeds."""

    name: str
    points: tuple[SpatialPoint, ...]
    static_divergence: PitchOnset | None
    oscillatory_instability: PitchOnset | None


class PitchReport(NamedTuple):
    """Roll-pitch-yaw stability of one configuration against speed."""

    label: str
    speeds_m_s: np.ndarray
    branches: tuple[PitchBranch, ...]


def free_pitch(pitch: PitchConfig) -> PitchConfig:
    """``pitch`` made free, starting at rest (the modes do not depend on the start)."""
    return dataclasses.replace(pitch, mode=PitchMode.FREE, initial_pitch_rad=0.0,
                               initial_pitch_rate_rad_s=0.0)


def _modes(model: SpatialModel, state: SpatialState,
           jacobian: np.ndarray) -> tuple[SpatialMode, ...]:
    values, vectors = np.linalg.eig(jacobian)
    m_pp, m_tt, _, _, m_yy = (float(np.real(v)) for v in model.mass_matrix(
        state.pitch_angle_rad, state.yaw_angle_rad))
    if model.yaw_locked:
        m_yy = 0.0
    modes = []
    for value, vector in zip(values, vectors.T):
        if value.imag < 0.0:
            continue
        energy = np.array([m_pp * abs(vector[0]) ** 2, m_tt * abs(vector[2]) ** 2,
                           m_yy * abs(vector[4]) ** 2])
        shares = energy / energy.sum() if energy.sum() > 0.0 else np.zeros(3)
        modes.append(SpatialMode(complex(value), float(value.real), float(value.imag),
                                 _AXES[int(np.argmax(energy))],
                                 (float(shares[0]), float(shares[1]), float(shares[2]))))
    return tuple(sorted(modes, key=lambda m: (m.frequency_rad_s, m.growth_rate_per_s)))


def _trailing_guess(model: SpatialModel, yaw_rad: float) -> float:
    """The trailing pitch at this yaw; where its root search fails (the closed section's
    loads are NaN with the box through the floor at the bracket's end), atan(D / W) with
    the drag at theta = 0, for Newton to refine."""
    try:
        return trailing_pitch_of(model, yaw_rad)
    except (SlungSimError, ValueError):
        loads = model.loads(SpatialState(0.0, 0.0, 0.0, 0.0, yaw_rad, 0.0))
        return math.atan(float(np.real(loads.drag_force_n)) / model.weight_n)


def linearise_spatial(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                      speed_m_s: float, guess: tuple[float, float]) -> SpatialPoint | None:
    """The trailing equilibrium near ``guess`` (phi, psi) at ``speed_m_s`` (pitch from
    the trailing angle at that yaw), its Jacobian and modes; None if not found."""
    model = SpatialModel(config.replace(freestream_speed_m_s=float(speed_m_s), forcing="none"),
                         yaw, free_pitch(pitch))
    start = (float(guess[0]), _trailing_guess(model, float(guess[1])), float(guess[1]))
    found = find_spatial_equilibrium(model, start)
    if found is None:
        rest = SpatialState(start[0], 0.0, start[1], 0.0, start[2], 0.0)
        residual = [abs(complex(v)) for v in model.derivative(rest)[1::2]]
        if max(residual) >= RESIDUAL_TOLERANCE:
            return None
        found = start
    if abs(found[1]) >= 0.5 * math.pi:
        return None
    state = SpatialState(found[0], 0.0, found[1], 0.0, found[2], 0.0)
    jacobian = spatial_jacobian(model, state)
    if not np.all(np.isfinite(jacobian)):
        return None
    return SpatialPoint(float(speed_m_s), found[0], found[1], found[2], jacobian,
                        np.linalg.eigvals(jacobian), _modes(model, state, jacobian))


def _crossing(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
              points: Sequence[SpatialPoint], onset: Callable[[SpatialPoint], bool],
              measure: Callable[[SpatialPoint], float]) -> tuple[int, float, str] | None:
    """(index, speed, note) of the first point where ``onset`` holds, the speed refined by
    brentq on ``measure`` from the point before (the grid's speed if that fails)."""
    for index, point in enumerate(points):
        if not onset(point):
            continue
        if index == 0:
            return 0, point.speed_m_s, ""
        previous = points[index - 1]
        guess = (previous.swing_angle_rad, previous.yaw_angle_rad)

        def function(speed: float, guess: tuple[float, float] = guess) -> float:
            found = linearise_spatial(config, yaw, pitch, speed, guess)
            if found is None:
                raise SlungSimError(f"the equilibrium was lost at {speed!r} m/s")
            return measure(found)
        try:
            if function(previous.speed_m_s) == 0.0:
                return index, previous.speed_m_s, ""
            return index, float(brentq(function, previous.speed_m_s, point.speed_m_s,
                                       xtol=1e-10, rtol=1e-12)), ""
        except (ValueError, SlungSimError):
            return index, point.speed_m_s, "on the grid: not refined"
    return None


def _branch(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig, name: str,
            points: list[SpatialPoint]) -> PitchBranch:
    static = _crossing(config, yaw, pitch, points, lambda p: p.statically_divergent,
                       lambda p: float(np.real(np.prod(p.eigenvalues))))
    static_onset = None
    if static is not None:
        index, speed, note = static
        if index == 0:
            note = "divergent at the lowest speed given"
        elif speed == 0.0:
            note = "no yaw stiffness: divergent at any speed"
        static_onset = PitchOnset(speed, None, note)
    flutter = _crossing(config, yaw, pitch, points,
                        lambda p: any(m.unstable and m.oscillatory for m in p.modes),
                        lambda p: p.oscillatory_growth_per_s)
    flutter_onset = None
    if flutter is not None:
        index, speed, note = flutter
        mode: SpatialMode | None
        if index == 0:
            mode = max((m for m in points[0].modes if m.oscillatory),
                       key=lambda m: m.growth_rate_per_s)
            flutter_onset = PitchOnset(speed, mode, "growing at the lowest speed given")
        else:
            previous = points[index - 1]
            at = linearise_spatial(config, yaw, pitch, speed,
                                   (previous.swing_angle_rad, previous.yaw_angle_rad))
            mode = None if at is None else min((m for m in at.modes if m.oscillatory),
                                               key=lambda m: abs(m.growth_rate_per_s),
                                               default=None)
            flutter_onset = PitchOnset(speed, mode, note)
    return PitchBranch(name, tuple(points), static_onset, flutter_onset)


def analyse_pitch(config: ExperimentConfig, yaw: YawConfig, pitch: PitchConfig,
                  speeds_m_s: np.ndarray, label: str = "") -> PitchReport:
    """Each branch's 6-state modes at each speed, and where each branch goes unstable."""
    speeds = np.asarray(speeds_m_s, dtype=float)
    branches = []
    for name, yaw_guess in BRANCH_GUESSES.items():
        turned = yaw_guess != 0.0
        if turned and yaw.locked:
            continue
        guess = (0.0, yaw_guess)
        points: list[SpatialPoint] = []
        for speed in (speeds[::-1] if turned else speeds):
            point = linearise_spatial(config, yaw, pitch, float(speed), guess)
            if point is None or (turned and abs(point.yaw_angle_rad) < MERGED_YAW_RAD):
                break
            points.append(point)
            guess = (point.swing_angle_rad, point.yaw_angle_rad)
        if turned:
            points.reverse()
        branches.append(_branch(config, yaw, pitch, name, points))
    return PitchReport(label or config.wall_model, speeds, tuple(branches))


# -- output ----------------------------------------------------------------------------------
def _speed_text(speed: float) -> str:
    return f"{speed:7.3f} m/s = {speed / MPH_M_S:6.2f} mph"


def _onset_text(onset: PitchOnset | None, top: float) -> str:
    if onset is None:
        return f"none up to {top:g} m/s"
    text = _speed_text(onset.speed_m_s)
    return f"{text} ({onset.note})" if onset.note else text


def _at(branch: PitchBranch, speed: float) -> SpatialPoint | None:
    return next((p for p in branch.points if p.speed_m_s == speed), None)


def format_pitch_report(reports: Sequence[PitchReport],
                        reference: Sequence[tuple[str, str, SpatialPoint | None]],
                        reference_speed_m_s: float) -> str:
    """The onset table, the per-speed table (trailing angle and pitch mode of the narrow
    branch, largest growth of each branch) and the modes at the preset's speed."""
    width = max([28] + [len(report.label) for report in reports])
    lines = [f"{'case':{width}s} {'branch':10s} {'static divergence (6-state)':60s} "
             f"{'first oscillatory instability':34s} {'freq [rad/s]':>12s} "
             f"{'dominant':>8s} {'pitch share':>11s}"]
    lines.append("-" * len(lines[0]))
    for report in reports:
        top = float(report.speeds_m_s[-1])
        for branch in report.branches:
            onset = branch.oscillatory_instability
            mode = onset.mode if onset is not None else None
            lines.append(
                f"{report.label:{width}s} {branch.name:10s} "
                f"{_onset_text(branch.static_divergence, top):60s} {_onset_text(onset, top):34s} "
                + (f"{mode.frequency_rad_s:12.4f} {mode.dominant:>8s} {mode.shares[1]:11.3f}"
                   if mode else f"{'-':>12s} {'-':>8s} {'-':>11s}"))
    lines.append("")
    block = (f"{'trail [deg]':>11s} {'pitch f [rad/s]':>15s} {'pitch g [1/s]':>13s} "
             f"{'max g narrow':>12s} {'max g broad':>11s}")
    lines.append("per speed: the narrow branch's trailing angle and pitch mode "
                 "(frequency f, growth g), each branch's largest growth rate g")
    lines.append(f"{'':11s} " + "".join(f"| {report.label[:len(block)]:{len(block)}s} "
                                         for report in reports))
    head = f"{'speed [m/s]':>11s} " + "".join(f"| {block} " for _ in reports)
    lines.append(head)
    lines.append("-" * len(head))
    for speed in reports[0].speeds_m_s:
        row = f"{speed:11.3f} "
        for report in reports:
            named = {branch.name: branch for branch in report.branches}
            narrow = _at(named["narrow"], float(speed)) if "narrow" in named else None
            broad = _at(named["broadside"], float(speed)) if "broadside" in named else None
            mode = narrow.pitch_mode if narrow else None
            row += ("| " + (f"{math.degrees(narrow.pitch_angle_rad):11.4f} " if narrow
                            else f"{'-':>11s} ")
                    + (f"{mode.frequency_rad_s:15.4f} {mode.growth_rate_per_s:+13.5f} "
                       if mode else f"{'-':>15s} {'-':>13s} ")
                    + (f"{narrow.largest_growth_per_s:+12.5f} " if narrow else f"{'-':>12s} ")
                    + (f"{broad.largest_growth_per_s:+11.5f} " if broad else f"{'-':>11s} "))
        lines.append(row.rstrip())
    lines.append("")
    lines.append(f"at {_speed_text(reference_speed_m_s)} (the preset's speed):")
    for label, name, point in reference:
        if point is None:
            lines.append(f"  {label:{width}s} {name:10s} no equilibrium at this speed")
            continue
        frequencies = ", ".join(
            f"{axis} {point.frequency_of(axis):.4f} rad/s"
            if math.isfinite(point.frequency_of(axis)) else f"{axis} not oscillatory"
            for axis in _AXES)
        lines.append(f"  {label:{width}s} {name:10s} phi = "
                     f"{math.degrees(point.swing_angle_rad):6.2f}"
                     f" deg, theta = {math.degrees(point.pitch_angle_rad):6.2f} deg, psi = "
                     f"{math.degrees(point.yaw_angle_rad):6.2f} deg: {frequencies}; largest "
                     f"growth rate {point.largest_growth_per_s:+.4f} 1/s")
    return "\n".join(lines)


def reference_points(cases: Sequence[tuple[ExperimentConfig, PitchReport]], yaw: YawConfig,
                     pitch: PitchConfig, speed_m_s: float
                     ) -> list[tuple[str, str, SpatialPoint | None]]:
    """Each branch linearised at exactly ``speed_m_s`` (from its nearest grid point)."""
    found: list[tuple[str, str, SpatialPoint | None]] = []
    for config, report in cases:
        for branch in report.branches:
            nearest = min(branch.points, key=lambda p: abs(p.speed_m_s - speed_m_s),
                          default=None)
            point = None if nearest is None else linearise_spatial(
                config, yaw, pitch, speed_m_s, (nearest.swing_angle_rad, nearest.yaw_angle_rad))
            if point is not None and branch.name != "narrow" \
                    and abs(point.yaw_angle_rad) < MERGED_YAW_RAD:
                point = None
            found.append((report.label, branch.name, point))
    return found


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _mode_json(mode: SpatialMode | None) -> dict[str, object] | None:
    if mode is None:
        return None
    return {"growth_rate_per_s": mode.growth_rate_per_s, "frequency_rad_s": mode.frequency_rad_s,
            "dominant": mode.dominant, "shares_roll_pitch_yaw": list(mode.shares)}


def _onset_json(onset: PitchOnset | None) -> dict[str, object] | None:
    if onset is None:
        return None
    return {"speed_m_s": onset.speed_m_s, "note": onset.note, "mode": _mode_json(onset.mode)}


def pitch_report_json(reports: Sequence[PitchReport]) -> dict[str, object]:
    """Everything as JSON-ready data (NaN and inf as null)."""
    cases = []
    for report in reports:
        branches = [{
            "name": branch.name,
            "static_divergence": _onset_json(branch.static_divergence),
            "oscillatory_instability": _onset_json(branch.oscillatory_instability),
            "points": [{"speed_m_s": p.speed_m_s, "swing_angle_rad": p.swing_angle_rad,
                        "pitch_angle_rad": p.pitch_angle_rad, "yaw_angle_rad": p.yaw_angle_rad,
                        "eigenvalues": [[float(v.real), float(v.imag)] for v in p.eigenvalues],
                        "pitch_mode": _mode_json(p.pitch_mode)} for p in branch.points]}
            for branch in report.branches]
        cases.append({"label": report.label, "branches": branches})
    return {"pitch": "free", "speeds_m_s": [float(s) for s in reports[0].speeds_m_s],
            "cases": cases}


def plot_pitch_reports(out: Path, reports: Sequence[PitchReport], stem: str) -> list[Path]:
    """Root locus (marker by dominant axis), growth rate with the pitch branch, and the
    trailing angle and pitch frequency against speed."""
    out.mkdir(parents=True, exist_ok=True)
    top = float(reports[0].speeds_m_s[-1])
    markers = {"roll": "o", "pitch": "^", "yaw": "s"}
    figure, axes = plt.subplots(1, len(reports), figsize=(6 * len(reports), 5), squeeze=False)
    for axis, report in zip(axes[0], reports):
        scatter = None
        for branch in report.branches:
            for point in branch.points:
                for mode in point.modes:
                    value = mode.eigenvalue
                    scatter = axis.scatter([value.real, value.real], [value.imag, -value.imag],
                                           c=[point.speed_m_s] * 2, cmap="viridis", vmin=0.0,
                                           vmax=top, s=9, marker=markers[mode.dominant])
        axis.axvline(0.0, color="k", lw=0.6)
        axis.set_xlabel("growth rate Re(lambda) [1/s]")
        axis.set_ylabel("frequency Im(lambda) [rad/s]")
        axis.set_title(f"root locus, pitch free: {report.label}\n(o roll, ^ pitch, s yaw)")
        axis.grid(True, alpha=0.3)
        if scatter is not None:
            figure.colorbar(scatter, ax=axis, label="speed [m/s]")
    figure.tight_layout()
    locus = out / f"{stem}_root_locus.png"
    figure.savefig(locus, dpi=110)
    plt.close(figure)

    figure, axis = plt.subplots(figsize=(8, 5))
    pitch_figure, pitch_axes = plt.subplots(1, 2, figsize=(12, 5))
    for report in reports:
        for branch in report.branches:
            if not branch.points:
                continue
            speeds = [p.speed_m_s for p in branch.points]
            style = "-" if branch.name == "narrow" else "--"
            axis.plot(speeds, [p.largest_growth_per_s for p in branch.points], style,
                      label=f"{report.label}, {branch.name}")
            modes = [p.pitch_mode for p in branch.points]
            axis.plot(speeds, [m.growth_rate_per_s if m else math.nan for m in modes], ":",
                      label=f"{report.label}, {branch.name}: pitch mode")
            pitch_axes[0].plot(speeds, [math.degrees(p.pitch_angle_rad) for p in branch.points],
                               style, label=f"{report.label}, {branch.name}")
            pitch_axes[1].plot(speeds, [m.frequency_rad_s if m else math.nan for m in modes],
                               style, label=f"{report.label}, {branch.name}")
    axis.axhline(0.0, color="k", lw=0.6)
    axis.set_xlabel("freestream speed [m/s]")
    axis.set_ylabel("growth rate [1/s]")
    axis.set_title("largest growth rate and the pitch mode's against speed (above 0: unstable)")
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=7)
    figure.tight_layout()
    growth = out / f"{stem}_growth_rate.png"
    figure.savefig(growth, dpi=110)
    plt.close(figure)
    for panel, ylabel in zip(pitch_axes, ("trailing pitch theta [deg]",
                                          "pitch mode frequency [rad/s]")):
        panel.set_xlabel("freestream speed [m/s]")
        panel.set_ylabel(ylabel)
        panel.grid(True, alpha=0.3)
        panel.legend(fontsize=7)
    pitch_figure.tight_layout()
    pitch_path = out / f"{stem}_pitch.png"
    pitch_figure.savefig(pitch_path, dpi=110)
    plt.close(pitch_figure)
    return [locus, growth, pitch_path]
