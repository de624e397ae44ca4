"""A private ROS_DOMAIN_ID for a graph: leased from one pool of lock files.

The main job (``slung-closed-loop``, when ROS_DOMAIN_ID is not set) and the test
harness lease ids from the same pool, so a test never shares a domain with another
test or with a user's run. An id is free when

1. no live lease holds its lock file, and
2. no process on this machine still runs on it (``ROS_DOMAIN_ID=<id>`` in its
   environment, which every node of a leased graph inherits): a node that outlived
   its killed main job, or a test's, would otherwise meet the next graph on its
   domain and answer its topics.

Each lease of a process starts its search one id further on, so that consecutive
graphs of one process (one test after another) do not meet the endpoints a killed
process left in DDS discovery until their lease ran out (about 20 s, measured). No
rclpy.
"""
from __future__ import annotations

import fcntl
import itertools
import os
import tempfile
from pathlib import Path
from typing import IO

from slung_sim.errors import SlungSimError
from slung_sim.ros_common.processes import process_alive

#: Domain ids used when the user has not set ROS_DOMAIN_ID (the test harness' range).
PRIVATE_DOMAIN_IDS = range(101, 232)
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'slung-lab-domain-locks'

#: How many leases this process has taken: each starts one id further on.
_leases_taken = itertools.count()


def processes_with_environment(variable: str, value: str) -> list[int]:
    """The live processes of this machine (other than this one) whose environment sets
    ``variable`` to ``value``; those whose environment cannot be read (another user's)
    are not counted."""
    wanted = f'{variable}={value}'.encode()
    found = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            environment = Path('/proc', entry, 'environ').read_bytes()
        except OSError:
            continue
        if wanted in environment.split(b'\0') and process_alive(int(entry)):
            found.append(int(entry))
    return found


class DomainLease:
    """A ROS_DOMAIN_ID held exclusively (a lock file) until released."""

    def __init__(self) -> None:
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = os.getpid() + next(_leases_taken)
        for k in range(len(PRIVATE_DOMAIN_IDS)):
            domain_id = PRIVATE_DOMAIN_IDS[(start + k) % len(PRIVATE_DOMAIN_IDS)]
            # Held open until release(): the lock lives as long as the handle.
            handle = open(DOMAIN_LOCK_DIR / f'{domain_id}.lock', 'w')  # noqa: SIM115
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            if processes_with_environment('ROS_DOMAIN_ID', str(domain_id)):
                handle.close()
                continue
            self.domain_id = domain_id
            self._handle: IO[str] | None = handle
            return
        raise SlungSimError(f'every ROS domain id in {PRIVATE_DOMAIN_IDS} is in use; '
                            f'set ROS_DOMAIN_ID')

    def release(self) -> None:
        if self._handle is not None:
            fcntl.flock(self._handle, fcntl.LOCK_UN)
            self._handle.close()
            self._handle = None
