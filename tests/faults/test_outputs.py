"""Issue 25, items 2-5 and 16: outputs never destroy inputs or earlier results.

Each tool is run as a user runs it at the tunnel, with an output that is its input,
an output that exists already, and (where it applies) the same command with --force.
The refused run must leave every file byte for byte as it was.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from slung_sim.errors import SlungSimError
from slung_sim.output_files import check_outputs, link_atomically, replacing, same_file
from slung_sim.tools import compare_cli, encoder_log_cli

render_cli = pytest.importorskip('slung_vision.tools.render_cli')
from slung_vision.tools import track_cli  # noqa: E402 (after the importorskip)

SMALL = ['--width', '160', '--height', '120', '--fps', '10']


def write_trace(path: Path, duration_s: float = 1.0) -> None:
    t = np.arange(0.0, duration_s + 1e-9, 1e-3)
    np.savetxt(path, np.column_stack([t, 0.2 * np.cos(4.5 * t)]), delimiter=',',
               header='time_s,swing_angle_rad', comments='')


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (links as their target), for a byte-for-byte check."""
    files = {}
    for path in sorted(folder.rglob('*')):
        if path.is_symlink():
            files[str(path.relative_to(folder))] = os.readlink(path).encode()
        elif path.is_file():
            files[str(path.relative_to(folder))] = path.read_bytes()
    return files


# ----- the helper -----

def test_check_outputs_refuses_an_input_an_existing_file_and_a_duplicate(tmp_path):
    source = tmp_path / 'in.csv'
    source.write_text('x\n')
    with pytest.raises(SlungSimError, match='is the input'):
        check_outputs([tmp_path / '.' / 'in.csv'], [source])
    with pytest.raises(SlungSimError, match='is the input'):
        check_outputs([source], [source], force=True)   # --force never replaces an input
    link = tmp_path / 'alias.csv'
    link.symlink_to(source)
    with pytest.raises(SlungSimError, match='is the input'):
        check_outputs([link], [source], force=True)
    existing = tmp_path / 'old.csv'
    existing.write_text('earlier result\n')
    with pytest.raises(SlungSimError, match='already exists; give --force'):
        check_outputs([existing], [source])
    check_outputs([existing], [source], force=True)
    with pytest.raises(SlungSimError, match='same file'):
        check_outputs([tmp_path / 'a.png', tmp_path / 'sub' / '..' / 'a.png'])
    assert same_file(tmp_path / 'new.csv', tmp_path / '.' / 'new.csv')
    check_outputs([tmp_path / 'new.csv'], [source])


def test_replacing_leaves_the_earlier_file_when_the_writer_fails(tmp_path):
    target = tmp_path / 'out.csv'
    target.write_text('earlier\n')
    with pytest.raises(RuntimeError), replacing(target) as partial:
        partial.write_text('half of it')
        raise RuntimeError('killed half-way')
    assert target.read_text() == 'earlier\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.csv']
    with replacing(target) as partial:
        assert partial.suffix == '.csv' and partial.parent == tmp_path
        partial.write_text('new\n')
    assert target.read_text() == 'new\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out.csv']
    link = tmp_path / 'dev'
    link_atomically(link, '/dev/null')
    link_atomically(link, '/dev/zero')
    assert os.readlink(link) == '/dev/zero'


# ----- the tools -----

@pytest.fixture
def rendered(tmp_path, capsys) -> Path:
    trace = tmp_path / 'tr.csv'
    # Two and a half swings: enough of the arc for --calibrate-pivot to fix the circle.
    write_trace(trace, duration_s=3.5)
    video = tmp_path / 'vin.avi'
    assert render_cli.main([str(video), '--trace', str(trace), *SMALL]) == 0
    capsys.readouterr()
    return video


