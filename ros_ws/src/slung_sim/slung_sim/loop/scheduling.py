"""The loop's threads on the operating system's real-time scheduler (no rclpy).

A hardware-in-the-loop tick must come when it is due even when other processes want the
same two cores: under SCHED_OTHER a 1 kHz tick waits behind whatever else is runnable
(the recorder, a test, a compiler), which shows as late ticks, catch-up steps and old
forces. SCHED_FIFO at a modest priority puts the loop's thread ahead of ordinary work;
the loop sleeps most of each period, so it cannot starve the machine (and the kernel's
real-time throttling, ``kernel.sched_rt_runtime_us``, bounds it regardless). It needs
CAP_SYS_NICE (root, or ``ulimit -r``); without it the thread stays on the ordinary
scheduler and the caller says so once.
"""
from __future__ import annotations

import os
import sys

#: The highest SCHED_FIFO priority a loop thread may ask for (Linux allows 1-99; the
#: top of the range is left to the kernel's own threads).
MAX_LOOP_PRIORITY: int = 80
#: The GIL's switch interval in a process whose loop thread runs beside an executor
#: thread [s]: a tick that wants the GIL waits at most this long (CPython's default is
#: 5 ms, five periods of a 1 kHz loop).
LOOP_SWITCH_INTERVAL_S: float = 0.0002


def use_realtime_priority(priority: int) -> str | None:
    """Put every thread of this process on SCHED_FIFO at ``priority`` (0: leave them
    alone); threads started later inherit it from the thread that starts them.

    Every thread, not only the loop's: a state reaches the loop through the middleware's
    receive threads, which would otherwise wait behind ordinary work.

    Returns
    -------
    str or None
        None when done (or nothing was asked); otherwise why it could not be done, in a
        few words, for one warning line.
    """
    if priority <= 0:
        return None
    if not hasattr(os, 'sched_setscheduler'):
        return 'this operating system has no SCHED_FIFO'
    try:
        tasks = [int(task) for task in os.listdir('/proc/self/task')]
    except OSError:
        tasks = [0]   # the calling thread only
    try:
        for task in tasks:
            try:
                os.sched_setscheduler(task, os.SCHED_FIFO, os.sched_param(int(priority)))
            except ProcessLookupError:
                continue   # a thread that has just ended
    except PermissionError:
        return ('not permitted (needs CAP_SYS_NICE: root, or a real-time limit from '
                '`ulimit -r`)')
    except OSError as exc:
        return str(exc)
    return None


def shorten_gil_switch_interval() -> None:
    """Let a waiting loop thread have the GIL within ``LOOP_SWITCH_INTERVAL_S``."""
    sys.setswitchinterval(min(sys.getswitchinterval(), LOOP_SWITCH_INTERVAL_S))
