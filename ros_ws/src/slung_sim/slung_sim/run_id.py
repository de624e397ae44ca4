"""A run id: which run of the main job a node belongs to.

``slung-closed-loop`` makes one per run (:func:`new_run_id`) and gives it to every node
it starts in the environment variable :data:`RUN_ID_VARIABLE`; each node stamps it in
its ``/diagnostics`` statuses (value ``run_id``, see
``ros_common.conversions.diagnostic_status``). A status on the domain with another run
id is a node of another run (an orphan of a killed main job, a second graph), which the
main job reports; a hand-started node has none. Pure: standard library only.
"""
from __future__ import annotations

import os
import secrets

#: The environment variable that carries the run id to a node.
RUN_ID_VARIABLE: str = 'SLUNG_RUN_ID'
#: The ``/diagnostics`` value that carries it back.
RUN_ID_KEY: str = 'run_id'


def new_run_id() -> str:
    """A fresh run id: 12 hexadecimal digits, random (a clash needs 2**24 runs at once)."""
    return secrets.token_hex(6)


def current_run_id() -> str:
    """This process's run id; empty when it was not started by the main job."""
    return os.environ.get(RUN_ID_VARIABLE, '').strip()


__all__ = ['RUN_ID_KEY', 'RUN_ID_VARIABLE', 'current_run_id', 'new_run_id']
