"""``slung-stability``: roll-yaw stability of a preset in its tunnel and in free air.

For the preset's tunnel (walls: ``--wall-model images``, the point dipole's exact image
series, the default; or ``section``, the box section's own exact potential flow between
the walls, from its cached table) and for free air it follows the
narrow (psi = 0) and turned (psi near 90 deg) equilibria over ``--speeds``, and reports
the static yaw divergence speed (the narrow-to-broadside turn) and the first oscillatory
instability with its frequency and mode shape. It prints a table (or JSON) and writes a
root locus and growth rate against speed into ``--out``. Physics: docs/physics.md.

``--pitch free`` adds the sling's second angle (pitch, trailing downstream, driven by
drag with ``--drag-coefficient``): the onsets then come from the 6-state roll-pitch-yaw
modes (:mod:`slung_sim.tools.stability.pitch`), the table gains the trailing angle and
the pitch mode at each speed, the plots the pitch branch, and ``--wall-model closed``
(side walls, floor and ceiling) is offered. ``--pitch locked`` (the default) is the
roll-yaw analysis above, unchanged.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import (
    MPH_M_S,
    ExperimentConfig,
    load_preset,
)
from slung_sim.physics.spatial.parameters import DEFAULT_DRAG_COEFFICIENT, PitchConfig, PitchMode
from slung_sim.physics.stability.modes import (
    MERGED_YAW_RAD,
    Linearisation,
    Onset,
    StabilityReport,
    analyse,
    linearise,
)
from slung_sim.physics.yaw.airload_map import load_airload_map
from slung_sim.physics.yaw.dynamics import FourLegSling, YawConfig
from slung_sim.ros_common.cli import OneLineParser, run_cli

#: With ``--wall-model closed``, free air is the 3-D box with its walls this many box
#: lengths away (their effect on the moment is then below 1e-5 of it).
FREE_AIR_BOX_LENGTHS: float = 50.0
#: Default speed grid ``A:B:N`` [m/s].
DEFAULT_SPEEDS: str = "0:25:101"


def parse_speeds(text: str) -> np.ndarray:
    """``A:B:N`` -> N speeds from A to B [m/s]; SlungSimError with the reason otherwise."""
    parts = text.split(":")
    if len(parts) != 3:
        raise SlungSimError(f"--speeds {text!r} must be A:B:N (from A to B m/s, N speeds)")
    try:
        low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise SlungSimError(f"--speeds {text!r}: A and B must be numbers, N an integer") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low < high and count >= 2):
        raise SlungSimError(f"--speeds {text!r} needs 0 <= A < B and N >= 2")
    return np.linspace(low, high, count)


def parse_four_leg(text: str) -> FourLegSling:
    """``TOP,BOTTOM,HEIGHT`` [m] -> FourLegSling."""
    try:
        top, bottom, height = (float(part) for part in text.split(","))
    except ValueError:
        raise SlungSimError(f"--four-leg {text!r} must be TOP_RADIUS,BOTTOM_RADIUS,HEIGHT in "
                            f"metres") from None
    return FourLegSling(top, bottom, height)


def four_leg_parameters(text: str | None) -> dict[str, float]:
    """``TOP,BOTTOM,HEIGHT`` [m] as the nodes' four-leg yaw parameters (none for None)."""
    if not text:
        return {}
    legs = parse_four_leg(text)
    return {"four_leg_top_radius_m": legs.top_radius_m,
            "four_leg_bottom_radius_m": legs.bottom_radius_m,
            "four_leg_height_m": legs.vertical_height_m}


def _speed_text(speed: float) -> str:
    return f"{speed:7.3f} m/s = {speed / MPH_M_S:6.2f} mph"


def _onset_text(onset: Onset | None, top_speed: float) -> str:
    if onset is None:
        return f"none up to {top_speed:g} m/s"
    text = _speed_text(onset.speed_m_s)
    return f"{text} ({onset.note})" if onset.note else text


ReferencePoint = tuple[str, str, "Linearisation | None"]


def reference_points(cases: Sequence[tuple[ExperimentConfig, StabilityReport]], yaw: YawConfig,
                     speed_m_s: float) -> list[ReferencePoint]:
    """Each branch linearised at exactly ``speed_m_s`` (from its nearest grid point)."""
    found: list[ReferencePoint] = []
    for config, report in cases:
        for branch in report.branches:
            nearest = min(branch.points, key=lambda p: abs(p.speed_m_s - speed_m_s),
                          default=None)
            point = None if nearest is None else linearise(
                config, yaw, speed_m_s, (nearest.swing_angle_rad, nearest.yaw_angle_rad))
            if point is not None and branch.name != "narrow" \
                    and abs(point.yaw_angle_rad) < MERGED_YAW_RAD:
                point = None
            found.append((report.label, branch.name, point))
    return found


