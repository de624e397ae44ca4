"""The main job's report: what it saw of a run, its summary lines and its plot.

``slung-closed-loop`` (``closed_loop``) fills a :class:`RunReport` while the graph runs;
:func:`print_summary` prints it and :func:`plot_report` draws ``<run>/run.png``.
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol


class Stamp(Protocol):
    """A ``builtin_interfaces/msg/Time`` (the generated message has no type information)."""

    sec: int
    nanosec: int


class Header(Protocol):
    """A ``std_msgs/msg/Header``, as far as the main job reads it."""

    stamp: Stamp


class DivergenceMessage(Protocol):
    """The fields of a ``slung_interfaces/msg/DivergenceStatus`` the main job reads (the
    generated message class has no type information; ``contract_version`` is read with
    ``getattr``, for a monitor from before version 2)."""

    LOOP_HEALTH_OVERRUN: int
    header: Header
    state: int
    trigger: int
    amplitude_rad: float
    growth_rate_per_s: float
    growth_factor_per_cycle: float
    damping_ratio: float
    frequency_rad_s: float
    time_to_threshold_s: float
    amplitude_threshold_rad: float
    loop_health: int
    watched_angle: int
    tunnel_speed_m_s: float
    predicted_divergence_speed_m_s: float
    predicted_divergence_speed_low_m_s: float
    predicted_divergence_speed_high_m_s: float
    margin_at_tunnel_speed: float
    speeds_identified: int
    conical_state: int
    mean_angle_rad: float
    conical_amplitude_rad: float
    conical_growth_rate_per_s: float


@dataclass
class RunReport:
    """What the main job saw."""

    alerts: list[DivergenceMessage] = field(default_factory=list)  # DivergenceStatus at each alert
    last_status: DivergenceMessage | None = None        # the latest DivergenceStatus
    simulator: dict[str, str] = field(default_factory=dict)  # the simulator's last diagnostics
    recorder: dict[str, str] = field(default_factory=dict)   # the recorder's last diagnostics
    bag_path: Path | None = None
    # the yaw monitor's alerts (yaw free)
    yaw_alerts: list[DivergenceMessage] = field(default_factory=list)
    yaw_last_status: DivergenceMessage | None = None    # its latest DivergenceStatus
    # node -> exit code (None: killed), when not 0
    unclean_exits: dict[str, int | None] = field(default_factory=dict)
    wall_aero: dict[str, str] = field(default_factory=dict)  # wall_aero's last diagnostics
    run_id: str = ''                                    # this run's (slung_sim.run_id)
    other_runs: dict[str, str] = field(default_factory=dict)  # status name -> another run's id
    monitor: dict[str, str] = field(default_factory=dict)  # the swing monitor's diagnostics
    # the pitch monitor's alerts
    pitch_alerts: list[DivergenceMessage] = field(default_factory=list)
    pitch_last_status: DivergenceMessage | None = None  # its latest DivergenceStatus
    # the swing monitor's conical alerts
    conical_alerts: list[DivergenceMessage] = field(default_factory=list)


def stamp_seconds(stamp: Stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def state_name(state: int) -> str:
    from slung_sim.monitor.divergence import STATE_NAMES
    return STATE_NAMES.get(state, str(state))


def alert_estimates(message: DivergenceMessage) -> str:
    """An alert's estimates, each one the monitor has (a verdict from the raw samples,
    before the envelope has a peak, has none yet)."""
    parts = []
    if math.isfinite(message.amplitude_rad):
        parts.append(f'amplitude {message.amplitude_rad:.4f} rad '
                     f'({math.degrees(message.amplitude_rad):.1f} deg)')
    if math.isfinite(message.growth_rate_per_s):
        parts.append(f'growth {message.growth_rate_per_s:.5f} 1/s')
    if math.isfinite(message.frequency_rad_s):
        parts.append(f'frequency {message.frequency_rad_s:.4f} rad/s')
    if not math.isnan(message.time_to_threshold_s):
        parts.append(f'time to threshold {message.time_to_threshold_s:.3g} s')
    return ', '.join(parts) or ('the angle passed the threshold '
                                f'({math.degrees(message.amplitude_threshold_rad):.1f} deg); '
                                'no envelope estimate yet')


def print_summary(report: RunReport, say: Callable[[str], None]) -> None:
    simulator = report.simulator
    status = report.last_status
    say('summary')
    end_time_s = float(simulator.get("time_s", "nan"))
    say(f'  run:        {simulator.get("run_state")} at t={end_time_s:.3f} s '
        f'({simulator.get("step_index")} steps; {simulator.get("stop_reason", "")}) in '
        f'{simulator.get("wall_time_s")} s wall time'
        + (f'; timeouts {simulator.get("timeouts")}, held steps {simulator.get("held_steps")}'
           if simulator.get('mode') == 'lockstep' else ''))
    if status is not None:
        say(f'  frequency:  {status.frequency_rad_s:.4f} rad/s')
        say(f'  growth:     {status.growth_rate_per_s:.5f} 1/s '
            f'({status.growth_factor_per_cycle:.4f} per cycle, damping ratio '
            f'{status.damping_ratio:.5f})')
        say(f'  amplitude:  {status.amplitude_rad:.4f} rad '
            f'({math.degrees(status.amplitude_rad):.1f} deg) at the end (threshold '
            f'{status.amplitude_threshold_rad:g} rad, '
            f'{math.degrees(status.amplitude_threshold_rad):.1f} deg)')
        say(f'  verdict:    {state_name(status.state)}')
        if status.loop_health == status.LOOP_HEALTH_OVERRUN:
            say('              (from a loop that OVERRAN: not the model\'s physics)')
    for line in loop_health_lines(simulator):
        say(line)
    if report.alerts:
        first = report.alerts[0]
        say(f'  alert:      {state_name(first.state)} at '
            f't={stamp_seconds(first.header.stamp):.3f} s'
            + ''.join(f'; {state_name(a.state)} at t={stamp_seconds(a.header.stamp):.3f} s'
                      for a in report.alerts[1:]))
    else:
        say('  alert:      none (the monitor saw no divergence)')
    yaw = report.yaw_last_status
    if yaw is not None:
        say(f'  yaw:        {state_name(yaw.state)}; amplitude '
            f'{math.degrees(yaw.amplitude_rad):.1f} deg (threshold '
            f'{math.degrees(yaw.amplitude_threshold_rad):.1f} deg), frequency '
            f'{yaw.frequency_rad_s:.4f} rad/s, growth {yaw.growth_rate_per_s:.5f} 1/s')
        say('  yaw alert:  ' + ('; '.join(
            f'{state_name(a.state)} at t={stamp_seconds(a.header.stamp):.3f} s'
            for a in report.yaw_alerts) or 'none (the yaw monitor saw no divergence)'))
    pitch = report.pitch_last_status
    if pitch is not None:
        say(f'  pitch:      {state_name(pitch.state)}; about the trailing angle '
            f'{math.degrees(pitch.mean_angle_rad):.2f} deg, amplitude '
            f'{math.degrees(pitch.amplitude_rad):.2f} deg (threshold '
            f'{math.degrees(pitch.amplitude_threshold_rad):.1f} deg), frequency '
            f'{pitch.frequency_rad_s:.4f} rad/s, growth {pitch.growth_rate_per_s:.5f} 1/s')
        say('  pitch alert: ' + ('; '.join(
            f'{state_name(a.state)} at t={stamp_seconds(a.header.stamp):.3f} s'
            for a in report.pitch_alerts) or 'none (the pitch monitor saw no divergence)'))
        for line in conical_lines(status, report.conical_alerts):
            say(line)
    if report.other_runs:
        say('  other runs: ' + ', '.join(f'{name} (run id {run_id})' for name, run_id
                                         in sorted(report.other_runs.items()))
            + ' published on this domain during the run: its topics may mix them')
    if report.bag_path is not None:
        problems = bag_problems(report.recorder)
        say(f'  bag:        {report.bag_path}'
            + (f' (bag incomplete: {"; ".join(problems)})' if problems else ''))


def conical_lines(status: DivergenceMessage | None,
                  alerts: Sequence[DivergenceMessage]) -> list[str]:
    """The summary's conical-amplitude lines, from the swing monitor's last verdict (the
    minor semi-axis of the swing-pitch orbit: 0 for a planar swing)."""
    if status is None or getattr(status, 'contract_version', 0) < 2:
        return ['  conical:    not reported (a monitor before DivergenceStatus version 2)']
    amplitude = status.conical_amplitude_rad
    return [f'  conical:    {state_name(status.conical_state)}; amplitude '
            f'{amplitude:.5f} rad ({math.degrees(amplitude):.2f} deg, the minor semi-axis of '
            f'the swing-pitch orbit) at the end, growth '
            f'{status.conical_growth_rate_per_s:.5f} 1/s',
            '  conical alert: ' + ('; '.join(
                f'{state_name(a.conical_state)} at t={stamp_seconds(a.header.stamp):.3f} s'
                for a in alerts) or 'none')]


def bag_problems(recorder: Mapping[str, str]) -> list[str]:
    """What the recorder's last status says is missing from the bag: its error, and
    each indexed topic's late start, gaps and reversals (``recorder_node``)."""
    problems = [str(recorder['error'])] if 'error' in recorder else []
    for key, value in sorted(recorder.items()):
        kind, _, topic = key.partition(' /')
        topic = '/' + topic
        if kind == 'first step_index' and value not in ('0', '-1'):
            problems.append(f'{topic} starts at step {value}')
        elif kind == 'missing' and value != '0':
            problems.append(f'{topic} misses {value} messages in '
                            f'{recorder.get(f"gaps {topic}", "?")} gaps')
        elif kind == 'reversals' and value != '0':
            problems.append(f'{topic} step_index went back {value} times (a second source)')
    return problems


