"""What the main job makes of its graph's statuses: whose they are, and when to go on.

``slung-closed-loop`` (``closed_loop``) hands every ``/diagnostics`` and
``/recorder/diagnostics`` status to :func:`take_status`: a status stamped with another
run id (``slung_sim.run_id``) is another run's (an orphan of a killed main job, a second
graph on the domain), reported once and never taken for this run's; a recorder's error
lets the run go on (its exit no longer ends the waits) and is said at once.
:func:`wait_for_live_copies` is ``--wait-for-viewer``'s last wait. The pitch monitor's
verdicts and the swing monitor's conical ones are taken by :func:`take_pitch_verdict`
and :func:`take_conical_verdict` (an alert at each change into GROWING or DIVERGED).
No rclpy.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from slung_sim.monitor.divergence import STATE_GROWING
from slung_sim.run_id import RUN_ID_KEY
from slung_sim.tools.closed_loop.summary import (
    DivergenceMessage,
    RunReport,
    alert_estimates,
    stamp_seconds,
    state_name,
)

#: The thinned live copies a live view reads, each with the node that publishes it and
#: the /diagnostics value counting the copy's matched readers, as that node sees them.
LIVE_COPY_COUNTERS: dict[str, tuple[str, str]] = {
    '/slung/live/load_state': ('simulator', 'live_load_state_subscribers'),
    '/slung/live/wall_force': ('wall_aero', 'live_wall_force_subscribers'),
}


def take_status(report: RunReport, name: str, values: dict[str, str], may_exit: set[str],
                say: Callable[[str], None]) -> None:
    """File one status of the graph into ``report`` (module docstring)."""
    other_run = values.get(RUN_ID_KEY, report.run_id)
    if other_run != report.run_id:
        if name not in report.other_runs:
            say(f'warning: {name!r} of another run (run id {other_run}) publishes on this '
                'domain; its messages mix with this run\'s')
        report.other_runs[name] = other_run
    elif name.startswith('simulator'):
        report.simulator = values
    elif name.startswith('wall_aero'):
        report.wall_aero = values
    elif name.startswith('monitor'):
        report.monitor = values
    elif name.startswith('recorder'):
        report.recorder = values
        if 'error' in values and 'recorder' not in may_exit:
            may_exit.add('recorder')
            say(f'RECORDER ERROR: {values["error"]}')


def wait_for_live_copies(graph: Any, live_view: Any, report: RunReport,
                         timeout_s: float) -> None:
    """Wait until the publisher of every live copy the viewer's channels are served from
    has matched the live view's reader (a reader the graph lists may not be matched yet,
    and the states sent before it is are not the viewer's). ``graph`` and ``live_view``
    are the main job's ``Graph`` and the live view's ``NodeProcess``."""
    def counts() -> dict[str, dict[str, str]]:
        return {'simulator': report.simulator, 'wall_aero': report.wall_aero}

    for copy, (node, key) in LIVE_COPY_COUNTERS.items():
        if f'served from its thinned copy {copy}' not in live_view.tail(400):
            continue
        graph.spin_until(lambda node=node, key=key: int(counts()[node].get(key, 0)) >= 1,
                         timeout_s, f'{node} to be matched with the live view on {copy}')


def take_pitch_verdict(report: RunReport, message: DivergenceMessage,
                       say: Callable[[str], None]) -> None:
    """A pitch monitor's DivergenceStatus: kept, and an alert said at each change into
    GROWING or DIVERGED."""
    previous = report.pitch_last_status
    report.pitch_last_status = message
    if message.state >= STATE_GROWING and (previous is None
                                           or previous.state != message.state):
        report.pitch_alerts.append(message)
        say(f'PITCH ALERT t={stamp_seconds(message.header.stamp):.3f} s (sim time): '
            f'{state_name(message.state)} about the trailing angle '
            f'{math.degrees(message.mean_angle_rad):.2f} deg: ' + alert_estimates(message))


def take_conical_verdict(report: RunReport, previous: DivergenceMessage | None,
                         message: DivergenceMessage,
                         say: Callable[[str], None]) -> None:
    """The swing monitor's conical verdict (``conical_state``): an alert at its change
    into GROWING or DIVERGED (``previous`` is the verdict before, or None)."""
    state = message.conical_state
    if state >= STATE_GROWING and (previous is None or previous.conical_state != state):
        report.conical_alerts.append(message)
        say(f'CONICAL ALERT t={stamp_seconds(message.header.stamp):.3f} s (sim time): '
            f'{state_name(state)}: conical amplitude '
            f'{math.degrees(message.conical_amplitude_rad):.2f} deg, growth '
            f'{message.conical_growth_rate_per_s:.5f} 1/s')
