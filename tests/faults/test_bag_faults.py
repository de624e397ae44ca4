"""Issue 25, items 1 and 10: a bag being recorded, and a bag on a full disk.

Pure (no ROS graph): the bag writer of tests/bag/kill_writer.py stands for the
recorder, so that the writer is alive, mid-run, while recovery and the reader are
tried; a full disk is a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored: every write past
it fails with an OSError, as ENOSPC does), set in a child process only.
"""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

BAG_TESTS = Path(__file__).resolve().parents[1] / 'bag'
sys.path.insert(0, str(BAG_TESTS))  # --import-mode=importlib: the bag tests' helpers
from bag_samples import TOPIC  # noqa: E402 (helpers path first)

from slung_sim.bag.lock import LOCK_FILE, live_writer, write_lock  # noqa: E402
from slung_sim.bag.reader import BagReader, read_topic_arrays  # noqa: E402
from slung_sim.bag.recover import recover_bag  # noqa: E402
from slung_sim.errors import SlungSimError  # noqa: E402
from slung_sim.tools import recover_cli  # noqa: E402

FLUSHED = 2000


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob('*')) if p.is_file()}


def start_writer(bag_dir: Path, flushed: int = FLUSHED) -> subprocess.Popen:
    """A writer that has flushed ``flushed`` messages and waits, alive, mid-bag."""
    process = subprocess.Popen(
        [sys.executable, str(BAG_TESTS / 'kill_writer.py'), str(bag_dir), 'mcap', 'none',
         str(flushed), '10'], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == f'flushed {flushed}'
    assert process.stdout.readline().strip() == 'waiting'
    return process


def kill(process: subprocess.Popen) -> None:
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=30)
    process.stdout.close()


def test_recovery_and_reader_refuse_a_bag_whose_recorder_is_alive(tmp_path, capsys):
    bag_dir = tmp_path / 'run'
    writer = start_writer(bag_dir)
    try:
        assert live_writer(bag_dir) == writer.pid
        before = snapshot(bag_dir)
        # Item 1: this renamed the files the recorder was writing and exited 0.
        assert recover_cli.main([str(bag_dir)]) == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and 'is being recorded' in err and str(writer.pid) in err
        with pytest.raises(SlungSimError, match='is being recorded'):
            recover_bag(bag_dir / 'run_0' / 'run_0.mcap')   # one file of it: refused too
        # The player's advice is no longer "run slung-bag-recover".
        with pytest.raises(SlungSimError, match='is being recorded') as refused:
            BagReader(bag_dir)
        assert 'slung-bag-recover' not in str(refused.value)
        assert snapshot(bag_dir) == before
    finally:
        kill(writer)
    # Killed, the lock is stale: the advice is recovery, which works and removes it.
    assert live_writer(bag_dir) is None
    with pytest.raises(SlungSimError, match='slung-bag-recover'):
        BagReader(bag_dir)
    assert recover_cli.main([str(bag_dir)]) == 0
    assert not (bag_dir / LOCK_FILE).exists()
    np.testing.assert_array_equal(read_topic_arrays(bag_dir, TOPIC)['step_index'],
                                  np.arange(FLUSHED))


def test_a_lock_of_a_reused_process_id_is_stale(tmp_path):
    (tmp_path / 'bag').mkdir()
    lock = write_lock(tmp_path / 'bag')
    assert live_writer(tmp_path / 'bag') == os.getpid()
    pid, ticks = lock.read_text().split()
    lock.write_text(f'{pid} {int(ticks) + 1}\n')   # same id, another start: not the writer
    assert live_writer(tmp_path / 'bag') is None


RECOVER_ON_A_FULL_DISK = textwrap.dedent('''
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), resource.RLIM_INFINITY))
    from slung_sim.tools.recover_cli import main
    sys.exit(main([sys.argv[1]]))
''')


def test_recovery_on_a_full_disk_says_why_and_leaves_the_bag_for_a_second_try(tmp_path):
    bag_dir = tmp_path / 'run'
    kill(start_writer(bag_dir))
    before = snapshot(bag_dir)
    size = (bag_dir / 'run_0' / 'run_0.mcap').stat().st_size
    assert size > 100_000
    # Item 10: this left an empty run_0/run_0.mcap beside run_0.mcap.killed, and every
    # later recovery refused the bag ("holds no mcap or db3 file").
    done = subprocess.run([sys.executable, '-c', RECOVER_ON_A_FULL_DISK, str(bag_dir),
                           str(size // 4)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.count('\n') == 1 and 'the bag is left as it was' in done.stderr
    assert snapshot(bag_dir) == before
    assert resource.getrlimit(resource.RLIMIT_FSIZE)[0] == resource.RLIM_INFINITY
    # Space freed: the same command recovers everything flushed.
    assert recover_cli.main([str(bag_dir)]) == 0
    np.testing.assert_array_equal(read_topic_arrays(bag_dir, TOPIC)['step_index'],
                                  np.arange(FLUSHED))
