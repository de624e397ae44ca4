"""Every CLI fails the same way (ros_common.cli.run_cli): one ``error:`` line on stderr,
exit status 2, no traceback; and the rough edges of issue 10, item 7."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from bag.bag_samples import write_stream

from slung_sim.ros_common.processes import find_executable

REPO_ROOT = Path(__file__).resolve().parents[2]


def run(package: str, executable: str, *args: str, cwd: Path | None = None
        ) -> subprocess.CompletedProcess:
    return subprocess.run([str(find_executable(package, executable)), *args],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def assert_one_error_line(result: subprocess.CompletedProcess, *fragments: str) -> str:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: '), result.stderr
    assert 'Traceback' not in result.stderr + result.stdout
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def random_bytes_bag(tmp_path: Path) -> Path:
    folder = tmp_path / 'noise'
    folder.mkdir()
    (folder / 'run.mcap').write_bytes(np.random.default_rng(7).bytes(4096))
    return folder


def test_every_cli_fails_with_one_line_and_status_2(tmp_path: Path) -> None:
    missing = str(tmp_path / 'missing.mkv')
    cases = [
        ('slung_sim', 'slung-cases', '--wall-models', 'nonsense'),
        ('slung_sim', 'slung-compare', str(tmp_path / 'no_bag')),
        ('slung_sim', 'slung-bag-recover', str(tmp_path / 'no_bag')),
        ('slung_sim', 'slung-closed-loop', '--preset', 'no_such_preset', '--out-dir',
         str(tmp_path)),
        ('slung_vision', 'slung-track', missing),
        ('slung_vision', 'slung-render', str(tmp_path / 'out.mkv')),
        ('slung_vision', 'slung-drag', missing),
    ]
    for package, executable, *args in cases:
        assert_one_error_line(run(package, executable, *args))
    # argparse's own errors take the same shape.
    for package, executable in [('slung_sim', 'slung-closed-loop'),
                                ('slung_sim', 'slung-cases'), ('slung_sim', 'slung-compare'),
                                ('slung_sim', 'slung-bag-recover')]:
        assert_one_error_line(run(package, executable, 'x', '--no-such-option'),
                              'unrecognized arguments')


def test_slung_cases_out_on_an_existing_file(tmp_path: Path) -> None:
    target = tmp_path / 'cases.txt'
    target.write_text('keep me')
    assert_one_error_line(run('slung_sim', 'slung-cases', '--out', str(target)),
                          f"--out '{target}' is a file")
    assert target.read_text() == 'keep me'


def test_a_folder_of_random_bytes_is_named_as_unreadable(random_bytes_bag: Path) -> None:
    line = assert_one_error_line(run('slung_sim', 'slung-compare', str(random_bytes_bag),
                                     '--topic-b', '/other'),
                                 'run.mcap (not mcap', 'unreadable')
    assert 'without mcap/db3 files' not in line


def test_slung_compare_writes_beside_its_input_without_o(tmp_path: Path) -> None:
    runs = tmp_path / 'runs'
    runs.mkdir()
    write_stream(runs / 'sim', 3000)
    write_stream(runs / 'vision', 3000, start_ns=5 * 10**9 + 20_000_000)
    elsewhere = tmp_path / 'cwd'
    elsewhere.mkdir()
    result = run('slung_sim', 'slung-compare', str(runs / 'sim'), str(runs / 'vision'),
                 cwd=elsewhere)
    assert result.returncode == 0, result.stderr
    expected = runs / 'sim_vs_vision.png'
    assert expected.is_file() and f'png: {expected}' in result.stdout, result.stdout
    assert not list(elsewhere.iterdir())
    one_bag = run('slung_sim', 'slung-compare', str(runs / 'sim'), '--field-b',
                  'centre_position_m.y', cwd=elsewhere)
    assert one_bag.returncode == 0, one_bag.stderr
    assert (runs / 'sim_compare.png').is_file()
