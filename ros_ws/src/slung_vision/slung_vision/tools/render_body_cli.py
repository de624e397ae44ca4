"""slung-render's 3-D body mode: the box as a solid under a pinhole camera with distortion.

Examples::

    slung-render axial.mkv --camera-view axial --yaw free --duration-s 10
    slung-render side.avi --camera-view side --pose-trace poses.csv --noise-std 3 \\
        --motion-blur 0.5 --camera-file camera.yaml --markers markers.yaml

``add_body_arguments(parser)`` adds the options below to slung-render's parser (the
options slung-render already has -- --width, --height, --fps, --duration-s,
--noise-std, --motion-blur, --flicker, --flicker-hz, --seed, --quality, --force,
--background-grey, --box-*-m, --centre-distance-m -- are shared, and added here only
if missing); ``run_body(args)`` renders when ``--camera-view`` is given. Writes the
video, ``<video>_truth.csv``, ``<video>_camera_truth.yaml`` (the true intrinsics) and
``<video>_pose.yaml`` (the pose configuration that tracks it, expecting the calibrated
camera in ``<video>_camera.yaml``: ``slung_vision.render.body_video``).
"""
from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from slung_sim.output_files import check_outputs, replacing
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_vision.camera.camera_file import read_camera_file
from slung_vision.camera.model import CameraIntrinsics, TunnelView, view_pose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.layout import MarkerLayout, read_layout
from slung_vision.render.body import (
    CONEX_CENTRE_DISTANCE_M,
    CONEX_HEIGHT_M,
    CONEX_LENGTH_M,
    CONEX_WIDTH_M,
    BodyScene,
)
from slung_vision.render.body_video import (
    BodyVideoFiles,
    body_truth_path_for,
    camera_truth_path_for,
    pose_file_path_for,
    render_body_video,
)
from slung_vision.render.effects3d import BodyEffects
from slung_vision.render.pose_trace import PoseTrace, free_yaw_trace, read_pose_trace

#: The CONEX marker layout file's name in the package's config folder.
#: The CONEX's marker layout, under the package's config/ (not a parameter file).
DEFAULT_MARKERS_FILE = 'markers/conex.yaml'


def default_markers_path() -> Path:
    """The package's ``config/markers/conex.yaml`` (installed share, else the source)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        shared = Path(get_package_share_directory('slung_vision')) / 'config' / \
            DEFAULT_MARKERS_FILE
        if shared.is_file():
            return shared
    except (ImportError, LookupError, ValueError):
        pass
    return Path(__file__).resolve().parents[2] / 'config' / DEFAULT_MARKERS_FILE


def _add_if_missing(parser: argparse.ArgumentParser, flag: str, **options: Any) -> None:
    if flag not in parser._option_string_actions:
        parser.add_argument(flag, **options)


def add_body_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the 3-D body options (and the shared ones the parser lacks) to ``parser``."""
    body = parser.add_argument_group('3-D body render (with --camera-view)')
    body.add_argument('--camera-view', choices=[v.value for v in TunnelView],
                      help='render the box in 3-D seen from this tunnel view')
    body.add_argument('--camera-file', metavar='YAML',
                      help='camera intrinsics (OpenCV or ROS YAML; default: an ideal '
                      'camera of --camera-fov-deg at --width x --height)')
    body.add_argument('--camera-fov-deg', type=float, default=60.0,
                      help='horizontal field of view of the default camera [deg]')
    body.add_argument('--camera-distance-m', type=float, default=1.0,
                      help="camera to the box's rest centre [m]")
    body.add_argument('--markers', metavar='YAML',
                      help='marker layout (default: the CONEX layout, config/'
                      f'{DEFAULT_MARKERS_FILE}; "none" for a plain box)')
    body.add_argument('--pose-trace', metavar='CSV',
                      help='CSV with time_s, swing_angle_rad, pitch_angle_rad, yaw_angle_rad')
    body.add_argument('--yaw', choices=('free',),
                      help='free: a free-yaw run of the model (conex_42in)')
    body.add_argument('--initial-yaw-deg', type=float, default=25.0,
                      help='--yaw free: initial yaw [deg]')
    body.add_argument('--initial-swing-deg', type=float, default=8.0,
                      help='--yaw free: initial swing [deg]')
    body.add_argument('--pitch-deg', type=float, default=0.0,
                      help='--yaw free: steady trailing (pitch) angle [deg]')
    body.add_argument('--sling-yaw-stiffness', type=float, default=0.5,
                      help='--yaw free: sling yaw spring [N m/rad]')
    body.add_argument('--camera-shake-deg', type=float, default=0.0,
                      help='camera shake: typical small rotation [deg]')
    body.add_argument('--supersample', type=int, default=2,
                      help='rays per pixel along each axis (anti-aliasing)')
    body.add_argument('--blur-subframes', type=int, default=5,
                      help='renders averaged over the exposure for --motion-blur')
    body.add_argument('--sling-width-m', type=float, default=0.004,
                      help='sling diameter [m]; 0 for none')
    _add_if_missing(parser, '--force', action='store_true',
                    help='replace outputs that exist (never the inputs)')
    _add_if_missing(parser, '--width', type=int, default=640, help='frame width [px]')
    _add_if_missing(parser, '--height', type=int, default=480, help='frame height [px]')
    _add_if_missing(parser, '--fps', type=float, default=30.0, help='frame rate [1/s]')
    _add_if_missing(parser, '--duration-s', type=float, help='length to render [s]')
    _add_if_missing(parser, '--quality', type=int, default=95, help='MJPG quality 1..100')
    _add_if_missing(parser, '--noise-std', type=float, default=0.0,
                    help='sensor noise [grey levels]')
    _add_if_missing(parser, '--motion-blur', type=float, default=0.0, metavar='EXPOSURE',
                    help='shutter-open fraction of the frame interval, 0..1')
    _add_if_missing(parser, '--flicker', type=float, default=0.0, metavar='AMPLITUDE',
                    help='relative lighting flicker, 0..0.5')
    _add_if_missing(parser, '--flicker-hz', type=float, default=100.0,
                    help='flicker frequency [Hz]; 0 for a random gain each frame')
    _add_if_missing(parser, '--seed', type=int, default=0, help='seed of noise and flicker')
    _add_if_missing(parser, '--background-grey', type=float, default=70.0,
                    help='grey level of the empty view, 0..255')
    for flag in ('--box-length-m', '--box-width-m', '--box-height-m', '--centre-distance-m'):
        _add_if_missing(parser, flag, type=float, help=f'{flag[2:]} (default: the CONEX)')