def test_track_refuses_its_video_as_output_and_an_existing_csv(tmp_path, rendered, capsys):
    before = snapshot(tmp_path)
    # Item 2: this replaced the video with CSV and exited 0.
    assert track_cli.main([str(rendered), '-o', str(rendered), '--no-plot']) == 2
    assert 'is the input' in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    out = tmp_path / 'run_tracked.csv'
    track = [str(rendered), '-o', str(out), '--quiet', '--calibrate-pivot']
    assert track_cli.main(track) == 0
    first = snapshot(tmp_path)
    assert track_cli.main(track) == 2   # item 5
    assert 'already exists; give --force' in capsys.readouterr().err
    assert snapshot(tmp_path) == first
    assert track_cli.main([*track, '--force']) == 0
    # No temporary file is left beside the outputs.
    assert not [p for p in tmp_path.iterdir() if p.name.startswith('.')]


def test_render_refuses_to_write_its_truth_over_its_trace(tmp_path, capsys):
    # Item 4: slung-render tr.avi --trace tr_truth.csv overwrote the trace.
    trace = tmp_path / 'tr_truth.csv'
    write_trace(trace)
    before = snapshot(tmp_path)
    assert render_cli.main([str(tmp_path / 'tr.avi'), '--trace', str(trace), *SMALL]) == 2
    assert 'is the input' in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    # Item 5: an existing video or truth is refused, --force replaces both.
    other = tmp_path / 'other.csv'
    write_trace(other)
    assert render_cli.main([str(tmp_path / 'a.avi'), '--trace', str(other), *SMALL]) == 0
    first = snapshot(tmp_path)
    assert render_cli.main([str(tmp_path / 'a.avi'), '--trace', str(other), *SMALL]) == 2
    assert 'already exists; give --force' in capsys.readouterr().err
    assert snapshot(tmp_path) == first
    assert render_cli.main([str(tmp_path / 'a.avi'), '--trace', str(other), *SMALL,
                            '--force']) == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith('.')]


def test_encoder_log_refuses_an_existing_log_and_a_link_over_a_file(tmp_path, capsys):
    log = tmp_path / 'new.csv'
    important = tmp_path / 'important.csv'
    important.write_text('time_us,counts\n1,2\n')
    arguments = ['--case', '1', '--duration-s', '0.05']
    # Item 3: --serve-pty important.csv deleted it and put its link there.
    assert encoder_log_cli.main([str(log), *arguments, '--serve-pty', str(important)]) == 2
    assert 'important.csv' in capsys.readouterr().err
    assert important.read_text() == 'time_us,counts\n1,2\n'
    assert not log.exists()   # refused before anything is written
    assert encoder_log_cli.main([str(log), *arguments, '--serve-pty', str(log)]) == 2
    assert 'same file' in capsys.readouterr().err
    assert encoder_log_cli.main([str(log), *arguments]) == 0
    first = log.read_bytes()
    assert encoder_log_cli.main([str(log), *arguments]) == 2   # item 5
    assert 'already exists; give --force' in capsys.readouterr().err
    assert log.read_bytes() == first
    assert encoder_log_cli.main([str(log), *arguments, '--force']) == 0


def test_compare_refuses_an_input_and_an_existing_png(tmp_path, capsys):
    a = tmp_path / 'a.csv'
    b = tmp_path / 'b.csv'
    write_trace(a)
    write_trace(b)
    before = snapshot(tmp_path)
    assert compare_cli.main([str(a), str(b), '-o', str(b)]) == 2
    assert 'is the input' in capsys.readouterr().err
    assert snapshot(tmp_path) == before
    png = tmp_path / 'ab.png'
    assert compare_cli.main([str(a), str(b), '-o', str(png)]) == 0
    first = snapshot(tmp_path)
    assert compare_cli.main([str(a), str(b), '-o', str(png)]) == 2   # item 5
    assert 'already exists; give --force' in capsys.readouterr().err
    assert snapshot(tmp_path) == first
    assert compare_cli.main([str(a), str(b), '-o', str(png), '--force']) == 0


def test_compare_dot_inside_a_bag_folder_names_the_png_after_the_bag(tmp_path):
    # Item 16: `slung-compare .` inside run1/ wrote ../_compare.png.
    bag = tmp_path / 'run1'
    bag.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(bag)
        assert compare_cli.default_output('.', '.') == tmp_path / 'run1_compare.png'
        assert compare_cli.default_output('.', str(tmp_path / 'run2')) \
            == tmp_path / 'run1_vs_run2.png'
    finally:
        os.chdir(cwd)
