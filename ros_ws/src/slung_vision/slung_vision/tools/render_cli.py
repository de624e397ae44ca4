"""slung-render: a video of the box swinging on its sling, with the ground truth beside it.

Examples::

    slung-render case4.mkv --case 4 --duration-s 20
    slung-render run.avi --trace sim.csv --width 1280 --height 720 --noise-std 4 --motion-blur 0.5
    slung-render side.mkv --view side --trailing-angle-deg 12 --duration-s 5
    slung-render yaw.mkv --camera-view axial --yaw free --duration-s 10   # the 3-D box

With ``--camera-view`` (axial, side, top, bottom) the box is drawn as a 3-D body under
a pinhole camera with distortion, markers on its faces, driven by a free-yaw run of
the model or a pose trace (``slung_vision.tools.render_body_cli``); without it, the 2-D
looks below.

The trace is a CSV (columns time_s, swing_angle_rad) or a simulated case from
slung_sim.physics. The camera looks along the tunnel axis (upstream, so tunnel +y is
image-right) unless ``--camera-looks downstream`` or ``--view side`` (across the
stream, downstream to the right, showing the trailing angle). The truth CSV
``<video>_truth.csv`` has frame_index, time_s, swing_angle_rad, centroid_u_px,
centroid_v_px, in_view and distractor_near per frame. Codecs: .mkv FFV1 (lossless),
.avi MJPG (``--quality``), .mp4 mp4v.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from slung_sim.output_files import check_outputs, replacing
from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import (
    RenderEffects,
    render_video,
    scene_geometry_for,
    truth_path_for,
)
from slung_vision.render.trace import read_trace_csv
from slung_vision.tools.render_body_cli import add_body_arguments, run_body

if TYPE_CHECKING:
    from slung_sim.physics.presets import ExperimentConfig

#: Box and sling of the renderer when neither a case nor sizes are given: the
#: 1/11-scale CONEX (0.1663 m wide, 0.1663 m high) on its 0.3893 m sling.
DEFAULT_BOX_WIDTH_M = 0.16626
DEFAULT_BOX_HEIGHT_M = 0.16626
DEFAULT_BOX_LENGTH_M = 0.22168
DEFAULT_CENTRE_DISTANCE_M = 0.47238


def build_parser() -> OneLineParser:
    """The argument parser of slung-render."""
    parser = OneLineParser(prog='slung-render', description=__doc__.split('\n\n')[0])
    parser.add_argument('video', help='output video: .mkv (FFV1), .avi (MJPG), .mp4 or .mov (mp4v)')
    parser.add_argument('--force', action='store_true',
                        help='replace a video or truth that exists (never the trace)')
    source = parser.add_argument_group('trace (one of)')
    source.add_argument('--trace', metavar='CSV', help='CSV with columns time_s, swing_angle_rad')
    source.add_argument('--case', type=int, metavar='N',
                        help='simulate case N of slung_sim.physics')
    source.add_argument('--trailing-angle-deg', type=float, metavar='PHI',
                        help='side view: a steady trailing angle [deg]')
    parser.add_argument('--preset', help='slung_sim preset name or parameter file for --case '
                        '(default: slung_sim\'s defaults, the 1/11 CONEX in the 42-inch tunnel)')
    parser.add_argument('--duration-s', type=float,
                        help='length to render (default: the whole trace; '
                        '5 s for --trailing-angle-deg) [s]')
    camera = parser.add_argument_group('camera')
    camera.add_argument('--width', type=int, default=640, help='frame width [px]')
    camera.add_argument('--height', type=int, default=480, help='frame height [px]')
    camera.add_argument('--fps', type=float, default=30.0, help='frame rate [1/s]')
    camera.add_argument('--view', choices=('axial', 'side'), default='axial',
                        help='along the tunnel axis (swing) or across it (trailing angle)')
    camera.add_argument('--camera-looks', choices=('upstream', 'downstream'), default='upstream',
                        help='axial view: upstream puts tunnel +y on the image right')
    camera.add_argument('--pivot-u-px', type=float,
                        help='pivot column (default: frame centre) [px]')
    camera.add_argument('--pivot-v-px', type=float,
                        help='pivot row (default: 8%% of the height) [px]')
    camera.add_argument('--pixels-per-metre', type=float,
                        help='image scale (default: the whole swing fits the frame) [px/m]')
    camera.add_argument('--leave-frame-deg', type=float, metavar='A',
                        help='scale so that the box is cut by the frame edge for |theta| > A [deg]')
    camera.add_argument('--quality', type=int, default=95, help='MJPG quality 1..100')
    load = parser.add_argument_group('load (default: the case\'s, else the 1/11 CONEX)')
    load.add_argument('--centre-distance-m', type=float, help='pivot to box centre [m]')
    load.add_argument('--box-width-m', type=float, help='box width across the stream [m]')
    load.add_argument('--box-height-m', type=float, help='box height [m]')
    load.add_argument('--box-length-m', type=float,
                      help='box length along the stream (side view) [m]')
    load.add_argument('--sling-width-px', type=float, default=1.5, help='drawn sling width [px]')
    effects = parser.add_argument_group('effects (off by default)')
    effects.add_argument('--noise-std', type=float, default=0.0, help='sensor noise [grey levels]')
    effects.add_argument('--motion-blur', type=float, default=0.0, metavar='EXPOSURE',
                         help='shutter-open fraction of the frame interval, 0..1')
    effects.add_argument('--flicker', type=float, default=0.0, metavar='AMPLITUDE',
                         help='relative lighting flicker, 0..0.5')
    effects.add_argument('--flicker-hz', type=float, default=100.0, help='flicker frequency [Hz]')
    effects.add_argument('--clutter', type=int, default=0, metavar='N',
                         help='static background shapes')
    effects.add_argument('--distractor', action='store_true', help='a dark blob crosses the view')
    effects.add_argument('--distractor-start-s', type=float, default=1.0, help='when it enters [s]')
    effects.add_argument('--distractor-duration-s', type=float, default=1.5,
                         help='how long it takes to cross [s]')
    effects.add_argument('--distractor-size-px', type=float, default=0.0,
                         help='its diameter (default: the box width) [px]')
    effects.add_argument('--distractor-row', type=float, default=math.nan, metavar='FRACTION',
                         help='cross level at this row, 0 top .. 1 bottom (default: at the '
                         'hanging box, on a slope)')
    effects.add_argument('--texture', type=float, default=0.0, metavar='STD',
                         help='fine static background texture [grey levels]')
    effects.add_argument('--light-gradient', type=float, default=0.0, metavar='FRACTION',
                         help='uneven lighting: brightness change across the frame, 0..0.9')
    effects.add_argument('--blur-px', type=float, default=0.0, metavar='SIGMA',
                         help='defocus blur, Gaussian standard deviation [px]')
    effects.add_argument('--clutter-dark', action='store_true',
                         help='clutter may be darker than the load')
    effects.add_argument('--background-grey', type=float, default=200.0,
                         help='grey level of the empty view, 0..255')
    effects.add_argument('--load-bgr', type=_bgr, default=(40.0, 40.0, 40.0), metavar='B,G,R',
                         help='colour of the box, e.g. 30,120,230 for orange')
    looks = parser.add_argument_group('real-footage looks (off by default)')
    looks.add_argument('--shake-px', type=float, default=0.0, metavar='PX',
                       help='hand-held shake: random walk of the camera reaching this far [px]')
    looks.add_argument('--shake-rotation-deg', type=float, default=0.0, metavar='DEG',
                       help='largest roll of the shaking camera [deg]')
    looks.add_argument('--second-pendulum-px', type=float, default=0.0, metavar='DU',
                       help='a second pendulum this far right of the first (negative: left) [px]')
    looks.add_argument('--decoys', type=int, default=0, metavar='N',
                       help="static shapes in the load's colour, off its arc")
    looks.add_argument('--occluders', type=int, default=0, metavar='N',
                       help='people-sized shapes walking across in front of the load')
    looks.add_argument('--occluder-start-s', type=float, default=0.5,
                       help='when the first person enters [s]')
    looks.add_argument('--occluder-duration-s', type=float, default=1.5,
                       help='how long each person takes to cross [s]')
    looks.add_argument('--shadow', type=float, default=0.0, metavar='FRACTION',
                       help='darken the half of the frame right of the pivot by this, 0..0.8')
    looks.add_argument('--see-through-top', type=float, default=0.0, metavar='FRACTION',
                       help="transparency of the box's top half, 0..0.9")
    effects.add_argument('--seed', type=int, default=0, help='seed of noise, clutter and flicker')
    add_body_arguments(parser)
    return parser


def _bgr(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(part) for part in text.split(','))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f'{text!r} is not three numbers B,G,R')
    return values


def simulated_trace(case: int, preset: str | None, duration_s: float | None
                    ) -> tuple[np.ndarray, np.ndarray, ExperimentConfig]:
    """Simulate case ``case`` (1 to 4) of the paper on a slung_sim preset.

    Parameters
    ----------
    case : int
        The case, as ``slung_sim.physics.cases.case_config`` takes it.
    preset : str or None
        A preset name or parameter-file path; None for slung_sim's defaults (the 1/11
        CONEX in the 42-inch tunnel).
    duration_s : float or None
        Overrides the preset's run length [s].

    Returns
    -------
    tuple
        (time_s, swing_angle_rad, config): the trace, shape (n,) each, and the case's
        ExperimentConfig (for the box and sling geometry).
    """
    try:
        from slung_sim.physics import cases
        from slung_sim.physics.pendulum import integrate
    except ImportError as error:
        raise SlungVisionError(f'--case needs the slung_sim package ({error})') from None
    config = cases.case_on_preset(case, preset, duration_s)
    trajectory = integrate.simulate(config)
    if not trajectory.ok:
        print(f'note: case {case} stopped early at {trajectory.end_time_s:.3f} s '
              f'({trajectory.message}); rendering up to there', file=sys.stderr)
    return trajectory.time_s, trajectory.swing_angle_rad, config


def _main(argv: Sequence[str] | None) -> int:
    arguments = build_parser().parse_args(argv)
    if arguments.camera_view is not None:
        return run_body(arguments)
    sources = [arguments.trace is not None, arguments.case is not None,
               arguments.trailing_angle_deg is not None]
    if sum(sources) != 1:
        raise SlungVisionError('give exactly one of --trace, --case, --trailing-angle-deg')
    if arguments.view == 'axial' and arguments.trailing_angle_deg is not None:
        raise SlungVisionError('--trailing-angle-deg needs --view side')
    video = Path(arguments.video)
    inputs = [Path(arguments.trace)] if arguments.trace is not None else []
    if arguments.preset is not None and Path(arguments.preset).is_file():
        inputs.append(Path(arguments.preset))
    check_outputs([video, truth_path_for(video)], inputs, force=arguments.force)
    box_width = arguments.box_width_m
    box_height = arguments.box_height_m
    box_length = arguments.box_length_m
    centre_distance = arguments.centre_distance_m
    if arguments.case is not None:
        time_s, angle_rad, config = simulated_trace(arguments.case, arguments.preset,
                                                    arguments.duration_s)
        box_width = box_width or config.box_width_m
        box_height = box_height or config.box_height_m
        box_length = box_length or config.box_length_m
        centre_distance = centre_distance or config.centre_distance_m
    elif arguments.trace is not None:
        time_s, angle_rad = read_trace_csv(arguments.trace)
        if arguments.duration_s is not None:
            keep = time_s <= time_s[0] + arguments.duration_s
            time_s, angle_rad = time_s[keep], angle_rad[keep]
    else:
        duration = arguments.duration_s if arguments.duration_s is not None else 5.0
        if not (math.isfinite(duration) and duration > 0.0):
            raise SlungVisionError(f'--duration-s={duration!r} must be > 0')
        time_s = np.linspace(0.0, duration, max(4, round(duration * 1000.0) + 1))
        angle_rad = np.full_like(time_s, math.radians(arguments.trailing_angle_deg))
    box_width = box_width or DEFAULT_BOX_WIDTH_M
    box_height = box_height or DEFAULT_BOX_HEIGHT_M
    box_length = box_length or DEFAULT_BOX_LENGTH_M
    centre_distance = centre_distance or DEFAULT_CENTRE_DISTANCE_M
    side = arguments.view == 'side'
    geometry = scene_geometry_for(
        width_px=arguments.width, height_px=arguments.height,
        centre_distance_m=centre_distance,
        # The side view sees the box's length along the stream; the axial view its width.
        box_width_m=box_length if side else box_width, box_height_m=box_height,
        max_angle_rad=float(np.max(np.abs(angle_rad))),
        image_sign=1 if side or arguments.camera_looks == 'upstream' else -1,
        pivot_u_px=arguments.pivot_u_px, pivot_v_px=arguments.pivot_v_px,
        pixels_per_metre=arguments.pixels_per_metre,
        leave_frame_rad=None if arguments.leave_frame_deg is None
        else math.radians(arguments.leave_frame_deg),
        sling_width_px=arguments.sling_width_px)
    box_px = geometry.box_size_px[0]
    effects = RenderEffects(
        noise_std=arguments.noise_std, exposure_fraction=arguments.motion_blur,
        flicker_amplitude=arguments.flicker, flicker_hz=arguments.flicker_hz,
        clutter_count=arguments.clutter, distractor=arguments.distractor,
        distractor_start_s=arguments.distractor_start_s,
        distractor_duration_s=arguments.distractor_duration_s,
        distractor_size_px=arguments.distractor_size_px or box_px,
        distractor_row_fraction=arguments.distractor_row, texture_std=arguments.texture,
        light_gradient=arguments.light_gradient, focus_blur_px=arguments.blur_px,
        clutter_dark=arguments.clutter_dark, background_grey=arguments.background_grey,
        load_bgr=arguments.load_bgr, shake_px=arguments.shake_px,
        shake_rotation_deg=arguments.shake_rotation_deg,
        second_pendulum_px=arguments.second_pendulum_px, decoys=arguments.decoys,
        occluders=arguments.occluders, occluder_start_s=arguments.occluder_start_s,
        occluder_duration_s=arguments.occluder_duration_s, shadow=arguments.shadow,
        see_through_top=arguments.see_through_top, seed=arguments.seed)
    # A tool, unlike the library, makes the folder it is asked to write into (replacing
    # does); both files appear under their names only once complete.
    truth = truth_path_for(video)
    with replacing(video) as partial_video, replacing(truth) as partial_truth:
        os.replace(render_video(partial_video, time_s, angle_rad, geometry, effects,
                                arguments.fps, arguments.quality), partial_truth)
    print(f'{arguments.video}: {arguments.width}x{arguments.height} px at {arguments.fps:g} fps, '
          f'pivot ({geometry.pivot_u_px:.2f}, {geometry.pivot_v_px:.2f}) px, '
          f'{geometry.pixels_per_metre:.2f} px/m; truth {truth}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-render``."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
