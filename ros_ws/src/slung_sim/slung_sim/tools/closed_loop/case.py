"""The main job's case: the one parameter file the simulator and wall_aero both read.

``slung-closed-loop`` (``closed_loop``) calls :func:`case_parameter_file` with its
parsed flags; every flag is checked here before the run folder exists, so a rejected
one leaves no empty folder behind.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from slung_sim.errors import SlungSimError
from slung_sim.loop.scheduling import MAX_LOOP_PRIORITY
from slung_sim.ros_common.executor_choice import ExecutorKind, parse_executor_kind

if TYPE_CHECKING:
    from slung_sim.physics.presets import ExperimentConfig
    from slung_sim.physics.spatial.parameters import PitchConfig
    from slung_sim.physics.yaw.dynamics import YawConfig


def priority(value: str) -> int:
    """``--realtime-priority``: 0 to MAX_LOOP_PRIORITY."""
    try:
        number = int(value)
    except ValueError:
        number = -1
    if not 0 <= number <= MAX_LOOP_PRIORITY:
        raise argparse.ArgumentTypeError(f'{value!r} is not a priority from 0 to '
                                         f'{MAX_LOOP_PRIORITY}')
    return number


def executor_kind(value: str) -> ExecutorKind:
    """``--executor``: events or single."""
    try:
        return parse_executor_kind(value, '--executor')
    except SlungSimError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix('--executor: ')) from None


def initial_pitch(value: str) -> str:
    """``--initial-pitch-deg``: a number of degrees, or ``trailing``."""
    if value == 'trailing':
        return value
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not -90.0 < number < 90.0:
        raise argparse.ArgumentTypeError(f'{value!r} is neither "trailing" nor a pitch '
                                         f'in (-90, 90) deg')
    return value


def case_parameter_file(args: argparse.Namespace,
                        run_dir: Path) -> tuple[Path, ExperimentConfig, YawConfig]:
    """Write the case's configuration (and yaw, and pitch) as one ROS 2 parameter file,
    which the simulator and wall_aero both read; return it, the config and the YawConfig
    (the PitchConfig is left in ``args.pitch_config``).

    With ``--yaw free`` the yaw is the physics the stand-ins of Cases 3 and 4 stand in
    for, so ``forcing`` is none, and walls are the exact image series (the paper's face
    formula has no yaw). ``--pitch free`` also sets ``forcing`` none (the stand-ins are
    planar); ``--initial-pitch-deg trailing`` (the default) starts the pitch at its
    trailing equilibrium at the start's yaw (``physics.spatial.equilibrium``).
    """
    from slung_sim.physics import presets
    from slung_sim.physics.cases import CASE_TITLES, case_config
    from slung_sim.physics.yaw.dynamics import YawConfig
    from slung_sim.physics.yaw.parameters import yaw_config_from_parameters, yaw_parameters
    from slung_sim.tools.stability.cli import four_leg_parameters
    base = presets.load_preset(args.preset)
    schedule = getattr(args, 'schedule', None)
    if schedule is not None:   # the nodes start at the first speed, for the schedule's time
        base = base.replace(freestream_speed_m_s=schedule.speeds_m_s[0],
                            duration_s=schedule.duration_s)
    if args.duration_s is not None:
        base = base.replace(duration_s=float(args.duration_s))
    if getattr(args, 'initial_angle_deg', None) is not None:
        base = base.replace(initial_angle_rad=math.radians(args.initial_angle_deg))
    # Case 4 keeps the preset's gain (the matched one the presets store).
    config = case_config(args.case, base,
                         gain_s=base.forcing_gain_s if args.case == 4 else None)
    if getattr(args, 'wall_model', None) is not None:
        config = config.replace(wall_model=args.wall_model)
    yaw = YawConfig(locked=True)
    map_file = ''
    if args.yaw == 'free':
        config = config.replace(forcing='none', wall_model=config.wall_model if config.wall_model
                                in ('none', 'section', 'closed') else 'images')
        map_file = str(Path(args.airload_map).resolve()) if args.airload_map else ''
        yaw = yaw_config_from_parameters({
            'yaw_mode': 'free', 'sling_yaw_stiffness_n_m_per_rad': args.sling_yaw_stiffness,
            'yaw_damping_n_m_s_per_rad': args.yaw_damping,
            'initial_yaw_rad': math.radians(args.initial_yaw_deg),
            'airload_map_file': map_file, **four_leg_parameters(args.four_leg)})
    from slung_sim.physics.spatial.parameters import (
        PitchConfig,
        pitch_config_from_parameters,
        pitch_parameters,
    )
    pitch = PitchConfig()
    if getattr(args, 'pitch', 'locked') == 'free':
        # As with a free yaw: the paper's face formula has no yaw or pitch.
        config = config.replace(forcing='none', wall_model=config.wall_model
                                if config.wall_model in ('none', 'section', 'closed')
                                else 'images')
        start = args.initial_pitch_deg
        pitch = pitch_config_from_parameters({
            'pitch_mode': 'free', 'drag_coefficient': args.drag_coefficient,
            'pitch_damping_n_m_s_per_rad': args.pitch_damping,
            'initial_pitch_rad': 0.0 if start == 'trailing' else math.radians(float(start))})
        if start == 'trailing':
            from slung_sim.physics.spatial.equilibrium import at_trailing_angle
            pitch = at_trailing_angle(config, yaw, pitch)
    args.pitch_config = pitch
    # Only now, every flag accepted: a rejected one leaves no empty run folder behind.
    run_dir.mkdir(parents=True, exist_ok=False)
    path = run_dir / f'case{args.case}.yaml'
    title = f'Case {args.case} ({CASE_TITLES[args.case]})' + (
        ' with free yaw in place of its stand-in' if not yaw.locked else '') + (
        ' with free pitch' if not pitch.locked else '')
    path.write_text(presets.format_parameter_file(
        {**config.to_parameters(), **yaw_parameters(yaw, map_file),
         **pitch_parameters(pitch)},
        header=f'{title} on preset {args.preset}, written by slung-closed-loop'))
    return path, config, yaw


def add_degree_of_freedom_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of a free yaw (``--yaw free`` ...) and a free pitch (``--pitch free`` ...)."""
    parser.add_argument('--yaw', choices=('locked', 'free'), default='locked',
                        help='free: the box yaws about the sling (potential flow, or '
                             '--airload-map), in place of the case\'s yaw stand-in; '
                             'default locked (the paper\'s cases)')
    parser.add_argument('--sling-yaw-stiffness', type=float, default=0.0,
                        metavar='N_M_PER_RAD',
                        help='--yaw free: the sling\'s yaw spring (default 0: a swivel)')
    parser.add_argument('--four-leg', default=None, metavar='TOP,BOTTOM,HEIGHT',
                        help='--yaw free: a four-leg sling (radii and height [m]) in place '
                             'of --sling-yaw-stiffness')
    parser.add_argument('--yaw-damping', type=float, default=0.0, metavar='N_M_S_PER_RAD',
                        help='--yaw free: a linear yaw damper (default 0)')
    parser.add_argument('--initial-yaw-deg', type=float, default=5.0,
                        help='--yaw free: the yaw at t = 0 [deg] (default 5: psi = 0 '
                             'exactly is an equilibrium)')
    parser.add_argument('--airload-map', default=None, metavar='CSV',
                        help='--yaw free: a quasi-steady airload map (docs/physics.md)')
    parser.add_argument('--pitch', choices=('locked', 'free'), default='locked',
                        help='free: the sling\'s fore-aft angle is a degree of freedom too, '
                             'driven by the drag (the conical oscillation); default locked')
    parser.add_argument('--drag-coefficient', type=float, default=None, metavar='C_D',
                        help='--pitch free: C_D on the frontal area at yaw 0 (default: '
                             'physics.spatial\'s, a cube\'s 1.05)')
    parser.add_argument('--initial-pitch-deg', type=initial_pitch, default='trailing',
                        metavar='D|trailing',
                        help='--pitch free: the pitch at t = 0 [deg], or trailing (the '
                             'default: the trailing equilibrium at the start\'s yaw)')
    parser.add_argument('--pitch-damping', type=float, default=0.0, metavar='N_M_S_PER_RAD',
                        help='--pitch free: a linear pitch damper (default 0)')


