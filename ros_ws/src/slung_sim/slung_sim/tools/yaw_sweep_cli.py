"""``slung-yaw-sweep``: roll-yaw stability or time-domain runs over one parameter, on dask.

``--parameter`` is one of freestream_speed_m_s, tunnel_width_m, box_width_m,
sling_yaw_stiffness_n_m_per_rad or airload_map (values: CSV paths or ``none``). Tasks
run on an embedded dask LocalCluster (one in-process worker, two threads) unless
``--scheduler ADDRESS`` names a running one or ``--serial`` asks for no dask; results
are the same either way. Writes a CSV and a plot into ``--out`` and prints the table.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import load_preset
from slung_sim.physics.stability.sweeps import (
    SWEEP_PARAMETERS,
    StabilityPoint,
    TimeDomainPoint,
    run_tasks,
    stability_point,
    sweep_tasks,
    time_domain_point,
)
from slung_sim.physics.yaw.dynamics import YawConfig
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_sim.tools.stability.cli import DEFAULT_SPEEDS, parse_speeds


def write_rows(path: Path, rows: Sequence[StabilityPoint] | Sequence[TimeDomainPoint]) -> None:
    """One CSV row per variant, the NamedTuple's fields as columns."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(rows[0]._fields)
        writer.writerows(rows)


def plot_rows(path: Path, rows: Sequence[StabilityPoint] | Sequence[TimeDomainPoint],
              columns: Sequence[str], title: str) -> None:
    """The chosen columns against the swept value (by position for map paths)."""
    labels = [row.value_label for row in rows]
    try:
        x = [float(label) for label in labels]
        ticks = None
    except ValueError:
        x, ticks = list(range(len(labels))), labels
    figure, axis = plt.subplots(figsize=(7, 4))
    for column in columns:
        axis.plot(x, [float(getattr(row, column)) for row in rows], "o-", label=column)
    if ticks is not None:
        axis.set_xticks(x, [Path(t).name for t in ticks], rotation=20)
    axis.set_xlabel(rows[0].parameter)
    axis.set_title(title)
    axis.grid(True, alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _body(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-yaw-sweep", description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="conex_42in")
    parser.add_argument("--parameter", required=True, help="|".join(SWEEP_PARAMETERS))
    parser.add_argument("--values", required=True,
                        help="comma-separated values (airload_map: CSV paths or none)")
    parser.add_argument("--kind", choices=("stability", "time"), default="stability")
    parser.add_argument("--speeds", default=DEFAULT_SPEEDS, help="stability speed grid A:B:N")
    parser.add_argument("--sling-stiffness", type=float, default=0.0)
    parser.add_argument("--yaw-damping", type=float, default=0.0)
    parser.add_argument("--initial-yaw-deg", type=float, default=5.0,
                        help="time runs: yaw at t = 0 [deg] (default 5)")
    parser.add_argument("--duration", type=float, default=20.0, help="time runs [s]")
    parser.add_argument("--dt", type=float, default=0.002, help="time runs' step [s]")
    parser.add_argument("--free-air", action="store_true", help="no walls")
    parser.add_argument("--scheduler", default=None, help="dask scheduler address")
    parser.add_argument("--serial", action="store_true", help="no dask")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("out/yaw_sweep"))
    args = parser.parse_args(argv)
    if args.serial and args.scheduler:
        raise SlungSimError("--serial and --scheduler exclude each other")
    values = [v.strip() for v in args.values.split(",") if v.strip()]
    if not values:
        raise SlungSimError(f"--values {args.values!r} has no values")
    config = load_preset(args.preset).replace(
        wall_model="none" if args.free_air else "images", forcing="none")
    yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=args.sling_stiffness,
                    yaw_damping_n_m_s_per_rad=args.yaw_damping)
    if args.kind == "time":
        config = config.replace(duration_s=args.duration, dt_s=args.dt)
        yaw = YawConfig(sling_yaw_stiffness_n_m_per_rad=args.sling_stiffness,
                        yaw_damping_n_m_s_per_rad=args.yaw_damping,
                        initial_yaw_rad=math.radians(args.initial_yaw_deg))
    tasks = sweep_tasks(config, yaw, args.parameter, values, parse_speeds(args.speeds))
    rows: Sequence[StabilityPoint] | Sequence[TimeDomainPoint]
    if args.kind == "stability":
        rows = run_tasks(stability_point, tasks, scheduler=args.scheduler, serial=args.serial,
                         progress=not args.no_progress)
    else:
        rows = run_tasks(time_domain_point, tasks, scheduler=args.scheduler,
                         serial=args.serial, progress=not args.no_progress)
    args.out.mkdir(parents=True, exist_ok=True)
    stem = f"{args.kind}_{args.parameter}"
    write_rows(args.out / f"{stem}.csv", rows)
    columns = (("divergence_speed_m_s", "oscillatory_speed_m_s") if args.kind == "stability"
               else ("max_abs_swing_rad", "max_yaw_change_rad"))
    plot_rows(args.out / f"{stem}.png", rows, columns, f"{args.kind} sweep, {args.preset}")
    print(",".join(rows[0]._fields))
    for row in rows:
        print(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row))
    print(f"files: {args.out / (stem + '.csv')}, {args.out / (stem + '.png')}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_cli(_body, argv)
