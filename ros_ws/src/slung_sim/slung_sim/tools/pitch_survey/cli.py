"""``slung-pitch-survey``: does the free load describe a conical oscillation, from what speed?

One run of the roll-pitch-yaw model per tunnel speed (``--speeds A:B:N`` m/s) in the
preset's tunnel with ``--wall-model`` (``images``: side walls only; ``closed``: side
walls, floor and ceiling), each started at the trailing angle with a small swing and
yaw. It prints a table (trailing angle, swing and pitch amplitudes, the conical
amplitude at the start and the end and its growth rate, the yaw's regime, wall contact),
the lowest speed whose orbit opens and grows, and writes ``pitch_survey.json`` and
``pitch_survey.png`` into ``--out``. The summaries: :mod:`slung_sim.tools.pitch_survey.survey`.
"""
from __future__ import annotations

import concurrent.futures
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import MPH_M_S, load_preset
from slung_sim.physics.spatial.parameters import DEFAULT_DRAG_COEFFICIENT
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.tools.pitch_survey.survey import (
    SurveyRow,
    SurveySetup,
    conical_onset_m_s,
    survey_speed,
)
from slung_sim.tools.stability.cli import parse_four_leg, parse_speeds


def _row_json(row: SurveyRow) -> dict[str, object]:
    values = row._asdict()
    values["status"] = row.status.name
    values["yaw_regime"] = row.yaw_regime.value
    values["conical"] = row.conical
    return {key: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for key, v in values.items()}


def _table(rows: Sequence[SurveyRow]) -> str:
    lines = ["speed [m/s] (mph)  trail [deg]  swing [deg]  pitch [deg]  conical start -> end"
             " [deg]  growth [1/s]  orbit growth  yaw        end"]
    for r in rows:
        end = "ran" if r.status.name == "OK" else \
            f"{r.status.name.lower()} t={r.end_time_s:.2f} s"
        degrees = [math.degrees(value) for value in (
            r.trailing_pitch_rad, r.swing_amplitude_rad, r.pitch_amplitude_rad,
            r.conical_start_rad, r.conical_end_rad)]
        lines.append(
            f"{r.speed_m_s:6.2f} ({r.speed_m_s / MPH_M_S:5.1f})   {degrees[0]:9.2f}"
            f"  {degrees[1]:11.2f}  {degrees[2]:11.2f}  {degrees[3]:8.3f} -> {degrees[4]:8.3f}"
            f"       {r.conical_growth_rate_per_s:+9.4f}  {r.orbit_growth_rate_per_s:+12.4f}"
            f"  {r.yaw_regime.value:<10} {end}")
    return "\n".join(lines)


def _plot(rows: Sequence[SurveyRow], path: Path, title: str) -> None:
    speeds = [r.speed_m_s for r in rows]
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    top.plot(speeds, [math.degrees(r.swing_amplitude_rad) for r in rows], "o-", label="swing")
    top.plot(speeds, [math.degrees(r.pitch_amplitude_rad) for r in rows], "s-",
             label="pitch about its mean")
    top.plot(speeds, [math.degrees(r.conical_end_rad) for r in rows], "^-",
             label="conical (orbit minor semi-axis), end")
    for r in rows:
        if r.status.name == "WALL_CONTACT":
            top.axvline(r.speed_m_s, color="red", alpha=0.3)
    top.set_ylabel("amplitude over the last orbit [deg]")
    top.set_title(title + " (red: wall contact)")
    top.legend(loc="upper left", fontsize=8)
    bottom.plot(speeds, [r.conical_growth_rate_per_s for r in rows], "^-",
                label="conical amplitude")
    bottom.plot(speeds, [r.orbit_growth_rate_per_s for r in rows], "o-",
                label="orbit (major semi-axis)")
    bottom.axhline(0.0, color="grey", lw=0.8)
    bottom.set_xlabel("tunnel speed [m/s]")
    bottom.set_ylabel("growth rate [1/s]")
    bottom.legend(loc="lower right", fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _body(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-pitch-survey", description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="conex_42in", help="preset name or YAML path")
    parser.add_argument("--speeds", default="2:16:15", help="A:B:N tunnel speeds [m/s]")
    parser.add_argument("--wall-model", default="images",
                        help="images (side walls only), closed (and floor and ceiling), none")
    parser.add_argument("--side-walls-only", action="store_true",
                        help="with --wall-model closed: the 3-D box, the floor and ceiling "
                             "taken away")
    parser.add_argument("--four-leg", default="0.02,0.05,0.25", metavar="TOP,BOTTOM,HEIGHT",
                        help="the four-leg sling [m] ('' for a swivel)")
    parser.add_argument("--drag-coefficient", type=float, default=DEFAULT_DRAG_COEFFICIENT)
    parser.add_argument("--duration-s", type=float, default=60.0)
    parser.add_argument("--initial-swing-deg", type=float, default=3.0)
    parser.add_argument("--initial-yaw-deg", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--out", type=Path, default=Path("out/pitch_survey"))
    args = parser.parse_args(argv)
    if args.workers < 1:
        raise SlungSimError(f"--workers {args.workers} must be at least 1")
    speeds = parse_speeds(args.speeds)
    config = load_preset(args.preset).replace(wall_model=args.wall_model,
                                              duration_s=float(args.duration_s))
    setup = SurveySetup(config=config,
                        legs=parse_four_leg(args.four_leg) if args.four_leg else None,
                        initial_swing_rad=math.radians(args.initial_swing_deg),
                        initial_yaw_rad=math.radians(args.initial_yaw_deg),
                        drag_coefficient=float(args.drag_coefficient),
                        side_walls_only=bool(args.side_walls_only))
    if args.side_walls_only and args.wall_model != "closed":
        raise SlungSimError("--side-walls-only is for --wall-model closed (the 3-D box)")
    # Refuse a bad setup in one line before the pool starts.
    survey_speed(setup._replace(config=config.replace(duration_s=config.dt_s * 2)),
                 float(speeds[0]))
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(survey_speed, [setup] * len(speeds), [float(s) for s in speeds]))
    onset = conical_onset_m_s(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    walls = args.wall_model + (" (side walls only)" if args.side_walls_only else "")
    title = f"{args.preset}, walls {walls}, C_D {args.drag_coefficient:g}"
    report = {"preset": args.preset, "wall_model": args.wall_model,
              "side_walls_only": args.side_walls_only,
              "four_leg": args.four_leg, "drag_coefficient": args.drag_coefficient,
              "duration_s": args.duration_s, "conical_onset_m_s": None if math.isnan(onset)
              else onset, "rows": [_row_json(r) for r in rows]}
    (args.out / "pitch_survey.json").write_text(json.dumps(report, indent=1))
    _plot(rows, args.out / "pitch_survey.png", title)
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(title)
    print(_table(rows))
    print("conical onset (orbit open and amplifying, or a wall contact): "
          + ("none in these speeds" if math.isnan(onset)
             else f"{onset:.2f} m/s ({onset / MPH_M_S:.1f} mph)"))
    print(f"wrote {args.out / 'pitch_survey.json'} and {args.out / 'pitch_survey.png'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_cli(_body, argv)