def _number(values: Mapping[str, str], key: str) -> float:
    try:
        return float(values.get(key, 'nan'))
    except ValueError:
        return math.nan


def loop_health_lines(simulator: Mapping[str, str]) -> list[str]:
    """The summary's loop-health lines from the simulator's last diagnostics."""
    wall_s = _number(simulator, 'wall_time_s')
    sim_s = _number(simulator, 'time_s')
    pace = (f'{sim_s:.3f} s simulated in {wall_s:.3f} s wall time '
            f'({sim_s / wall_s:.3f}x real time)' if wall_s > 0 else 'no wall time')
    healthy = simulator.get('loop_health') == 'ok'
    if simulator.get('mode') == 'realtime':
        lines = [
            f'  loop:       realtime, {pace}',
            f'  ticks:      {simulator.get("ticks")} at {_number(simulator, "tick_rate_hz"):.2f}'
            f' Hz (asked {1.0 / _number(simulator, "dt_s"):.0f} Hz, least '
            f'{_number(simulator, "min_tick_rate_hz"):.0f} Hz); catch-up steps '
            f'{simulator.get("catch_up_steps")}',
            f'  force age:  p50 {_number(simulator, "force_age_steps_p50"):.0f}, p99 '
            f'{_number(simulator, "force_age_steps_p99"):.0f}, max '
            f'{_number(simulator, "force_age_steps_max"):.0f} steps (limit '
            f'{simulator.get("max_force_age_steps")}); forces superseded '
            f'{simulator.get("forces_superseded")}',
            f'  overruns:   {simulator.get("overruns")} (policy '
            f'{simulator.get("overrun_policy")})'
            + (f'; last: {simulator.get("last_overrun")}' if not healthy else ''),
        ]
    else:
        lines = [f'  loop:       lockstep, {pace}',
                 '  force age:  0 steps at every step (each step waits for its own force)'
                 if healthy else
                 f'  force age:  {simulator.get("held_steps")} steps held on an old force'
                 f' (timeout_policy hold): not the exact run']
    lines.append(f'  health:     {"ok" if healthy else "NOT HEALTHY: verdicts are marked"}')
    return lines


def plot_report(report: RunReport, args: argparse.Namespace,
                say: Callable[[str], None]) -> None:
    """Draw ``<run>/run.png`` from the run's bag (``slung_sim.plots.run_plot``)."""
    if not args.plot:
        return
    if report.bag_path is None:
        say('  plot:       none (no bag recorded)')
        return
    from slung_sim.plots.run_plot import plot_run, run_series_from_bag
    title = (f'slung-closed-loop: Case {args.case} on {args.preset}, verdict '
             f'{state_name(report.last_status.state) if report.last_status else "none"}')
    path = plot_run(run_series_from_bag(report.bag_path),
                    report.bag_path.parent / 'run.png', title)
    say(f'  plot:       {path}')
