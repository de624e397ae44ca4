"""``slung-cases``: run the paper's Cases 1 to 5 on the presets, write series and plots.

For each case it writes the time series (CSV) and PNG plots into ``--out``: theta(t)
for Cases 1 to 4 (the paper's Figs. 4 and 5), the 42-inch against the 9-ft tunnel
(Fig. 6), and for Case 5 the amplitude at the end of the run against tunnel width,
against box width and against flatness. It then prints a table (case, wall model,
frequency, amplitude at the end, growth factor, verdict) and the 42-inch preset's
frequency beside the 3.7 rad/s measured in that tunnel.

Cases 2, 4 and 5 are run with each wall model of ``--wall-models`` (default
``paper,images``: the paper's model and the exact image series). Cases 1 to 4 use the
nodes' stepper (forces held over each step); the Case 5 sweeps integrate the continuous
equation (forces at every RK4 stage), so their 42-inch row sits slightly above Case 4.
"""
from __future__ import annotations

import csv
import dataclasses
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.physics import cases
from slung_sim.physics.pendulum.integrate import Trajectory, simulate
from slung_sim.physics.presets import MEASURED_FREQUENCY_42IN_RAD_S, load_preset
from slung_sim.physics.walls.base import parse_wall_model_name
from slung_sim.ros_common.cli import OneLineParser, run_cli

#: Run length of ``--quick`` [s].
QUICK_DURATION_S: float = 10.0


def write_trajectory_csv(path: Path, trajectory: Trajectory) -> None:
    """time_s, swing_angle_rad, swing_rate_rad_s, wall_force_n, yaw_force_n per step."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time_s", "swing_angle_rad", "swing_rate_rad_s", "wall_force_n",
                         "wall_stiffness_n_per_m", "yaw_force_n"])
        writer.writerows(zip(trajectory.time_s, trajectory.swing_angle_rad,
                             trajectory.swing_rate_rad_s, trajectory.wall_force_n,
                             trajectory.wall_stiffness_n_per_m, trajectory.yaw_force_n))


def plot_angles(path: Path, title: str, series: Sequence[tuple[str, Trajectory]]) -> None:
    """theta(t) [deg] of one or more (label, trajectory) pairs."""
    figure, axis = plt.subplots(figsize=(9, 4))
    for label, trajectory in series:
        axis.plot(trajectory.time_s, np.degrees(trajectory.swing_angle_rad), lw=0.8, label=label)
    axis.set_xlabel("time [s]")
    axis.set_ylabel("swing angle theta [deg]")
    axis.set_title(title)
    axis.grid(True, alpha=0.3)
    if len(series) > 1:
        axis.legend(loc="upper left")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_sweeps(out: Path, sweeps_by_model: Mapping[str, Mapping[str, cases.SweepResult]],
                duration_s: float) -> list[Path]:
    """Case 5: amplitude at the end against each swept quantity, one line per wall model."""
    written = []
    labels = {"tunnel_width_m": "tunnel width [m]", "box_width_m": "box width [m]",
              "flatness": "flatness A_ref / planform [-]"}
    for parameter, label in labels.items():
        figure, axis = plt.subplots(figsize=(6, 4))
        for model, sweeps in sweeps_by_model.items():
            sweep = sweeps[parameter]
            amplitude = np.degrees(sweep.batch.amplitude_at_end_rad)
            axis.plot(sweep.values, amplitude, "o-", label=model)
            for value, status in zip(sweep.values, sweep.batch.status):
                if status:
                    axis.axvline(value, color="r", alpha=0.3, lw=4)
        axis.set_xlabel(label)
        axis.set_ylabel(f"amplitude at {duration_s:g} s [deg]")
        axis.set_title(f"Case 5: {label.split(' [')[0]} (red: wall contact)")
        axis.grid(True, alpha=0.3)
        axis.legend()
        figure.tight_layout()
        path = out / f"case5_{parameter}.png"
        figure.savefig(path, dpi=120)
        plt.close(figure)
        written.append(path)
    return written


def write_sweep_csv(path: Path, sweep: cases.SweepResult) -> None:
    """One row per swept value."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([sweep.parameter, "status", "amplitude_at_end_rad", "first_peak_rad",
                         "frequency_rad_s", "max_abs_angle_rad"])
        batch = sweep.batch
        writer.writerows(zip(sweep.values, batch.status, batch.amplitude_at_end_rad,
                             batch.first_peak_rad, batch.frequency_rad_s,
                             batch.max_abs_angle_rad))


def format_table(rows: Sequence[cases.RunSummary], duration_s: float) -> str:
    """The summary table as fixed-width text."""
    header = (f"{'case':40s} {'wall model':11s} {'frequency [rad/s]':>17s} "
              f"{f'amplitude at {duration_s:g} s [deg]':>25s} {'growth factor':>13s}  verdict")
    lines = [header, "-" * len(header)]
    for row in rows:
        lines.append(f"{row.label:40s} {row.wall_model:11s} {row.frequency_rad_s:17.4f} "
                     f"{math.degrees(row.amplitude_at_end_rad):25.3f} {row.growth_factor:13.4f}"
                     f"  {row.verdict}")
    return "\n".join(lines)


