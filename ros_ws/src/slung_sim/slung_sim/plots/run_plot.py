"""The picture of a closed-loop run, from its recorded bag.

Three panels on the run's (simulation) time: the swing angle with the monitor's
amplitude envelope and its threshold (and the yaw angle when the run had a free yaw),
the wall force (and the yaw moment), and the monitor's verdict over time; every alert
(a change into GROWING or DIVERGED) is marked on all three. With a free pitch the
pitch is traced on the angle panel too, and a fourth panel beside the three shows the
conical orbit: the swing against the pitch (the centre seen from above: its lateral
offset y against its downstream offset x, both over the sling length, to first order),
coloured by time, with the monitor's last conical amplitude (the orbit's minor
semi-axis).
:func:`run_series_from_bag` reads what it needs from the bag, :func:`plot_run` draws it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from slung_sim.bag.reader import BagReader
from slung_sim.monitor.divergence import STATE_GROWING, STATE_NAMES
from slung_sim.plots import style

LOAD_STATE_TOPIC = '/slung/load_state'
WALL_FORCE_TOPIC = '/slung/wall_force'
DIVERGENCE_TOPIC = '/slung/divergence'


class RunSeries(NamedTuple):
    """What the plot shows; every time is the messages' own stamp [s]."""

    state_time_s: np.ndarray
    swing_angle_rad: np.ndarray
    force_time_s: np.ndarray
    lateral_force_n: np.ndarray
    status_time_s: np.ndarray
    verdict: np.ndarray                 # DivergenceStatus.state per status
    amplitude_rad: np.ndarray           # the monitor's envelope
    amplitude_threshold_rad: float      # NaN when no status was recorded
    yaw_angle_rad: np.ndarray = np.zeros(0)   # per state; NaN or 0 when yaw is not free
    yaw_moment_n_m: np.ndarray = np.zeros(0)  # per force; NaN with yaw locked
    pitch_angle_rad: np.ndarray = np.zeros(0)   # per state; 0 or NaN without pitch
    conical_amplitude_rad: np.ndarray = np.zeros(0)  # per status; NaN when not given

    @property
    def has_yaw(self) -> bool:
        """True when the states carry a yaw that moved (a free yaw)."""
        yaw = self.yaw_angle_rad
        return bool(yaw.size and np.any(np.isfinite(yaw) & (yaw != 0.0)))

    @property
    def has_pitch(self) -> bool:
        """True when the states carry a pitch that is not 0 (a free pitch)."""
        pitch = self.pitch_angle_rad
        return bool(pitch.size and np.any(np.isfinite(pitch) & (pitch != 0.0)))


def _empty() -> np.ndarray:
    return np.zeros(0)


def run_series_from_bag(bag: Path | str) -> RunSeries:
    """Read the angle, wall force and verdicts of a run's bag (topics it lacks stay empty).

    Raises
    ------
    SlungSimError
        If the bag cannot be read (BagReader's reason).
    """
    with BagReader(bag) as reader:
        topics = reader.topics

        def columns(topic: str, *names: str) -> list[np.ndarray]:
            if topic not in topics:
                return [_empty() for _ in ('stamp_s', *names)]
            arrays = reader.read_topic_arrays(topic)
            size = arrays['stamp_s'].size
            # A field an older contract lacks (WallForce 1: no yaw) is not given: NaN.
            return [np.asarray(arrays[name], dtype=float) if name in arrays
                    else np.full(size, np.nan) for name in ('stamp_s', *names)]

        state_t, angle, yaw, pitch = columns(LOAD_STATE_TOPIC, 'swing_angle_rad',
                                             'yaw_angle_rad', 'pitch_angle_rad')
        force_t, force, moment = columns(WALL_FORCE_TOPIC, 'lateral_force_n', 'yaw_moment_n_m')
        status_t, verdict, amplitude, threshold, conical = columns(
            DIVERGENCE_TOPIC, 'state', 'amplitude_rad', 'amplitude_threshold_rad',
            'conical_amplitude_rad')
    order = np.argsort(status_t, kind='stable')
    return RunSeries(state_t, angle, force_t, force, status_t[order],
                     verdict[order].astype(int), amplitude[order],
                     float(threshold[-1]) if threshold.size else float('nan'), yaw, moment,
                     pitch, conical[order])


def alert_times(series: RunSeries) -> list[tuple[float, int]]:
    """``(time_s, state)`` at each change of the verdict into GROWING or DIVERGED."""
    alerts = []
    previous = None
    for time_s, state in zip(series.status_time_s, series.verdict):
        if state >= STATE_GROWING and state != previous:
            alerts.append((float(time_s), int(state)))
        previous = state
    return alerts


def _figure_with_orbit() -> tuple[Any, list[Any], Any]:
    """The three time panels (shared time axis) with the orbit panel beside them."""
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(14.0, 2.4 * 3 + 0.6))
    grid = fig.add_gridspec(3, 2, height_ratios=[3.0, 2.0, 1.4], width_ratios=[2.6, 1.0])
    angle_axis = fig.add_subplot(grid[0, 0])
    axes = [angle_axis, fig.add_subplot(grid[1, 0], sharex=angle_axis),
            fig.add_subplot(grid[2, 0], sharex=angle_axis)]
    orbit_axis = fig.add_subplot(grid[:, 1])
    for axis in [*axes, orbit_axis]:
        axis.grid(True, alpha=0.3)
    return fig, axes, orbit_axis


