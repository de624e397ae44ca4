"""The lock file of a bag being recorded: ``<bag>/recorder.lock``, its writer's process.

``BagWriter.open`` writes it once the bag folder exists, ``BagWriter.close`` removes it
last. It holds the writing process's id and that process's start time (field 22 of
``/proc/<pid>/stat``, in clock ticks since boot), so a later process that got the same
id is not mistaken for the recorder. A lock whose process is gone is what a killed
recorder leaves: the bag is then for ``slung-bag-recover``, which removes the lock.

Recovery and the reader refuse a bag whose writer is alive (recovery renames the files
a live recorder is still writing: it kept writing into the renamed file, and the whole
run ended up in the ``*.killed`` copy).

Pure: standard library only.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import NamedTuple

#: Name of the lock file inside the bag folder.
LOCK_FILE: str = 'recorder.lock'


class BagLock(NamedTuple):
    """The process that wrote a lock file."""

    pid: int
    #: Start time of the process [clock ticks since boot]; -1 when unknown.
    start_ticks: int


def process_start_ticks(pid: int) -> int:
    """When process ``pid`` started [clock ticks since boot]; -1 if it does not exist."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return -1
    # The command name (field 2) is in parentheses and may hold spaces.
    fields = stat[stat.rindex(')') + 2:].split()
    return int(fields[19])   # field 22 of stat(5): starttime


def write_lock(bag_dir: Path | str) -> Path:
    """Write the lock of this process into ``bag_dir``; return its path."""
    path = Path(bag_dir) / LOCK_FILE
    pid = os.getpid()
    path.write_text(f'{pid} {process_start_ticks(pid)}\n')
    return path


def remove_lock(bag_dir: Path | str) -> None:
    """Remove the lock of ``bag_dir`` (none is fine)."""
    with contextlib.suppress(FileNotFoundError):
        (Path(bag_dir) / LOCK_FILE).unlink()


def read_lock(bag_dir: Path | str) -> BagLock | None:
    """The lock of ``bag_dir``; None when there is none or it is unreadable."""
    try:
        pid_text, ticks_text = (Path(bag_dir) / LOCK_FILE).read_text().split()[:2]
        return BagLock(int(pid_text), int(ticks_text))
    except (OSError, ValueError):
        return None


def live_writer(bag_path: Path | str) -> int | None:
    """The id of the process still writing the bag at ``bag_path``, or None.

    ``bag_path`` is a bag folder or one of its storage files (``<bag>/<bag>_0.mcap``,
    or the split being written, ``<bag>/<bag>_1/<bag>_1.mcap``). A lock counts only
    while its process exists with the start time it recorded.
    """
    path = Path(bag_path)
    folders = [path] if path.is_dir() else [path.parent, path.parent.parent]
    for folder in folders:
        lock = read_lock(folder)
        if lock is None:
            continue
        ticks = process_start_ticks(lock.pid)
        if ticks >= 0 and (lock.start_ticks < 0 or ticks == lock.start_ticks):
            return lock.pid
    return None


def being_recorded_reason(bag_dir: Path | str, pid: int) -> str:
    """The one line that says why a bag cannot be touched yet."""
    return (f'bag {str(bag_dir)!r} is being recorded (recorder pid {pid} is running); '
            'wait until it stops, or stop it with Ctrl-C: it closes the bag itself')


__all__ = ['LOCK_FILE', 'BagLock', 'being_recorded_reason', 'live_writer',
           'process_start_ticks', 'read_lock', 'remove_lock', 'write_lock']