def run(out: Path, preset: str, harper_preset: str, wall_models: Sequence[str],
        quick: bool) -> str:
    """Run everything, write the files, return the report text."""
    base = load_preset(preset)
    harper = load_preset(harper_preset)
    if quick:
        base = base.replace(duration_s=QUICK_DURATION_S)
        harper = harper.replace(duration_s=QUICK_DURATION_S)
    duration = base.step_count * base.dt_s
    out.mkdir(parents=True, exist_ok=True)
    rows: list[cases.RunSummary] = []
    sweeps_by_model: dict[str, dict[str, cases.SweepResult]] = {}

    def record(label: str, run_: cases.CaseRun, stem: str, title: str) -> None:
        rows.append(dataclasses.replace(run_.summary, label=label))
        write_trajectory_csv(out / f"{stem}.csv", run_.trajectory)
        plot_angles(out / f"{stem}.png", title, [(stem, run_.trajectory)])

    case1 = cases.run_case(1, base)
    record("1 " + cases.CASE_TITLES[1], case1, "case1", "Case 1: pendulum, no walls")
    case3 = cases.run_case(3, base)
    record("3 " + cases.CASE_TITLES[3], case3, "case3",
           f"Case 3: sine yaw force {base.forcing_amplitude_n:g} N at "
           f"{case3.trajectory.forcing.frequency_rad_s:.4f} rad/s, no walls (cf. Fig. 4)")
    for model in wall_models:
        case2 = cases.run_case(2, base, wall_model=model)
        record("2 " + cases.CASE_TITLES[2], case2, f"case2_{model}",
               f"Case 2: pendulum + {model} walls")
        case4 = cases.run_case(4, base, wall_model=model)
        gain = case4.config.forcing_gain_s
        record("4 " + cases.CASE_TITLES[4], case4, f"case4_{model}",
               f"Case 4: {model} walls + wall-derivative yaw force, gain {gain:.4g} s "
               f"(cf. Fig. 5)")
        harper4 = simulate(cases.case_config(4, harper, wall_model=model, gain_s=gain))
        rows.append(cases.summarize("5 Harper 7x9 ft preset", harper4))
        write_trajectory_csv(out / f"case5_harper_{model}.csv", harper4)
        plot_angles(out / f"case5_tunnels_{model}.png",
                    f"Case 5: 42-inch vs 9-ft tunnel, {model} walls, gain {gain:.4g} s "
                    f"(cf. Fig. 6)",
                    [(f"42-inch ({base.tunnel_width_m:g} m)", case4.trajectory),
                     (f"Harper 7x9 ft ({harper.tunnel_width_m:g} m)", harper4)])
        sweeps = cases.run_case5(base, gain, wall_model=model)
        sweeps_by_model[model] = sweeps
        for sweep in sweeps.values():
            write_sweep_csv(out / f"case5_{sweep.parameter}_{model}.csv", sweep)
            rows.extend(sweep.summaries())
    plot_sweeps(out, sweeps_by_model, duration)

    free = case1.summary.frequency_rad_s
    walled = [r for r in rows if r.label.startswith("2 ")]
    lines = [format_table(rows, duration), "",
             f"42-inch preset ({preset}): small-angle frequency "
             f"{base.small_angle_frequency_rad_s:.4f} rad/s (the paper's simulated 4.51); "
             f"free swing from {math.degrees(base.initial_angle_rad):g} deg "
             f"{free:.4f} rad/s"]
    for row in walled:
        lines.append(f"  with {row.wall_model} walls (Case 2): {row.frequency_rad_s:.4f} rad/s")
    excess = base.small_angle_frequency_rad_s / MEASURED_FREQUENCY_42IN_RAD_S - 1
    lines.append(f"  measured in the 42-inch tunnel: {MEASURED_FREQUENCY_42IN_RAD_S} rad/s; the "
                 f"small-angle value is {100 * excess:.1f}% higher")
    lines.append(f"files: {out.resolve()}")
    return "\n".join(lines)


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-cases", description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/cases"),
                        help="output directory (default ./out/cases)")
    parser.add_argument("--preset", default="conex_42in",
                        help="base preset name or parameter file (default conex_42in)")
    parser.add_argument("--harper-preset", default="conex_harper_7x9",
                        help="the larger tunnel for the Fig. 6 comparison")
    parser.add_argument("--wall-models", default="paper,images",
                        help="comma-separated wall models for Cases 2, 4, 5")
    parser.add_argument("--quick", action="store_true",
                        help=f"runs of {QUICK_DURATION_S:g} s instead of the preset's duration")
    args = parser.parse_args(argv)
    if args.out.exists() and not args.out.is_dir():
        raise SlungSimError(f"--out {str(args.out)!r} is a file; give a folder (it is made "
                            "when missing)")
    models = [m.strip() for m in args.wall_models.split(",") if m.strip()]
    for model in models:
        parse_wall_model_name(model)
        if model == "none":
            raise SlungSimError("--wall-models: 'none' has no walls for Cases 2, 4 and 5")
    print(run(args.out, args.preset, args.harper_preset, models, args.quick))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: 0 done, 2 on bad input (one ``error:`` line)."""
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