def format_report(reports: Sequence[StabilityReport], reference_speed_m_s: float,
                  reference_points: Sequence[ReferencePoint]) -> str:
    """The table: per case and branch, the divergence and oscillatory onsets."""
    lines = [(f"{'case':28s} {'branch':10s} {'static yaw divergence':60s} "
             f"{'first oscillatory instability':34s} {'freq [rad/s]':>12s} "
             f"{'yaw/roll':>9s} {'phase [deg]':>11s}")]
    lines.append("-" * len(lines[0]))
    for report in reports:
        top = float(report.speeds_m_s[-1])
        for branch in report.branches:
            onset = branch.oscillatory_instability
            mode = onset.mode if onset is not None else None
            frequency = f"{mode.frequency_rad_s:12.4f}" if mode else f"{'-':>12s}"
            ratio = f"{mode.yaw_per_roll:9.4f}" if mode else f"{'-':>9s}"
            phase = f"{mode.phase_deg:11.2f}" if mode and math.isfinite(mode.phase_deg) \
                else f"{'-':>11s}"
            lines.append(f"{report.label:28s} {branch.name:10s} "
                         f"{_onset_text(branch.static_divergence, top):60s} "
                         f"{_onset_text(onset, top):34s} {frequency} {ratio} {phase}")
    lines.append("")
    lines.append(f"at {_speed_text(reference_speed_m_s)} (the preset's speed):")
    for label, branch_name, point in reference_points:
        if point is None:
            lines.append(f"  {label:26s} {branch_name:10s} no equilibrium at this speed")
            continue
        roll, yaw = point.frequency_of("roll"), point.frequency_of("yaw")
        ratio = f"{yaw / roll:.4f}" if math.isfinite(yaw) and math.isfinite(roll) else "-"
        growth = max(m.growth_rate_per_s for m in point.modes)
        yaw_text = f"{yaw:.4f} rad/s" if math.isfinite(yaw) else "not oscillatory"
        lines.append(f"  {label:26s} {branch_name:10s} psi = "
                     f"{math.degrees(point.yaw_angle_rad):6.2f} deg: roll {roll:.4f} rad/s, "
                     f"yaw {yaw_text}, yaw/roll {ratio}, largest growth rate "
                     f"{growth:+.4f} 1/s")
    return "\n".join(lines)


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _onset_json(onset: Onset | None) -> dict[str, object] | None:
    if onset is None:
        return None
    mode = onset.mode
    return {"speed_m_s": onset.speed_m_s, "note": onset.note,
            "frequency_rad_s": _finite(mode.frequency_rad_s) if mode else None,
            "yaw_per_roll": _finite(mode.yaw_per_roll) if mode else None,
            "phase_deg": _finite(mode.phase_deg) if mode else None,
            "dominant": mode.dominant if mode else None}


def report_json(reports: Sequence[StabilityReport]) -> dict[str, object]:
    """Everything as JSON-ready data (NaN and inf as null)."""
    cases = []
    for report in reports:
        branches = []
        for branch in report.branches:
            branches.append({
                "name": branch.name,
                "static_divergence": _onset_json(branch.static_divergence),
                "oscillatory_instability": _onset_json(branch.oscillatory_instability),
                "points": [{"speed_m_s": p.speed_m_s, "yaw_angle_rad": p.yaw_angle_rad,
                            "swing_angle_rad": p.swing_angle_rad,
                            "eigenvalues": [[float(v.real), float(v.imag)]
                                            for v in p.eigenvalues]}
                           for p in branch.points]})
        cases.append({"label": report.label, "branches": branches})
    return {"speeds_m_s": [float(s) for s in reports[0].speeds_m_s], "cases": cases}


