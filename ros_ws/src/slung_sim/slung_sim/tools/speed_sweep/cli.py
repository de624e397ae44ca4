"""``slung-speed-sweep``: predict the divergence speed from runs below it.

Runs a preset's roll-yaw model at each of ``--speeds A:B:N`` from a small disturbance
(the compiled batch, all speeds at once; ``--dask`` or ``--scheduler ADDRESS`` runs one
task per speed on dask), identifies each run's modes with intervals, fits the margin
trends (frequency squared against speed squared; damping against speed; the
Zimmerman-Weissenburger margin of two coupled modes) and extrapolates the zero-margin
speed with its 95 % band after each speed. ``--stop-margin M`` runs the speeds in order
and stops once the predicted margin at the last speed run falls below M. Prints the table
(or ``--json``) and writes ``speed_sweep.json`` and ``speed_sweep.png`` into ``--out``,
beside the linear truth of ``slung-stability``. Method: docs/physics.md, "Predicting
divergence".
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slung_sim.errors import SlungSimError
from slung_sim.modal.report import (
    StepPrediction,
    results_json,
    step_predictions,
    trend_json,
    write_results,
)
from slung_sim.modal.sweep import (
    SWING,
    YAW,
    Disturbance,
    SpeedPoint,
    SweepTask,
    run_speeds,
    speed_point,
    sweep_points,
)
from slung_sim.physics.presets import ExperimentConfig, load_preset
from slung_sim.physics.stability.modes import StabilityReport, analyse
from slung_sim.physics.stability.sweeps import run_tasks
from slung_sim.physics.yaw.airload_map import load_airload_map
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.plots.margin_plot import LinearCurve, plot_margin
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.tools.stability.cli import parse_four_leg, parse_speeds

CHANNELS: tuple[str, ...] = (SWING, YAW)
#: Linear-model mode names -> the sweep's channels.
DOMINANT_CHANNEL: dict[str, str] = {"roll": SWING, "yaw": YAW}


def linear_curve(report: StabilityReport) -> LinearCurve:
    """The narrow branch's |s|^2 and damping ratio of each mode, and its first onset."""
    branch = report.branch("narrow")
    speeds = np.array([p.speed_m_s for p in branch.points])
    stiffness: dict[str, list[float]] = {SWING: [], YAW: []}
    damping: dict[str, list[float]] = {SWING: [], YAW: []}
    for point in branch.points:
        for name, channel in DOMINANT_CHANNEL.items():
            found = [m for m in point.modes if m.dominant == name and m.oscillatory]
            mode = found[0] if found else None
            stiffness[channel].append(abs(mode.eigenvalue) ** 2 if mode else math.nan)
            damping[channel].append(-mode.growth_rate_per_s / abs(mode.eigenvalue)
                                    if mode else math.nan)
    onsets = [(o.speed_m_s, label) for o, label in
              ((branch.static_divergence, "static divergence"),
               (branch.oscillatory_instability, "oscillatory onset")) if o is not None]
    speed, label = min(onsets, default=(math.nan, ""))
    return LinearCurve(speeds, {k: np.array(v) for k, v in stiffness.items()},
                       {k: np.array(v) for k, v in damping.items()}, speed, label)


def run_sweep(tasks: Sequence[SweepTask], stop_margin: float | None, use_dask: bool,
              scheduler: str | None, progress: bool) -> tuple[list[SpeedPoint], str]:
    """The points run, and why the sweep ended."""
    if stop_margin is None:
        if use_dask:
            return run_tasks(speed_point, tasks, scheduler=scheduler, progress=progress), \
                "all speeds run"
        return sweep_points(tasks), "all speeds run"
    points: list[SpeedPoint] = []
    for task in tasks:
        try:
            if use_dask:
                points += run_tasks(speed_point, [task], scheduler=scheduler, progress=False)
            else:
                points += sweep_points([task])
        except SlungSimError as error:
            return points, f"stopped at {task.speed_m_s:.4g} m/s: {error}"
        step = step_predictions(points, YAW, CHANNELS)[-1]
        if math.isfinite(step.margin) and step.margin < stop_margin:
            return points, (f"stopped: the predicted margin {step.margin:.3f} at "
                            f"{task.speed_m_s:.4g} m/s is below --stop-margin {stop_margin:g}")
    return points, "all speeds run (the margin stayed above --stop-margin)"


