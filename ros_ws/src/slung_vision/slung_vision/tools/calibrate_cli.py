"""slung-calibrate: a camera file (intrinsics, distortion) from frames of a calibration board.

Examples::

    slung-calibrate frames/*.png -o camera.yaml --board checkerboard --squares 9x6 --square-m 0.025
    slung-calibrate calib.mkv -o camera.yaml --board charuco --squares 7x5 --square-m 0.04 \\
        --marker-m 0.03 --dictionary DICT_4X4_50 --every 5
    slung-calibrate --render-views out/calib_views --camera-truth truth.yaml --squares 9x6 \\
        --square-m 0.025

``--squares`` counts the board's squares across x down (a 9x6 checkerboard has 8x5
inner corners). Frames are images (.png, .jpg, ...) or videos (every ``--every``-th
frame). The camera file is ROS camera_info YAML (``--layout opencv``: OpenCV's
FileStorage YAML); beside it ``<stem>_views.png`` plots each view's reprojection
error (``--no-plot`` skips it). ``--render-views DIR`` instead draws the board under a
known camera (``--camera-truth``, default a 640x480 camera with k1 = -0.2) into DIR
(view_00.png ... and camera_truth.yaml) to try the tool without a board.

Exit status: 0 done; 2 bad input or a calibration refused (one ``error:`` line: too
few usable views, views nearly parallel, RMS error too large).
"""
from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from slung_sim.output_files import check_outputs, replacing
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_vision.camera.calibrate import (
    CalibrationLimits,
    CalibrationResult,
    calibrate_frames,
    iter_calibration_frames,
)
from slung_vision.camera.camera_file import (
    describe_intrinsics,
    read_camera_file,
    write_camera_file,
)
from slung_vision.camera.model import CameraIntrinsics
from slung_vision.camera.targets import (
    BoardKind,
    BoardSpec,
    render_board_view,
    varied_board_poses,
)
from slung_vision.errors import SlungVisionError

#: The camera drawn by ``--render-views`` without ``--camera-truth``.
DEMO_CAMERA = CameraIntrinsics(640, 480, 600.0, 600.0, 319.5, 239.5,
                               (-0.2, 0.05, 0.0, 0.0, 0.0))


def _squares(text: str) -> tuple[int, int]:
    match = re.fullmatch(r'\s*(\d+)\s*[xX]\s*(\d+)\s*', text)
    if match is None:
        raise argparse.ArgumentTypeError(f'{text!r} must be COLSxROWS squares, like 9x6')
    return int(match.group(1)), int(match.group(2))


def build_parser() -> OneLineParser:
    """The argument parser of slung-calibrate."""
    parser = OneLineParser(prog='slung-calibrate', description=__doc__.split('\n\n')[0])
    parser.add_argument('frames', nargs='*', help='images or videos of the board')
    parser.add_argument('-o', '--output', metavar='CAMERA.yaml', help='camera file to write')
    parser.add_argument('--board', choices=[k.value for k in BoardKind],
                        default=BoardKind.CHECKERBOARD.value, help='the target (checkerboard)')
    parser.add_argument('--squares', type=_squares, default=(9, 6), metavar='COLSxROWS',
                        help='squares across x down (9x6)')
    parser.add_argument('--square-m', type=float, default=0.025,
                        help='side of a square [m] (0.025)')
    parser.add_argument('--marker-m', type=float, default=0.0,
                        help='ChArUco: side of a marker [m] (0.75 of --square-m)')
    parser.add_argument('--dictionary', default='DICT_4X4_50',
                        help='ChArUco: ArUco dictionary (DICT_4X4_50)')
    parser.add_argument('--every', type=int, default=1, help='use every Nth video frame (1)')
    parser.add_argument('--layout', choices=('ros', 'opencv'), default='ros',
                        help='camera file layout (ros: camera_info; opencv: FileStorage)')
    parser.add_argument('--camera-name', default='camera', help='camera_name in the file')
    parser.add_argument('--min-views', type=int, default=CalibrationLimits().min_views,
                        help='fewest usable views (%(default)s)')
    parser.add_argument('--max-rms-px', type=float, default=CalibrationLimits().max_rms_px,
                        help='largest RMS reprojection error accepted [px] (%(default)s)')
    parser.add_argument('--render-views', metavar='DIR',
                        help='draw the board under a known camera into DIR instead')
    parser.add_argument('--camera-truth', metavar='YAML',
                        help='--render-views: the camera to draw with (a 640x480 k1=-0.2 one)')
    parser.add_argument('--views', type=int, default=15, help='--render-views: views (15)')
    parser.add_argument('--seed', type=int, default=0, help='--render-views: pose seed (0)')
    parser.add_argument('--force', action='store_true', help='replace outputs that exist')
    parser.add_argument('--quiet', action='store_true', help='no summary on stdout')
    parser.add_argument('--no-plot', dest='plot', action='store_false',
                        help='do not write <stem>_views.png beside the camera file')
    return parser