def plot_reports(out: Path, reports: Sequence[StabilityReport], stem: str) -> list[Path]:
    """Root locus (eigenvalues coloured by speed) and growth rate against speed."""
    out.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(1, len(reports), figsize=(6 * len(reports), 5), squeeze=False)
    markers = {"narrow": "o", "broadside": "s"}
    top = float(reports[0].speeds_m_s[-1])
    for axis, report in zip(axes[0], reports):
        scatter = None
        for branch in report.branches:
            for point in branch.points:
                values = point.eigenvalues
                scatter = axis.scatter(values.real, values.imag, c=[point.speed_m_s] * values.size,
                                       cmap="viridis", vmin=0.0, vmax=top, s=9,
                                       marker=markers.get(branch.name, "o"))
        axis.axvline(0.0, color="k", lw=0.6)
        axis.set_xlabel("growth rate Re(lambda) [1/s]")
        axis.set_ylabel("frequency Im(lambda) [rad/s]")
        axis.set_title(f"root locus: {report.label} (o narrow, s turned)")
        axis.grid(True, alpha=0.3)
        if scatter is not None:
            figure.colorbar(scatter, ax=axis, label="speed [m/s]")
    figure.tight_layout()
    locus = out / f"{stem}_root_locus.png"
    figure.savefig(locus, dpi=110)
    plt.close(figure)

    figure, axis = plt.subplots(figsize=(8, 5))
    for report in reports:
        for branch in report.branches:
            if not branch.points:
                continue
            speeds = [p.speed_m_s for p in branch.points]
            growth = [max(m.growth_rate_per_s for m in p.modes) for p in branch.points]
            axis.plot(speeds, growth, "-" if branch.name == "narrow" else "--",
                      label=f"{report.label}, {branch.name}")
    axis.axhline(0.0, color="k", lw=0.6)
    axis.set_xlabel("freestream speed [m/s]")
    axis.set_ylabel("largest growth rate [1/s]")
    axis.set_title("growth rate against speed (above 0: unstable)")
    axis.grid(True, alpha=0.3)
    axis.legend()
    figure.tight_layout()
    growth_path = out / f"{stem}_growth_rate.png"
    figure.savefig(growth_path, dpi=110)
    plt.close(figure)
    return [locus, growth_path]


def _body(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-stability", description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="conex_42in",
                        help="preset name or parameter file (default conex_42in)")
    parser.add_argument("--speeds", default=DEFAULT_SPEEDS,
                        help=f"A:B:N, N speeds from A to B m/s (default {DEFAULT_SPEEDS})")
    parser.add_argument("--airload-map", type=Path, default=None,
                        help="quasi-steady airload map CSV (default: potential flow alone)")
    parser.add_argument("--sling-stiffness", type=float, default=0.0,
                        help="sling yaw stiffness [N m/rad] (default 0: a swivel)")
    parser.add_argument("--four-leg", default=None,
                        help="four-leg sling TOP_RADIUS,BOTTOM_RADIUS,HEIGHT [m] (instead of "
                             "--sling-stiffness)")
    parser.add_argument("--yaw-damping", type=float, default=0.0,
                        help="yaw damper [N m s/rad] (default 0)")
    parser.add_argument("--section", default="rectangle", help="rectangle | ellipse")
    parser.add_argument("--wall-model", default="images",
                        choices=("images", "section", "closed"),
                        help="the tunnel's walls: images (the point dipole's image series, "
                             "default) or section (the rectangular section's exact flow; "
                             "its table is built once, minutes, then cached); closed (side "
                             "walls, floor and ceiling in 3-D; needs --pitch free)")
    parser.add_argument("--pitch", default="locked", choices=("locked", "free"),
                        help="locked: the roll-yaw analysis (default); free: roll, pitch "
                             "and yaw, the 6-state modes about the trailing equilibrium")
    parser.add_argument("--drag-coefficient", type=float, default=None,
                        help=f"C_D on the frontal area at yaw 0, with --pitch free (default "
                             f"{DEFAULT_DRAG_COEFFICIENT:g}; an --airload-map's C_D replaces "
                             f"it)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--out", type=Path, default=Path("out/stability"),
                        help="directory for the plots (default ./out/stability)")
    args = parser.parse_args(argv)
    speeds = parse_speeds(args.speeds)
    config = load_preset(args.preset)
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=args.sling_stiffness,
                    yaw_damping_n_m_s_per_rad=args.yaw_damping, section=args.section,
                    four_leg_sling=parse_four_leg(args.four_leg) if args.four_leg else None,
                    airload_map=load_airload_map(args.airload_map) if args.airload_map
                    else None)
    stem = Path(str(args.preset)).stem
    tunnel = config.replace(wall_model=args.wall_model, forcing="none")
    free = config.replace(wall_model="none", forcing="none")
    if args.wall_model == "closed":
        # Free air for the 3-D box is the same 3-D box (its ellipsoid-scaled dipole and
        # Munk moment), its walls FREE_AIR_BOX_LENGTHS box lengths away: the 2-D strip's
        # free air would compare a different body.
        far = FREE_AIR_BOX_LENGTHS * max(config.box_length_m, config.box_width_m,
                                         config.box_height_m)
        free = config.replace(wall_model="closed", forcing="none", tunnel_width_m=far,
                              tunnel_height_m=far, box_rest_height_m=0.0)
    if args.pitch == "free":
        return _pitch_free(args, config, yaw, speeds, stem, tunnel, free)
    if args.drag_coefficient is not None:
        raise SlungSimError("--drag-coefficient is the pitch's drag: use it with --pitch free")
    if args.wall_model == "closed":
        raise SlungSimError("--wall-model closed needs --pitch free (the roll-yaw analysis is "
                            "planar: the side walls only)")
    reports = [analyse(tunnel, yaw, speeds, f"{stem} ({config.tunnel_width_m:g} m)"),
               analyse(free, yaw, speeds, "free air")]
    at_preset = reference_points(list(zip((tunnel, free), reports)), yaw,
                                 config.freestream_speed_m_s)
    plots = plot_reports(args.out, reports, stem)
    if args.json:
        data = report_json(reports)
        data["preset"] = str(args.preset)
        data["plots"] = [str(path) for path in plots]
        data["at_preset_speed"] = [
            {"case": label, "branch": name, "speed_m_s": config.freestream_speed_m_s,
             "yaw_angle_rad": point.yaw_angle_rad if point else None,
             "roll_frequency_rad_s": _finite(point.frequency_of("roll")) if point else None,
             "yaw_frequency_rad_s": _finite(point.frequency_of("yaw")) if point else None}
            for label, name, point in at_preset]
        print(json.dumps(data, indent=1))
    else:
        walls_text = "exact image series" if args.wall_model == "images" \
            else "the section's exact flow (boundary integral)"
        print(f"slung-stability: {args.preset}; walls: {walls_text}; section "
              f"{args.section}; airload map: {args.airload_map or 'none (potential flow)'}; "
              f"sling yaw stiffness {yaw.sling_yaw_stiffness_n_m_per_rad:g} N m/rad"
              + (f" (four legs {yaw.four_leg_sling})" if yaw.four_leg_sling else ""))
        print(format_report(reports, config.freestream_speed_m_s, at_preset))
        print(f"plots: {', '.join(str(path) for path in plots)}")
    return 0


