"""A private ROS_DOMAIN_ID for a graph: leased from one pool of lock files.

The main job (``slung-closed-loop``, when ROS_DOMAIN_ID is not set) and the test
harness lease ids from the same pool, so a test never shares a domain with another
test or with a user's run. No rclpy.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

from slung_sim.errors import SlungSimError

#: Domain ids used when the user has not set ROS_DOMAIN_ID (the test harness' range).
PRIVATE_DOMAIN_IDS = range(101, 232)
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / 'slung-lab-domain-locks'


class DomainLease:
    """A ROS_DOMAIN_ID held exclusively (a lock file) until released."""

    def __init__(self) -> None:
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        start = os.getpid() % len(PRIVATE_DOMAIN_IDS)
        for k in range(len(PRIVATE_DOMAIN_IDS)):
            domain_id = PRIVATE_DOMAIN_IDS[(start + k) % len(PRIVATE_DOMAIN_IDS)]
            # Held open until release(): the lock lives as long as the handle.
            handle = open(DOMAIN_LOCK_DIR / f'{domain_id}.lock', 'w')  # noqa: SIM115
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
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