def plot_orbit(axis: Any, series: RunSeries) -> None:
    """The conical orbit: swing against pitch [deg], coloured by time, from above."""
    pitch = np.degrees(series.pitch_angle_rad)
    swing = np.degrees(series.swing_angle_rad)
    time_s = series.state_time_s
    keep = np.isfinite(pitch) & np.isfinite(swing)
    points = axis.scatter(pitch[keep], swing[keep], c=time_s[keep], s=0.6, cmap='viridis',
                          rasterized=True)
    axis.figure.colorbar(points, ax=axis, label='simulation time [s]', shrink=0.8)
    if keep.any():
        mean = float(np.mean(pitch[keep]))
        axis.axvline(mean, color='k', ls=':', lw=0.8,
                     label=f'mean pitch {mean:.2f} deg (trailing)')
    conical = series.conical_amplitude_rad
    finite = np.flatnonzero(np.isfinite(conical))
    if finite.size:
        axis.set_title(f'conical amplitude (minor semi-axis) at the end: '
                       f'{np.degrees(conical[finite[-1]]):.2f} deg', fontsize='small')
    axis.set_xlabel('pitch [deg] (downstream, ~ x / l)')
    axis.set_ylabel('swing [deg] (port, ~ y / l)')
    axis.set_aspect('equal', adjustable='datalim')
    axis.legend(loc='upper right', fontsize='small', frameon=False)


def plot_run(series: RunSeries, path: Path | str, title: str) -> Path:
    """Draw the three panels (four with a free pitch) into the PNG ``path``; return it."""
    if series.has_pitch:
        fig, (angle_axis, force_axis, verdict_axis), orbit_axis = _figure_with_orbit()
        plot_orbit(orbit_axis, series)
    else:
        fig, (angle_axis, force_axis, verdict_axis) = style.figure(3, [3.0, 2.0, 1.4])
    angle_axis.plot(series.state_time_s, np.degrees(series.swing_angle_rad), lw=0.7,
                    color='tab:blue', label='swing angle')
    if series.has_pitch:
        angle_axis.plot(series.state_time_s, np.degrees(series.pitch_angle_rad), lw=0.7,
                        color='tab:brown', label='pitch angle')
    if series.status_time_s.size:
        envelope = np.degrees(series.amplitude_rad)
        angle_axis.step(series.status_time_s, envelope, where='post', color='tab:orange',
                        lw=1.2, label="monitor's amplitude envelope")
        angle_axis.step(series.status_time_s, -envelope, where='post', color='tab:orange',
                        lw=1.2)
    if np.isfinite(series.amplitude_threshold_rad):
        for sign in (1.0, -1.0):
            angle_axis.axhline(sign * np.degrees(series.amplitude_threshold_rad),
                               color='k', ls=':', lw=0.8,
                               label='swing amplitude threshold' if sign > 0 else None)
    if series.has_yaw:
        # Modulo half a turn, as the yaw monitor judges it: a swivelled box that spins
        # round would otherwise squeeze the swing to a line.
        yaw = (series.yaw_angle_rad + 0.5 * np.pi) % np.pi - 0.5 * np.pi
        angle_axis.plot(series.state_time_s, np.degrees(yaw), lw=0.7,
                        color='tab:purple', label='yaw angle (mod 180 deg)')
        moment_axis = force_axis.twinx()
        moment_axis.plot(series.force_time_s, series.yaw_moment_n_m, lw=0.7,
                         color='tab:purple')
        moment_axis.set_ylabel('yaw moment [N m]', color='tab:purple')
    angle_axis.set_ylabel('angle [deg]' if series.has_yaw or series.has_pitch
                          else 'swing angle [deg]')
    fig.suptitle(title)
    force_axis.plot(series.force_time_s, series.lateral_force_n, lw=0.7, color='tab:green')
    force_axis.set_ylabel('wall force [N]')
    if not series.force_time_s.size:
        force_axis.text(0.5, 0.5, 'no wall force recorded', transform=force_axis.transAxes,
                        ha='center', va='center')
    names = sorted(STATE_NAMES)
    if series.status_time_s.size:
        verdict_axis.step(series.status_time_s, series.verdict, where='post', color='k',
                          lw=1.0)
    else:
        verdict_axis.text(0.5, 0.5, 'no verdict recorded', transform=verdict_axis.transAxes,
                          ha='center', va='center')
    verdict_axis.set_yticks(names, [STATE_NAMES[k] for k in names], fontsize='small')
    verdict_axis.set_ylim(min(names) - 0.5, max(names) + 0.5)
    verdict_axis.set_ylabel('verdict')
    verdict_axis.set_xlabel('simulation time [s]')
    for number, (time_s, state) in enumerate(alert_times(series)):
        for axis in (angle_axis, force_axis, verdict_axis):
            axis.axvline(time_s, color=style.ALERT_COLOUR, lw=1.2, ls='--',
                         label=('alert' if number == 0 and axis is angle_axis else None))
        verdict_axis.annotate(f'{STATE_NAMES[state]} at {time_s:.2f} s', (time_s, state),
                              xytext=(4, -12), textcoords='offset points',
                              color=style.ALERT_COLOUR, fontsize='small')
    # Above the angle panel, in one row, so that it hides none of the swing.
    angle_axis.legend(loc='lower left', bbox_to_anchor=(0.0, 1.0), ncols=4,
                      fontsize='small', frameon=False)
    return style.save(fig, path)
