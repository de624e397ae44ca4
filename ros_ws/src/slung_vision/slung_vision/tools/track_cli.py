"""slung-track: swing angles from a recorded video to CSV, the vision node's analysis offline.

Example::

    slung-track run.mkv --pivot-u-px 160 --pivot-v-px 16 -o run_tracked.csv
    slung-track run.mkv --params config/vision_axial.yaml --calibrate-pivot

The options are the vision node's parameters (``--threshold-method`` is
``threshold_method``); ``--params`` reads the node's YAML file, options override it.
The CSV has one row per frame: frame_index, time_s, swing_angle_rad,
trailing_angle_rad, centroid_u_px, centroid_v_px, confidence, area_px (NaN when lost),
occluded (0/1: lost while the fitted swing predicts the load in view) and
predicted_angle_rad (that prediction, never a measurement; NaN unless occluded). With
the camera's motion followed, the centroids are in the first frame's coordinates.
Beside it: ``<stem>_quality.json`` (the quality report: frames tracked and lost,
confidence percentiles, pivot residual, the detector and why, the camera's
motion, flags), ``<stem>_camera.csv`` (the camera's motion against the first frame,
per frame, when it is followed: ``--no-stabilise`` turns that off) and ``<stem>.png``
(angle, confidence and lost frames against time; ``--no-plot`` skips it).

Exit status: 0 done; 2 bad input (one ``error:`` line); 3 refused to guess (``auto``
found nothing that moves like a pendulum, or the pivot calibration's centroids do
not fix the pivot: one ``refused:`` line saying why and what to give instead); 4 with
``--strict`` when the quality report raised a flag that puts the angles in doubt
(lost frames, static lock, constant angle, truncation, camera motion not estimated);
the CSV and the report are written first.

With ``--pose-file POSE.yaml`` (a pose configuration: docs/vision.md, "The pose") the
load's pose is measured too: the CSV gains yaw_angle_rad, pitch_angle_rad,
yaw_ambiguity (LoadState's YAW_* codes), pose_status (TrackedAngle's POSE_* codes),
reprojection_error_px and markers_used; the quality report gains the pose's (frames
posed, why the others are not, reprojection error percentiles, the filter's delay);
the plot shows the yaw and pitch. ``--strict`` then also fails a run with more than 2 %
of its frames without a pose.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from slung_sim.output_files import check_outputs, replacing
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_vision.errors import EXIT_FLAGGED, EXIT_REFUSED, RefusedToGuess
from slung_vision.params import add_arguments, values_from_arguments
from slung_vision.plots import plot_path_for, plot_pose_track, plot_track
from slung_vision.pose.session import (
    PoseTrackingSession,
    write_pose_csv,
    write_pose_report_json,
)
from slung_vision.session import (
    TrackingSession,
    camera_path_for,
    quality_path_for,
    write_measurements_csv,
    write_motion_csv,
    write_quality_json,
)


def build_parser() -> OneLineParser:
    """The argument parser of slung-track."""
    parser = OneLineParser(prog='slung-track', description=__doc__.split('\n\n')[0])
    parser.add_argument('video', help='recorded video (any container FFmpeg decodes)')
    parser.add_argument('-o', '--output', metavar='OUT.csv',
                        help='output CSV (default: <video>_tracked.csv beside the video)')
    parser.add_argument('--force', action='store_true',
                        help='replace outputs that exist (never the video itself)')
    parser.add_argument('--quiet', action='store_true', help='no summary on stdout')
    parser.add_argument('--no-plot', dest='plot', action='store_false',
                        help='do not write the <stem>.png plot beside the CSV')
    parser.add_argument('--strict', action='store_true',
                        help=f'exit with status {EXIT_FLAGGED} when the quality report raises '
                             'a flag that puts the angles in doubt (after writing everything)')
    add_arguments(parser, ('track',))
    return parser


def _main(argv: Sequence[str] | None) -> int:
    arguments = build_parser().parse_args(argv)
    values = values_from_arguments(arguments, ('track',))
    video = Path(arguments.video)
    output = Path(arguments.output) if arguments.output \
        else video.with_name(video.stem + '_tracked.csv')
    outputs = [output, quality_path_for(output), camera_path_for(output)]
    if arguments.plot:
        outputs.append(plot_path_for(output))
    if values.get('annotate_path'):
        outputs.append(Path(str(values['annotate_path'])))
    # Before the (long) tracking: nothing of the video or earlier results is replaced.
    check_outputs(outputs, [video], force=arguments.force)
    started = time.perf_counter()
    if values.get('pose_file'):
        return _track_pose(arguments, values, video, output, started)
    try:
        session = TrackingSession(video, values)
    except RefusedToGuess as refusal:
        print(f'refused: {refusal}', file=sys.stderr)
        return EXIT_REFUSED
    measurements = session.run()
    with replacing(output) as partial:
        write_measurements_csv(partial, measurements)
    report = session.report()
    with replacing(quality_path_for(output)) as partial:
        write_quality_json(partial, report, video)
    if session.motion_records:
        with replacing(camera_path_for(output)) as partial:
            write_motion_csv(partial, session.motion_records)
    if arguments.plot:
        with replacing(plot_path_for(output)) as partial:
            plot_track(partial, measurements, session.config.camera_view, report,
                       f'{video.name}: {session.detector_name}')
    elapsed = time.perf_counter() - started
    if not arguments.quiet:
        lost = sum(1 for m in measurements if m.lost)
        pivot = session.config
        fit = session.pivot_fit
        pivot_text = f'pivot ({pivot.pivot_u_px:.2f}, {pivot.pivot_v_px:.2f}) px' + (
            f' calibrated, radius {fit.radius_px:.2f} px, residual {fit.residual_rms_px:.3f} px'
            if fit is not None else '')
        rate = len(measurements) / elapsed if elapsed > 0 else math.inf
        print(f'{output}: {len(measurements)} frames, {lost} lost, {pivot_text}, '
              f'{rate:.0f} frames/s')
        for line in report.lines():
            print(f'  {line}')
    if arguments.strict and report.doubts:
        print(f'error: --strict: the quality report raised {", ".join(report.doubts)} '
              f'(see {quality_path_for(output)})', file=sys.stderr)
        return EXIT_FLAGGED
    return 0


#: The most frames without a pose that ``--strict`` lets pass [-].
STRICT_POSE_LOST_FRACTION = 0.02


def _track_pose(arguments: argparse.Namespace, values: dict[str, Any], video: Path,
                output: Path, started: float) -> int:
    """slung-track with a pose configuration."""
    try:
        session = PoseTrackingSession(video, values)
    except RefusedToGuess as refusal:
        print(f'refused: {refusal}', file=sys.stderr)
        return EXIT_REFUSED
    frames = session.run()
    report = session.report()
    with replacing(output) as partial:
        write_pose_csv(partial, frames)
    with replacing(quality_path_for(output)) as partial:
        write_pose_report_json(partial, report, video)
    swing = session.swing_session
    if swing is not None and swing.motion_records:
        with replacing(camera_path_for(output)) as partial:
            write_motion_csv(partial, swing.motion_records)
    if arguments.plot:
        with replacing(plot_path_for(output)) as partial:
            plot_pose_track(partial, frames, report, f'{video.name}: {session.detector_name}')
    elapsed = time.perf_counter() - started
    if not arguments.quiet:
        rate = len(frames) / elapsed if elapsed > 0 else math.inf
        print(f'{output}: {len(frames)} frames, {rate:.0f} frames/s')
        for line in report.lines() + (report.swing.lines() if report.swing else []):
            print(f'  {line}')
    doubts = list(report.swing.doubts) if report.swing is not None else []
    if report.frames and report.lost_fraction > STRICT_POSE_LOST_FRACTION:
        doubts.append(f'{100.0 * report.lost_fraction:.1f} % of frames without a pose')
    if arguments.strict and doubts:
        print(f'error: --strict: the quality report raised {", ".join(doubts)} '
              f'(see {quality_path_for(output)})', file=sys.stderr)
        return EXIT_FLAGGED
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-track``."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
