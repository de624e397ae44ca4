"""The console-script entry of every node: Ctrl-C from the first instant is a clean stop.

A node's ``main`` lives in its module (``slung_sim.nodes.simulator_node:main``), and
importing that module imports rclpy, numpy and scipy, which takes a second or more;
until ``runner.run_node`` installs its handlers, Python's own turns a Ctrl-C into a
40-line ``KeyboardInterrupt`` traceback and status 130, and a SIGTERM kills the process
with no word. So the console scripts point here instead (``setup.py``): this module
imports nothing heavy, installs SIGINT and SIGTERM handlers first, then imports the
node's module and runs its ``main``. A signal before the node exists ends the process
with status 0 and no traceback, as a signal later does (``runner``). No rclpy here.

A signal is a stop even where its KeyboardInterrupt cannot be raised: Python drops an
exception raised in a weakref callback (one of importlib's module locks, seen in CI) and
prints it as "Exception ignored", and the import then went on, and the node ran on
with its signal gone. So the handler first sets :data:`STOP` (``runner`` spins only
while it is clear), and such a dropped KeyboardInterrupt is not printed.
"""
from __future__ import annotations

import importlib
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

#: Set by the process's first SIGINT or SIGTERM, from its first instant to its exit: the
#: one stop flag of the process (``runner.stop_requested`` reads it).
STOP = threading.Event()


def _interrupt(signum: int, frame: object) -> None:
    STOP.set()
    raise KeyboardInterrupt


def _quiet_dropped_interrupt(unraisable: Any) -> None:
    """``sys.unraisablehook``: a stop's KeyboardInterrupt that Python had to drop is not
    printed (``STOP`` carries the stop on); anything else is, as by default."""
    if STOP.is_set() and isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def handle_stop_signals() -> None:
    """SIGINT and SIGTERM set ``STOP`` and unwind as KeyboardInterrupt; a KeyboardInterrupt
    dropped where it cannot be raised is not printed."""
    sys.unraisablehook = _quiet_dropped_interrupt
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)


def run_module_main(module: str, attribute: str = 'main') -> None:
    """Import ``module`` and call its ``attribute()`` with SIGINT and SIGTERM already
    handled: a signal during the import or before the node exists exits with status 0."""
    handle_stop_signals()
    try:
        main: Callable[[], object] = getattr(importlib.import_module(module), attribute)
        main()
    except KeyboardInterrupt:
        # Stopped before the node existed (or after, by a path that re-raised): nothing
        # to close. Later signals must not interrupt the exit either.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        sys.exit(0)


def _entry(module: str) -> Callable[[], None]:
    def entry() -> None:
        run_module_main(module)

    entry.__doc__ = f'Console script: ``{module}:main`` with signals handled first.'
    return entry


simulator = _entry('slung_sim.nodes.simulator_node')
wall_aero = _entry('slung_sim.nodes.wall_aero_node')
monitor = _entry('slung_sim.nodes.monitor_node')
recorder = _entry('slung_sim.nodes.recorder_node')
player = _entry('slung_sim.nodes.player_node')
encoder = _entry('slung_sim.nodes.encoder_node')
live_view = _entry('slung_sim.nodes.live_view_node')
#: The vision node lives in slung_vision (which depends on slung_sim, not the reverse:
#: only its module name is known here).
vision = _entry('slung_vision.nodes.vision_node')