def _layout(args: argparse.Namespace) -> tuple[MarkerLayout | None, list[Path]]:
    if args.markers is not None and str(args.markers).lower() == 'none':
        return None, []
    path = Path(args.markers) if args.markers is not None else default_markers_path()
    return read_layout(path), [path]


def _trace(args: argparse.Namespace) -> tuple[PoseTrace, list[Path]]:
    if (args.pose_trace is None) == (args.yaw is None):
        raise SlungVisionError('the 3-D render needs exactly one of --pose-trace CSV, '
                               '--yaw free')
    duration = args.duration_s
    if duration is not None and not (math.isfinite(duration) and duration > 0.0):
        raise SlungVisionError(f'--duration-s={duration!r} must be > 0')
    if args.yaw == 'free':
        return free_yaw_trace(duration if duration is not None else 10.0, max(args.fps, 200.0),
                              args.initial_swing_deg, args.initial_yaw_deg, args.pitch_deg,
                              args.sling_yaw_stiffness), []
    trace = read_pose_trace(args.pose_trace)
    if duration is not None:
        keep = trace.time_s <= trace.time_s[0] + duration + 1e-12
        if int(keep.sum()) < 2:
            raise SlungVisionError(f'--duration-s={duration!r} keeps fewer than 2 samples')
        trace = PoseTrace(*(column[keep] for column in trace))
    return trace, [Path(args.pose_trace)]


def body_scene_from_args(args: argparse.Namespace, layout: MarkerLayout | None) -> BodyScene:
    """The scene the options describe."""
    if args.camera_file is not None:
        intrinsics = read_camera_file(args.camera_file)
    else:
        intrinsics = CameraIntrinsics.ideal(args.width, args.height, args.camera_fov_deg)
    length = args.box_length_m or (layout.box_length_m if layout else CONEX_LENGTH_M)
    width = args.box_width_m or (layout.box_width_m if layout else CONEX_WIDTH_M)
    height = args.box_height_m or (layout.box_height_m if layout else CONEX_HEIGHT_M)
    centre = args.centre_distance_m or CONEX_CENTRE_DISTANCE_M
    camera = view_pose(TunnelView(args.camera_view), args.camera_distance_m,
                       (0.0, 0.0, -centre))
    return BodyScene(intrinsics, camera, length, width, height, centre, layout,
                     background_grey=round(args.background_grey),
                     sling_width_m=args.sling_width_m, supersample=args.supersample)


def run_body(args: argparse.Namespace) -> int:
    """Render the 3-D body video the options describe; 0 on success."""
    if args.camera_view is None:
        raise SlungVisionError('the 3-D render needs --camera-view')
    layout, inputs = _layout(args)
    trace, trace_inputs = _trace(args)
    inputs += trace_inputs
    if args.camera_file is not None:
        inputs.append(Path(args.camera_file))
    scene = body_scene_from_args(args, layout)
    effects = BodyEffects(exposure_fraction=args.motion_blur,
                          blur_subframes=args.blur_subframes, noise_std=args.noise_std,
                          flicker_amplitude=args.flicker, flicker_hz=args.flicker_hz,
                          shake_deg=args.camera_shake_deg, seed=args.seed)
    video = Path(args.video)
    outputs = [video, body_truth_path_for(video), camera_truth_path_for(video),
               pose_file_path_for(video)]
    check_outputs(outputs, inputs, force=args.force)
    layout_path = inputs[0] if layout is not None else None
    with ExitStack() as stack:
        partial = [stack.enter_context(replacing(path)) for path in outputs]
        render_body_video(partial[0], trace, scene, effects, args.fps, args.quality,
                          side_files=BodyVideoFiles(video, *partial[1:]),
                          layout_path=layout_path)
    intr = scene.intrinsics
    print(f'{video}: {intr.width_px}x{intr.height_px} px at {args.fps:g} fps, '
          f'{args.camera_view} camera at {args.camera_distance_m:g} m, '
          f'{len(layout.markers) if layout else 0} markers; truth {outputs[1]}, true camera '
          f'{outputs[2]}, pose file {outputs[3]} (its camera_file, '
          f'{video.stem}_camera.yaml, is yours to calibrate: slung-calibrate)')
    return 0


def build_body_parser() -> OneLineParser:
    """A stand-alone parser with the video and the body options (for tests and use
    before slung-render has them)."""
    parser = OneLineParser(prog='slung-render', description=__doc__.split('\n\n')[0])
    parser.add_argument('video', help='output video: .mkv (FFV1), .avi (MJPG), .mp4 (mp4v)')
    add_body_arguments(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the 3-D body render stand-alone (``python -m ...render_body_cli``)."""
    return run_cli(lambda a: run_body(build_body_parser().parse_args(a)), argv)


if __name__ == '__main__':
    sys.exit(main())
