"""The main job's case: the one parameter file the simulator and wall_aero both read.

``slung-closed-loop`` (``closed_loop``) calls :func:`case_parameter_file` with its
parsed flags; every flag is checked here before the run folder exists, so a rejected
one leaves no empty folder behind.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from slung_sim.errors import SlungSimError
from slung_sim.loop.scheduling import MAX_LOOP_PRIORITY
from slung_sim.ros_common.executor_choice import ExecutorKind, parse_executor_kind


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


def case_parameter_file(args: argparse.Namespace, run_dir: Path) -> tuple[Path, object, object]:
    """Write the case's configuration (and yaw) as one ROS 2 parameter file, which the
    simulator and wall_aero both read; return it, the config and the YawConfig.

    With ``--yaw free`` the yaw is the physics the stand-ins of Cases 3 and 4 stand in
    for, so ``forcing`` is none, and walls are the exact image series (the paper's face
    formula has no yaw).
    """
    from slung_sim.physics import presets
    from slung_sim.physics.cases import CASE_TITLES, case_config
    from slung_sim.physics.yaw.dynamics import YawConfig
    from slung_sim.physics.yaw.parameters import yaw_config_from_parameters, yaw_parameters
    from slung_sim.tools.stability_cli import four_leg_parameters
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
    yaw = YawConfig(locked=True)
    map_file = ''
    if args.yaw == 'free':
        config = config.replace(forcing='none', wall_model=config.wall_model if config.wall_model
                                in ('none', 'section') else 'images')
        map_file = str(Path(args.airload_map).resolve()) if args.airload_map else ''
        yaw = yaw_config_from_parameters({
            'yaw_mode': 'free', 'sling_yaw_stiffness_n_m_per_rad': args.sling_yaw_stiffness,
            'yaw_damping_n_m_s_per_rad': args.yaw_damping,
            'initial_yaw_rad': math.radians(args.initial_yaw_deg),
            'airload_map_file': map_file, **four_leg_parameters(args.four_leg)})
    # Only now, every flag accepted: a rejected one leaves no empty run folder behind.
    run_dir.mkdir(parents=True, exist_ok=False)
    path = run_dir / f'case{args.case}.yaml'
    title = f'Case {args.case} ({CASE_TITLES[args.case]})' + (
        ' with free yaw in place of its stand-in' if not yaw.locked else '')
    path.write_text(presets.format_parameter_file(
        {**config.to_parameters(), **yaw_parameters(yaw, map_file)},
        header=f'{title} on preset {args.preset}, written by slung-closed-loop'))
    return path, config, yaw