def save_run(directory: Path, task: SweepTask) -> Path:
    """The task's (first-amplitude) run as a CSV slung-margin reads."""
    run = run_speeds([task._replace(disturbance=task.disturbance.scaled(1.0))])[0]
    path = directory / f"run_{task.speed_m_s:.4f}mps.csv"
    with path.open("w") as stream:
        stream.write(f"# slung-speed-sweep run at {task.speed_m_s!r} m/s\n")
        stream.write("time_s,swing_angle_rad,yaw_angle_rad\n")
        for row in zip(run.time_s, run.swing_angle_rad, run.yaw_angle_rad):
            stream.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def _model(args: argparse.Namespace) -> tuple[ExperimentConfig, YawConfig]:
    config = load_preset(args.preset).replace(
        wall_model="none" if args.free_air else "images", forcing="none")
    if args.roll_damping is not None:
        config = config.replace(damping_n_m_s_per_rad=args.roll_damping)
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=args.sling_stiffness,
                    yaw_damping_n_m_s_per_rad=args.yaw_damping,
                    four_leg_sling=parse_four_leg(args.four_leg) if args.four_leg else None,
                    airload_map=load_airload_map(args.airload_map) if args.airload_map
                    else None)
    return config, yaw


def _graph_yaw_flags(args: argparse.Namespace) -> list[str]:
    """The yaw model as slung-closed-loop's flags."""
    flags = ["--yaw-damping", repr(args.yaw_damping)]
    if args.four_leg:
        flags += ["--four-leg", args.four_leg]
    else:
        flags += ["--sling-yaw-stiffness", repr(args.sling_stiffness)]
    if args.airload_map:
        flags += ["--airload-map", str(args.airload_map)]
    return flags