_WALLS_TEXT = {"images": "exact image series",
               "section": "the section's exact flow (boundary integral)",
               "closed": "the closed section in 3-D (side walls, floor and ceiling)"}


def _pitch_free(args: Any, config: ExperimentConfig, yaw: YawConfig, speeds: np.ndarray,
                stem: str, tunnel: ExperimentConfig, free: ExperimentConfig) -> int:
    """``--pitch free``: the 6-state modes, their table, JSON and plots."""
    from slung_sim.tools.stability import pitch as sp
    drag = DEFAULT_DRAG_COEFFICIENT if args.drag_coefficient is None else args.drag_coefficient
    pitch = PitchConfig(mode=PitchMode.FREE, drag_coefficient=drag)
    size = (f"{config.tunnel_width_m:g} m" if args.wall_model != "closed"
            else f"{config.tunnel_width_m:g} x {config.tunnel_height_m:g} m")
    reports = [sp.analyse_pitch(tunnel, yaw, pitch, speeds, f"{stem} ({size})"),
               sp.analyse_pitch(free, yaw, pitch, speeds,
                                "free air (3-D box)" if args.wall_model == "closed"
                                else "free air")]
    at_preset = sp.reference_points(list(zip((tunnel, free), reports)), yaw, pitch,
                                    config.freestream_speed_m_s)
    plots = sp.plot_pitch_reports(args.out, reports, stem)
    if args.json:
        data = sp.pitch_report_json(reports)
        data["preset"] = str(args.preset)
        data["drag_coefficient"] = drag
        data["plots"] = [str(path) for path in plots]
        data["at_preset_speed"] = [
            {"case": label, "branch": name, "speed_m_s": config.freestream_speed_m_s,
             "pitch_angle_rad": point.pitch_angle_rad if point else None,
             "yaw_angle_rad": point.yaw_angle_rad if point else None,
             **{f"{axis}_frequency_rad_s": _finite(point.frequency_of(axis)) if point else None
                for axis in ("roll", "pitch", "yaw")}}
            for label, name, point in at_preset]
        print(json.dumps(data, indent=1))
        return 0
    print(f"slung-stability: {args.preset}; pitch free (C_D {drag:g}"
          + (", the map's C_D(psi)" if args.airload_map else "") + f"); walls: "
          f"{_WALLS_TEXT[args.wall_model]}; section {args.section}; airload map: "
          f"{args.airload_map or 'none (potential flow)'}; sling yaw stiffness "
          f"{yaw.sling_yaw_stiffness_n_m_per_rad:g} N m/rad"
          + (f" (four legs {yaw.four_leg_sling})" if yaw.four_leg_sling else ""))
    print(sp.format_pitch_report(reports, at_preset, config.freestream_speed_m_s))
    print(f"plots: {', '.join(str(path) for path in plots)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_cli(_body, argv)
