"""Domain leases (slung_sim.ros_common.domains): an id is never leased while a process
still runs on it (a node that outlived its killed main job), and consecutive leases of
one process move on to the next id. No rclpy."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from slung_sim.errors import SlungSimError
from slung_sim.ros_common import domains


def test_a_domain_with_a_live_process_on_it_is_not_leased(monkeypatch):
    first = domains.DomainLease()
    domain_id = first.domain_id
    first.release()
    monkeypatch.setattr(domains, 'PRIVATE_DOMAIN_IDS', range(domain_id, domain_id + 1))
    survivor = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                                env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    try:
        assert survivor.pid in domains.processes_with_environment('ROS_DOMAIN_ID',
                                                                  str(domain_id))
        with pytest.raises(SlungSimError, match='in use'):
            domains.DomainLease()
    finally:
        survivor.kill()
        survivor.wait()
    again = domains.DomainLease()
    try:
        assert again.domain_id == domain_id
    finally:
        again.release()


def test_consecutive_leases_of_one_process_take_different_ids():
    taken = []
    for _ in range(3):
        lease = domains.DomainLease()
        taken.append(lease.domain_id)
        lease.release()
    assert len(set(taken)) == 3, taken
