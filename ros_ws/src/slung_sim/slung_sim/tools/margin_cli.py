"""``slung-margin RUN...``: predict the divergence speed from recorded subcritical runs.

Each RUN is a bag (its LoadState swing and yaw, or TrackedAngle swing), an encoder log
or a tracked-angle CSV (``slung-track``'s, with a ``yaw_angle_rad`` column too where the
source has one), taken at one tunnel speed: give ``--speed`` once per run, in the same
order. It identifies each run's modes (matrix pencil and least squares, 95 % intervals),
fits the margin trends against speed and extrapolates the zero-margin speed with its
band. Prints the table (or ``--json``), writes ``margin.json`` and ``margin.png`` into
``--out``. Method: docs/physics.md, "Predicting divergence".
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from slung_sim.errors import SlungSimError
from slung_sim.modal.identify import identify_modes
from slung_sim.modal.recorded import read_run
from slung_sim.modal.report import results_json, step_predictions, trend_json, write_results
from slung_sim.modal.sweep import SWING, YAW, SpeedPoint
from slung_sim.plots.margin_plot import plot_margin
from slung_sim.ros_common.cli import OneLineParser, run_cli


def _body(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(prog="slung-margin", description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", metavar="RUN", help="bag directory or CSV")
    parser.add_argument("--speed", type=float, action="append", required=True,
                        help="the tunnel speed of each RUN [m/s], once per run, in order")
    parser.add_argument("--channel", choices=(SWING, YAW), default=SWING,
                        help="what a one-angle CSV measures (default swing)")
    parser.add_argument("--counts-per-rev", type=float, default=None,
                        help="encoder counts per revolution, for logs in counts")
    parser.add_argument("--max-modes", type=int, default=4)
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument("--out", type=Path, default=Path("out/margin"))
    # Intermixed: ``RUN --speed U RUN --speed U`` as well as all runs, then all speeds.
    args = parser.parse_intermixed_args(argv)
    if len(args.speed) != len(args.runs):
        raise SlungSimError(f"{len(args.runs)} runs but {len(args.speed)} --speed values: give "
                            f"one --speed per run, in the same order")
    runs = sorted((read_run(path, speed, args.channel, args.counts_per_rev)
                   for path, speed in zip(args.runs, args.speed)),
                  key=lambda run: run.speed_m_s)
    points = []
    for run in runs:
        try:
            identification = identify_modes(run.time_s, run.channels, max_modes=args.max_modes)
        except SlungSimError as error:
            raise SlungSimError(f"{run.source}: {error}") from None
        points.append(SpeedPoint(run.speed_m_s, identification))
    channels = tuple(name for name in (SWING, YAW) if all(name in r.channels for r in runs))
    if not channels:
        raise SlungSimError("the runs share no channel (some measure swing, some yaw only)")
    static_channel = YAW if YAW in channels else SWING
    steps = step_predictions(points, static_channel, channels)
    args.out.mkdir(parents=True, exist_ok=True)
    plot = plot_margin(args.out / "margin.png", points, steps, channels, static_channel,
                       f"margin trend from {len(runs)} recorded runs")
    final = steps[-1].predicted
    data: dict[str, object] = {
        "runs": [{"source": r.source, "speed_m_s": r.speed_m_s,
                  "channels": sorted(r.channels)} for r in runs],
        "speeds": results_json(points, steps, channels),
        "prediction": trend_json(final), "plot": str(plot)}
    write_results(args.out / "margin.json", data, args.json,
                  f"slung-margin: {len(runs)} runs, channels {', '.join(channels)}",
                  points, steps, channels)
    if not args.json:
        print(f"files: {args.out / 'margin.json'}, {plot}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point."""
    return run_cli(_body, argv)
