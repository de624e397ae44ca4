"""slung-drag: the drag coefficient from the steady trailing angle seen in a side view.

Examples::

    slung-drag side.mkv --pivot-u-px 320 --pivot-v-px 38 --mass-kg 1.5 \\
        --freestream-speed-m-s 6.7 --reference-area-m2 0.0276
    slung-drag --tracked side_tracked.csv --mass-kg 1.5 --dynamic-pressure-pa 27.5 \\
        --reference-area-m2 0.0276 --from-s 2 --to-s 10

C_D = m g tan(phi) / (q S_ref), with phi the mean trailing angle over the frames
between ``--from-s`` and ``--to-s`` (lost frames skipped) and q = rho U^2 / 2 unless
``--dynamic-pressure-pa`` is given. A video is tracked as ``slung-track`` would, with
``--camera-view side`` unless told otherwise; the tracking options are the same.
"""
from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np

from slung_sim.ros_common.cli import OneLineParser, run_cli
from slung_vision.drag import dynamic_pressure_pa, estimate_drag
from slung_vision.errors import SlungVisionError
from slung_vision.params import add_arguments, values_from_arguments
from slung_vision.session import TrackingSession, read_measurements_csv


def build_parser() -> OneLineParser:
    """The argument parser of slung-drag."""
    parser = OneLineParser(prog='slung-drag', description=__doc__.split('\n\n')[0])
    parser.add_argument('video', nargs='?', help='side-view video (any container FFmpeg decodes)')
    parser.add_argument('--tracked', metavar='CSV', help='a slung-track CSV instead of a video')
    parser.add_argument('--dynamic-pressure-pa', type=float,
                        help='q [Pa] (default: rho U^2 / 2 from the options below)')
    parser.add_argument('--from-s', type=float, default=-math.inf, help='window start [s]')
    parser.add_argument('--to-s', type=float, default=math.inf, help='window end [s]')
    add_arguments(parser, ('track', 'drag'))
    return parser


def _main(argv: Sequence[str] | None) -> int:
    arguments = build_parser().parse_args(argv)
    if (arguments.video is None) == (arguments.tracked is None):
        raise SlungVisionError('give either a video or --tracked CSV, not both or neither')
    if arguments.camera_view is None:
        arguments.camera_view = 'side'
    values = values_from_arguments(arguments, ('track', 'drag'))
    if arguments.video is not None:
        measurements = TrackingSession(arguments.video, values).run()
        time_s = np.array([m.time_s for m in measurements])
        trailing = np.array([m.trailing_angle_rad for m in measurements])
        if values['camera_view'] != 'side':
            raise SlungVisionError('the trailing angle needs --camera-view side')
    else:
        table = read_measurements_csv(arguments.tracked)
        time_s, trailing = table['time_s'], table['trailing_angle_rad']
    window = (time_s >= arguments.from_s) & (time_s <= arguments.to_s)
    if not np.any(window):
        raise SlungVisionError(
            f'no frame between --from-s {arguments.from_s} and --to-s {arguments.to_s}')
    if values['mass_kg'] <= 0.0 or values['reference_area_m2'] <= 0.0:
        raise SlungVisionError('give --mass-kg and --reference-area-m2 (both > 0)')
    q = arguments.dynamic_pressure_pa if arguments.dynamic_pressure_pa is not None \
        else dynamic_pressure_pa(values['air_density_kg_m3'], values['freestream_speed_m_s'])
    result = estimate_drag(trailing[window], values['mass_kg'], q, values['reference_area_m2'],
                           values['gravity_m_s2'])
    if result.sample_count == 0:
        raise SlungVisionError('no frame in the window has a trailing angle (all lost)')
    print(f'drag_coefficient {result.drag_coefficient:.6g}')
    print(f'trailing_angle_deg {math.degrees(result.trailing_angle_rad):.6g} '
          f'+- {math.degrees(result.trailing_angle_std_rad):.3g} '
          f'(std, {result.sample_count} frames)')
    print(f'dynamic_pressure_pa {result.dynamic_pressure_pa:.6g}  reference_area_m2 '
          f'{result.reference_area_m2:.6g}  mass_kg {result.mass_kg:.6g}')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``slung-drag``."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
