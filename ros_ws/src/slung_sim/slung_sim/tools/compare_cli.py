"""``slung-compare``: two traces side by side, aligned, with errors and a PNG overlay.

Examples::

    # vision against encoder, two topics of one bag
    slung-compare run1 --topic-a /encoder/load_state --topic-b /slung/tracked_angle
    # a simulation against an experiment, two bags
    slung-compare sim_bag tunnel_bag --output sim_vs_tunnel.png
    # the paper's Fig. 2: an encoder log against the angles tracked from the video
    slung-compare encoder.csv run_tracked.csv --counts-per-revolution 4096 -o fig2.png

Either trace may be a bag or a CSV file (``.csv``): an encoder log (time and angle, or
time and counts with ``--counts-per-revolution``), a ``slung-track`` CSV or a
``slung-render`` truth CSV; the CSV options apply to every CSV given.

Trace ``b`` is aligned on ``a`` by cross-correlation lag and both are resampled onto
one time base (see ``slung_sim.bag.compare``). The report gives RMS and maximum error,
amplitude ratio, each trace's dominant frequency and the phase lag; the PNG overlays
the two traces like the paper's Fig. 2, with their difference below.

With ``--yaw`` both the swing and the yaw are read (``--field-a`` is the swing,
``--yaw-field`` the yaw; a slung-track CSV from ``--pose-file`` and a pose render's
truth CSV have both), ``b`` is aligned on ``a`` by the swing, and the report adds the
yaw's RMS and largest error (folded as ``b``'s yaw is known: its ``yaw_ambiguity``),
each trace's yaw/roll frequency ratio and the swing phase at its yaw extremes (0 deg:
the yaw turns at the swing's extremes, the paper's observation; 90: at the bottom);
the PNG overlays the swings, the yaws and the yaw error (``slung_sim.bag.yaw_compare``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slung_sim.bag.compare import (
    Comparison,
    Trace,
    compare_traces,
    trace_from_bag,
    trace_from_csv,
)
from slung_sim.bag.yaw_compare import YawComparison, compare_yaw, stated_ambiguity
from slung_sim.errors import SlungSimError
from slung_sim.output_files import check_outputs, replacing
from slung_sim.ros_common.cli import OneLineParser, run_cli


def plot_overlay(comparison: Comparison, path: Path, ylabel: str) -> None:
    """Write the overlay (top) and the difference ``b - a`` (bottom) as a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    time_s = comparison.time_s - comparison.time_s[0]
    figure, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9.0, 6.0),
                                         gridspec_kw={'height_ratios': [3, 1]})
    top.plot(time_s, comparison.a_value, label=f'a: {comparison.a_name}', linewidth=1.2)
    top.plot(time_s, comparison.b_value, '--',
             label=f'b: {comparison.b_name} (shifted by {comparison.lag_s * 1e3:.1f} ms)',
             linewidth=1.2)
    top.set_ylabel(ylabel)
    top.legend(loc='best', fontsize='small')
    top.set_title(
        f'clock offset of b {comparison.clock_offset_s * 1e3:+.2f} ms (removed), '
        f'RMS error {comparison.rms_error:.4g}, max {comparison.max_error:.4g}, '
        f'amplitude ratio {comparison.amplitude_ratio:.3f}\n'
        f'frequency a {comparison.frequency_a_rad_s:.3f} rad/s, '
        f'b {comparison.frequency_b_rad_s:.3f} rad/s, '
        f'phase lag {math.degrees(comparison.phase_lag_rad):.1f} deg', fontsize='medium')
    top.grid(True, alpha=0.3)
    bottom.plot(time_s, comparison.b_value - comparison.a_value, color='k', linewidth=0.8)
    bottom.set_ylabel('b - a')
    bottom.set_xlabel('time from the start of the common interval [s]')
    bottom.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_yaw_overlay(comparison: YawComparison, path: Path) -> None:
    """Write the swings (top), the yaws (middle) and the yaw error (bottom) as a PNG."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    swing = comparison.swing
    start = swing.time_s[0]
    figure, (top, middle, bottom) = plt.subplots(3, 1, sharex=True, figsize=(9.0, 7.5),
                                                 gridspec_kw={'height_ratios': [2, 2, 1]})
    top.plot(swing.time_s - start, np.degrees(swing.a_value), label=f'a: {swing.a_name}',
             linewidth=1.2)
    top.plot(swing.time_s - start, np.degrees(swing.b_value), '--',
             label=f'b: {swing.b_name} (clock offset {swing.clock_offset_s * 1e3:+.1f} ms '
                   'removed)', linewidth=1.2)
    top.set_ylabel('swing [deg]')
    top.legend(loc='best', fontsize='small')
    top.grid(True, alpha=0.3)
    a_sig, b_sig = comparison.a_signature, comparison.b_signature
    top.set_title(
        f'swing RMS error {math.degrees(swing.rms_error):.3g} deg; yaw RMS error '
        f'{math.degrees(comparison.yaw_rms_error_rad):.3g} deg, max '
        f'{math.degrees(comparison.yaw_max_error_rad):.3g} deg\n'
        f'yaw/roll frequency a {a_sig.frequency_ratio:.3f}, b {b_sig.frequency_ratio:.3f}; '
        f'swing phase at yaw extremes a {a_sig.extreme_phase_deg:.1f} deg, b '
        f'{b_sig.extreme_phase_deg:.1f} deg (0: at the swing extremes)', fontsize='medium')
    time_s = comparison.time_s - start
    ambiguity = ('', ' (modulo half a turn)', ' (|yaw|, sign unknown)')[comparison.yaw_ambiguity]
    middle.plot(time_s, np.degrees(comparison.a_yaw_rad), label=f'a{ambiguity}', linewidth=1.2)
    middle.plot(time_s, np.degrees(comparison.b_yaw_rad), '.', ms=2.5, label=f'b{ambiguity}')
    middle.set_ylabel('yaw [deg]')
    middle.legend(loc='best', fontsize='small')
    middle.grid(True, alpha=0.3)
    bottom.plot(time_s, np.degrees(comparison.yaw_error_rad), color='k', linewidth=0.8)
    bottom.set_ylabel('yaw b - a [deg]')
    bottom.set_xlabel('time from the start of the common interval [s]')
    bottom.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def load_yaw_ambiguity(path: str, topic: str, column: str, yaw_field: str) -> int:
    """The yaw ambiguity a bag's topic or a CSV states where it has a yaw (0,
    unambiguous, without the column)."""
    if is_csv(path):
        with open(path, newline='') as stream:
            reader = csv.DictReader(stream)
            if reader.fieldnames is None or column not in reader.fieldnames:
                return 0
            rows = [(float(row[column]), float(row.get(yaw_field, 'nan'))) for row in reader]
        codes, yaw = (np.array(values) for values in zip(*rows)) if rows \
            else (np.array([]), np.array([]))
        return stated_ambiguity(np.where(np.isfinite(yaw), codes, np.nan), path)
    from slung_sim.bag.reader import read_topic_arrays

    arrays = read_topic_arrays(path, topic)
    if column not in arrays:
        return 0
    codes = np.asarray(arrays[column], dtype=float)
    if yaw_field in arrays:
        codes = np.where(np.isfinite(np.asarray(arrays[yaw_field], dtype=float)), codes, np.nan)
    return stated_ambiguity(codes, f'{path} {topic}')


def print_summary(summary: dict[str, Any], png: Path, as_json: bool) -> None:
    """The report on stdout: JSON, or one ``key: value`` line each."""
    summary = {**summary, 'png': str(png)}
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    for key, value in summary.items():
        print(f'{key}: {value:.6g}' if isinstance(value, float) else f'{key}: {value}')


def default_output(bag_a: str, bag_b: str) -> Path:
    """The overlay's path without ``-o``: beside BAG_A, named after both inputs
    (``out/run1`` and ``out/vision_run`` give ``out/run1_vs_vision_run.png``)."""
    # Resolved first: ``.`` inside a bag folder is named after that folder.
    a, b = Path(bag_a).resolve(), Path(bag_b).resolve()
    name_a = a.stem if a.is_file() else a.name
    name_b = b.stem if b.is_file() else b.name
    stem = f'{name_a}_compare' if a == b else f'{name_a}_vs_{name_b}'
    return a.parent / f'{stem}.png'


def is_csv(path: str) -> bool:
    """Whether an input is a CSV file rather than a bag."""
    return path.lower().endswith('.csv') and Path(path).is_file()


def load_trace(path: str, topic: str, field: str, time_field: str,
               args: argparse.Namespace, csv_column: str | None = None) -> Trace:
    """One trace: a topic's field of a bag, or the angle column of a CSV (``csv_column``
    instead of ``--csv-value-column`` when given)."""
    if is_csv(path):
        return trace_from_csv(path, args.counts_per_revolution, args.encoder_sign,
                              args.zero_offset_counts, args.csv_time_column,
                              csv_column or args.csv_value_column, args.csv_time_unit,
                              args.csv_value_unit if csv_column is None else 'rad')
    return trace_from_bag(path, topic, field, time_field)


def main(argv: Sequence[str] | None = None) -> int:
    """Console script; returns the exit code (0 done, 2 error, one ``error:`` line)."""
    return run_cli(_main, argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(
        prog='slung-compare',
        description='Align two recorded traces by cross-correlation and compare them.')
    parser.add_argument('bag_a', metavar='A', help='bag or CSV of trace a (the reference)')
    parser.add_argument('bag_b', metavar='B', nargs='?',
                        help='bag or CSV of trace b (default: A, for two topics of one bag)')
    parser.add_argument('--topic-a', default='/slung/load_state', help='topic of a')
    parser.add_argument('--topic-b', help='topic of b (default: --topic-a)')
    parser.add_argument('--field-a', default='swing_angle_rad',
                        help='flattened field of a, e.g. swing_angle_rad, centre_position_m.y')
    parser.add_argument('--field-b', help='field of b (default: --field-a)')
    parser.add_argument('--time', choices=['stamp', 'log'], default='stamp',
                        help='time base: header stamps (the sources\' own time, default) '
                             'or the recorder\'s receive time')
    parser.add_argument('--step-s', type=float, help='common sample step [s] (default: '
                        'the finer median step of the two)')
    parser.add_argument('--max-lag-s', type=float,
                        help='largest lag searched [s]; keep it under half a period for '
                             'periodic traces')
    parser.add_argument('--output', '-o',
                        help='PNG overlay to write (default: <BAG_A>_vs_<BAG_B>.png, or '
                             '<BAG_A>_compare.png for one bag, beside BAG_A)')
    parser.add_argument('--force', action='store_true',
                        help='replace a PNG that exists (never an input)')
    parser.add_argument('--json', action='store_true', help='print the report as JSON')
    parser.add_argument('--yaw', action='store_true',
                        help='compare the yaw too, aligned by the swing: yaw RMS, yaw/roll '
                             'frequency ratio, swing phase at the yaw extremes')
    parser.add_argument('--yaw-field', default='yaw_angle_rad',
                        help='the yaw field (bag) or column (CSV) with --yaw')
    csv_group = parser.add_argument_group('CSV inputs (encoder logs, slung-track output)')
    csv_group.add_argument('--counts-per-revolution', type=float,
                           help='encoder counts per turn, for a CSV in counts')
    csv_group.add_argument('--encoder-sign', type=int, default=1, choices=(1, -1),
                           help='-1: counts increase toward -y')
    csv_group.add_argument('--zero-offset-counts', type=float, default=0.0,
                           help='counts at zero angle')
    csv_group.add_argument('--csv-time-column', default='auto',
                           help='time column (auto: time_s, time_us, time_ms, time_ns, time)')
    csv_group.add_argument('--csv-time-unit', default='auto',
                           choices=('auto', 's', 'ms', 'us', 'ns'),
                           help='unit of the time column (auto: from its name)')
    csv_group.add_argument('--csv-value-column', default='auto',
                           help='angle or counts column (auto: swing_angle_rad, angle_rad, '
                                'angle_deg, swing_angle_deg, counts)')
    csv_group.add_argument('--csv-value-unit', default='auto',
                           choices=('auto', 'rad', 'deg', 'counts'),
                           help='unit of the value column (auto: from its name)')
    args = parser.parse_args(argv)
    bag_b = args.bag_b or args.bag_a
    topic_b = args.topic_b or args.topic_a
    field_b = args.field_b or args.field_a
    if bag_b == args.bag_a and topic_b == args.topic_a and field_b == args.field_a:
        print('error: a and b are the same trace; give a second bag, --topic-b or --field-b',
              file=sys.stderr)
        return 2
    time_field = 'stamp_s' if args.time == 'stamp' else 'log_s'
    output = Path(args.output) if args.output else default_output(args.bag_a, bag_b)
    try:
        check_outputs([output], [args.bag_a, bag_b], force=args.force)
        # With --yaw a CSV's swing is its --field-a column (the yaw is another column).
        swing_column = args.csv_value_column == 'auto' and args.yaw
        a = load_trace(args.bag_a, args.topic_a, args.field_a, time_field, args,
                       csv_column=args.field_a if swing_column else None)
        b = load_trace(bag_b, topic_b, field_b, time_field, args,
                       csv_column=field_b if swing_column else None)
        if args.yaw:
            return _compare_yaw(args, a, b, bag_b, topic_b, time_field, output)
        comparison = compare_traces(a, b, step_s=args.step_s, max_lag_s=args.max_lag_s)
        with replacing(output) as partial:
            plot_overlay(comparison, partial, args.field_a)
    except SlungSimError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'error: output {str(output)!r}: {exc.strerror}', file=sys.stderr)
        return 2
    print_summary(comparison.summary(), output, args.json)
    return 0


def _compare_yaw(args: argparse.Namespace, a_swing: Trace, b_swing: Trace, bag_b: str,
                 topic_b: str, time_field: str, output: Path) -> int:
    """slung-compare --yaw (errors raise SlungSimError for the caller's one line)."""
    a_yaw = load_trace(args.bag_a, args.topic_a, args.yaw_field, time_field, args,
                       csv_column=args.yaw_field)
    b_yaw = load_trace(bag_b, topic_b, args.yaw_field, time_field, args,
                       csv_column=args.yaw_field)
    ambiguity = load_yaw_ambiguity(bag_b, topic_b, 'yaw_ambiguity', args.yaw_field)
    comparison = compare_yaw(a_swing, a_yaw, b_swing, b_yaw, ambiguity, step_s=args.step_s,
                             max_lag_s=args.max_lag_s)
    with replacing(output) as partial:
        plot_yaw_overlay(comparison, partial)
    print_summary(comparison.summary(), output, args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