def check_degree_of_freedom_arguments(parser: argparse.ArgumentParser,
                                      args: argparse.Namespace) -> None:
    """Refuse a yaw or pitch flag without its ``free`` (one line, naming the flags); fill
    the default drag coefficient."""
    if args.yaw == 'locked':
        given = [flag for flag, value, default in (
            ('--sling-yaw-stiffness', args.sling_yaw_stiffness, 0.0),
            ('--yaw-damping', args.yaw_damping, 0.0),
            ('--initial-yaw-deg', args.initial_yaw_deg, 5.0),
            ('--four-leg', args.four_leg, None),
            ('--airload-map', args.airload_map, None)) if value != default]
        if given:
            parser.error(f'{", ".join(given)} need --yaw free (the yaw is locked by default)')
    if args.pitch == 'locked':
        given = [flag for flag, value, default in (
            ('--drag-coefficient', args.drag_coefficient, None),
            ('--initial-pitch-deg', args.initial_pitch_deg, 'trailing'),
            ('--pitch-damping', args.pitch_damping, 0.0)) if value != default]
        if given:
            parser.error(f'{", ".join(given)} need --pitch free (the pitch is locked by '
                         f'default)')
    if args.drag_coefficient is None:
        from slung_sim.physics.spatial.parameters import DEFAULT_DRAG_COEFFICIENT
        args.drag_coefficient = DEFAULT_DRAG_COEFFICIENT


def degrees_of_freedom_text(args: argparse.Namespace, yaw: YawConfig,
                            pitch: PitchConfig) -> str:
    """``yaw ..., pitch ...`` for the main job's first line."""
    yaw_text = ('yaw locked' if yaw.locked else
                f'yaw free (start {args.initial_yaw_deg:g} deg, sling '
                f'{yaw.sling_yaw_stiffness_n_m_per_rad:g} N m/rad'
                + (f', airload map {args.airload_map}' if args.airload_map else
                   ', potential flow') + ')')
    if pitch.locked:
        return f'{yaw_text}, pitch locked'
    start = math.degrees(pitch.initial_pitch_rad)
    trailing = ' (trailing)' if args.initial_pitch_deg == 'trailing' else ''
    return (f'{yaw_text}, pitch free (start {start:.3g} deg{trailing}, C_D '
            f'{pitch.drag_coefficient:g})')