def board_from_arguments(arguments: argparse.Namespace) -> BoardSpec:
    """The board the options describe."""
    kind = BoardKind(arguments.board)
    marker_m = arguments.marker_m
    if kind is BoardKind.CHARUCO and marker_m == 0.0:
        marker_m = 0.75 * arguments.square_m
    return BoardSpec(kind, arguments.squares[0], arguments.squares[1], arguments.square_m,
                     marker_m, arguments.dictionary).check()


def views_plot_path_for(camera_path: str | Path) -> Path:
    """The plot beside a camera file: ``<stem>_views.png``."""
    path = Path(camera_path)
    return path.with_name(f'{path.stem}_views.png')


def plot_views(path: str | Path, result: CalibrationResult, title: str) -> Path:
    """Bars of each view's RMS reprojection error [px], with the overall RMS."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(max(6.0, 0.35 * len(result.views_used) + 2.0), 4.0))
    labels = [Path(label).name for label in result.views_used]
    axes.bar(range(len(labels)), result.per_view_errors_px, color='tab:blue')
    axes.axhline(result.rms_reprojection_error_px, color='tab:red', lw=1.0,
                 label=f'overall RMS {result.rms_reprojection_error_px:.3f} px')
    axes.set_xticks(range(len(labels)))
    axes.set_xticklabels(labels, rotation=70, fontsize=7)
    axes.set_ylabel('RMS reprojection error [px]')
    axes.legend(loc='upper right', fontsize=8)
    axes.grid(alpha=0.3, axis='y')
    axes.set_title(title, fontsize=8)
    figure.tight_layout()
    out = Path(path)
    figure.savefig(out, dpi=100)
    plt.close(figure)
    return out


def _render(arguments: argparse.Namespace, spec: BoardSpec) -> int:
    folder = Path(arguments.render_views)
    if arguments.frames or arguments.output:
        raise SlungVisionError('--render-views takes no frames and no -o; run slung-calibrate '
                               'on the views it writes afterwards')
    truth = read_camera_file(arguments.camera_truth) if arguments.camera_truth \
        else DEMO_CAMERA
    poses = varied_board_poses(spec, truth, arguments.views, arguments.seed)
    views = [folder / f'view_{k:02d}.png' for k in range(len(poses))]
    truth_path = folder / 'camera_truth.yaml'
    inputs = [Path(arguments.camera_truth)] if arguments.camera_truth else []
    check_outputs([*views, truth_path], inputs, force=arguments.force)
    import cv2

    for path, pose in zip(views, poses):
        with replacing(path) as partial:
            if not cv2.imwrite(str(partial), render_board_view(spec, truth, pose)):
                raise SlungVisionError(f'cannot write {str(path)!r}')
    with replacing(truth_path) as partial:
        write_camera_file(partial, truth, 'ros', 'camera_truth')
    if not arguments.quiet:
        print(f'{folder}: {len(views)} views of a {spec.kind.value} '
              f'{spec.squares_x}x{spec.squares_y} x {spec.square_m:g} m; camera '
              f'{describe_intrinsics(truth)} (written to {truth_path})')
    return 0


def _main(argv: Sequence[str] | None) -> int:
    arguments = build_parser().parse_args(argv)
    spec = board_from_arguments(arguments)
    if arguments.render_views:
        return _render(arguments, spec)
    if not arguments.frames:
        raise SlungVisionError('give the frames (images or videos) of the board, or '
                               '--render-views DIR')
    if not arguments.output:
        raise SlungVisionError('give -o CAMERA.yaml, the camera file to write')
    output = Path(arguments.output)
    outputs = [output] + ([views_plot_path_for(output)] if arguments.plot else [])
    check_outputs(outputs, arguments.frames, force=arguments.force)
    limits = CalibrationLimits(min_views=arguments.min_views, max_rms_px=arguments.max_rms_px)
    result = calibrate_frames(iter_calibration_frames(arguments.frames, arguments.every),
                              spec, limits)
    with replacing(output) as partial:
        write_camera_file(partial, result.intrinsics, arguments.layout, arguments.camera_name)
    if arguments.plot:
        with replacing(views_plot_path_for(output)) as partial:
            described = describe_intrinsics(result.intrinsics).replace(' px, ', ' px\n')
            plot_views(partial, result, f'{output.name}: {described}')
    if not arguments.quiet:
        total = len(result.views_used) + len(result.frames_rejected)
        print(f'{output}: RMS reprojection error {result.rms_reprojection_error_px:.3f} px, '
              f'{len(result.views_used)} of {total} views used, board normals spread '
              f'{result.normal_spread_deg:.1f} deg')
        print(f'  {describe_intrinsics(result.intrinsics)}')
        for rejected in result.frames_rejected:
            print(f'  rejected {rejected.label}: {rejected.reason}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-calibrate``."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