def _body(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-speed-sweep", description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="conex_42in")
    parser.add_argument("--speeds", required=True, help="A:B:N, N speeds from A to B m/s")
    parser.add_argument("--stop-margin", type=float, default=None,
                        help="stop once the predicted margin 1 - U/U_predicted at the last "
                             "speed falls below this (0..1)")
    parser.add_argument("--four-leg", default=None, help="TOP_RADIUS,BOTTOM_RADIUS,HEIGHT [m]")
    parser.add_argument("--sling-stiffness", type=float, default=0.0, help="[N m/rad]")
    parser.add_argument("--yaw-damping", type=float, default=0.0, help="[N m s/rad]")
    parser.add_argument("--roll-damping", type=float, default=None,
                        help="swing damping [N m s/rad] (default: the preset's)")
    parser.add_argument("--airload-map", type=Path, default=None, help="airload map CSV")
    parser.add_argument("--free-air", action="store_true", help="no walls")
    parser.add_argument("--disturbance-deg", type=float, default=2.0,
                        help="swing and yaw at t = 0 [deg] (default 2)")
    parser.add_argument("--second-amplitude", type=float, default=0.5,
                        help="also run each speed from this fraction of the disturbance and "
                             "extrapolate to zero amplitude (0: one run per speed; default 0.5)")
    parser.add_argument("--duration", type=float, default=30.0, help="each run [s]")
    parser.add_argument("--dt", type=float, default=0.002, help="step [s]")
    parser.add_argument("--dask", action="store_true",
                        help="one task per speed on an embedded dask cluster")
    parser.add_argument("--scheduler", default=None,
                        help="address of a running dask scheduler (implies --dask)")
    parser.add_argument("--graph", choices=("lockstep", "realtime"), default=None,
                        help="run each speed through the ROS graph (slung-closed-loop, "
                             "recorded) in lockstep or real time instead of offline")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--save-runs", action="store_true",
                        help="also write each speed's run as run_<speed>mps.csv (time_s, "
                             "swing_angle_rad, yaw_angle_rad), input for slung-margin")
    parser.add_argument("--out", type=Path, default=Path("out/speed_sweep"))
    args = parser.parse_args(argv)
    speeds = parse_speeds(args.speeds)
    if speeds[0] <= 0.0 or speeds.size < 3:
        raise SlungSimError(f"--speeds {args.speeds!r} needs A > 0 (a trend needs the flow "
                            f"on) and N >= 3 (a trend needs three speeds)")
    if args.stop_margin is not None and not 0.0 < args.stop_margin < 1.0:
        raise SlungSimError(f"--stop-margin {args.stop_margin!r} must be between 0 and 1")
    if not 0.0 <= args.second_amplitude < 1.0:
        raise SlungSimError(f"--second-amplitude {args.second_amplitude!r} must be in [0, 1)")
    if not (args.disturbance_deg > 0.0 and args.duration > 0.0 and args.dt > 0.0):
        raise SlungSimError("--disturbance-deg, --duration and --dt must be > 0")
    if args.duration / args.dt < 100:
        raise SlungSimError(f"--duration {args.duration:g} s at --dt {args.dt:g} s is fewer "
                            f"than 100 steps")
    config, yaw = _model(args)
    angle = math.radians(args.disturbance_deg)
    disturbance = Disturbance(angle, angle, args.duration, args.dt, args.second_amplitude)
    tasks = [SweepTask(config, yaw, float(s), disturbance) for s in speeds]
    if args.graph:
        if args.dask or args.scheduler or args.stop_margin is not None:
            raise SlungSimError("--graph runs the speeds one by one through the graph: no "
                                "--dask, --scheduler or --stop-margin with it")
        from slung_sim.tools.speed_sweep.graph import graph_points
        points = graph_points(tasks, args.out, args.graph, _graph_yaw_flags(args),
                              args.free_air, not args.json)
        ending = f"all speeds run through the graph ({args.graph})"
    else:
        points, ending = run_sweep(tasks, args.stop_margin, args.dask or bool(args.scheduler),
                                   args.scheduler, not args.no_progress)
    if not points:
        raise SlungSimError(f"no speed could be identified ({ending})")
    steps: list[StepPrediction] = step_predictions(points, YAW, CHANNELS)
    truth = linear_curve(analyse(config, yaw, np.linspace(0.0, 3.0 * float(speeds[-1]), 151),
                                 "linear"))
    args.out.mkdir(parents=True, exist_ok=True)
    if args.save_runs:
        for task in tasks[:len(points)]:
            save_run(args.out, task)
    walls = "free air" if args.free_air else f"{config.tunnel_width_m:g} m tunnel"
    plot = plot_margin(args.out / "speed_sweep.png", points, steps, CHANNELS, YAW,
                       f"{args.preset}, {walls}: margin trend", truth)
    final = steps[-1].predicted
    data: dict[str, object] = {
        "preset": str(args.preset), "walls": walls, "ending": ending,
        "speeds": results_json(points, steps, CHANNELS),
        "prediction": trend_json(final),
        "linear_truth": {"onset_speed_m_s": truth.onset_speed_m_s
                         if math.isfinite(truth.onset_speed_m_s) else None,
                         "onset": truth.onset_label or None},
        "plot": str(plot)}
    write_results(args.out / "speed_sweep.json", data, args.json,
                  f"slung-speed-sweep: {args.preset}, {walls}; {len(points)} speeds; {ending}",
                  points, steps, CHANNELS)
    if args.json:
        return 0
    if math.isfinite(truth.onset_speed_m_s):
        error = ""
        if final is not None and math.isfinite(final.zero_speed_m_s):
            relative = final.zero_speed_m_s / truth.onset_speed_m_s - 1.0
            error = f" (prediction {100.0 * relative:+.2f} %)"
        print(f"linear model ({'slung-stability'}): {truth.onset_label} at "
              f"{truth.onset_speed_m_s:.4f} m/s{error}")
    print(f"files: {args.out / 'speed_sweep.json'}, {plot}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_cli(_body, argv)
