"""The pose through the tools: slung-render --camera-view, slung-calibrate, slung-track
--pose-file and slung-compare --yaw, as the README runs them, on a rendered free-yaw run
whose truth is written beside it."""
from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from slung_sim.tools import compare_cli
from slung_vision.pose.base import PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.session import POSE_COLUMNS, PoseFrame, PoseRates
from slung_vision.tools import calibrate_cli, render_cli, track_cli
from slung_vision.tracking import FrameMeasurement

DURATION_S = 3.0
FPS = 30.0


@pytest.fixture(scope='module')
def rendered(tmp_path_factory) -> Path:
    """A 3 s free-yaw run seen by the axial camera, with markers, noise and blur."""
    folder = tmp_path_factory.mktemp('pose_run')
    video = folder / 'yaw.mkv'
    assert render_cli.main([str(video), '--camera-view', 'axial', '--yaw', 'free',
                            '--duration-s', str(DURATION_S), '--fps', str(FPS),
                            '--noise-std', '2', '--motion-blur', '0.3']) == 0
    return video


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline='') as stream:
        return list(csv.DictReader(stream))


def test_the_render_writes_its_truth_camera_and_pose_file(rendered: Path) -> None:
    for tail in ('_truth.csv', '_camera_truth.yaml', '_pose.yaml'):
        assert rendered.with_name(rendered.stem + tail).is_file(), tail
    # The pose file names the calibration to come, not the truth.
    assert 'camera_file: yaw_camera.yaml' in rendered.with_name('yaw_pose.yaml').read_text()


def test_tracking_before_calibrating_says_what_to_do(rendered: Path, tmp_path: Path,
                                                     capsys) -> None:
    pose_file = tmp_path / 'pose.yaml'
    pose_file.write_text(rendered.with_name('yaw_pose.yaml').read_text())
    status = track_cli.main([str(rendered), '--pose-file', str(pose_file), '-o',
                             str(tmp_path / 't.csv')])
    err = capsys.readouterr().err
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert 'slung-calibrate' in err and 'yaw_camera.yaml' in err


def test_calibrate_track_and_compare_the_yaw(rendered: Path, tmp_path: Path, capsys) -> None:
    folder = rendered.parent
    truth_camera = folder / 'yaw_camera_truth.yaml'
    views = tmp_path / 'calib'
    assert calibrate_cli.main(['--render-views', str(views), '--camera-truth',
                               str(truth_camera), '--quiet']) == 0
    camera = folder / 'yaw_camera.yaml'
    assert calibrate_cli.main([*map(str, sorted(views.glob('view_*.png'))), '-o', str(camera),
                               '--quiet', '--force']) == 0
    tracked = tmp_path / 'yaw_tracked.csv'
    assert track_cli.main([str(rendered), '--pose-file', str(folder / 'yaw_pose.yaml'), '-o',
                           str(tracked), '--quiet', '--strict']) == 0
    rows, truth = read_rows(tracked), read_rows(folder / 'yaw_truth.csv')
    assert list(rows[0])[-len(POSE_COLUMNS):] == list(POSE_COLUMNS)
    assert len(rows) == len(truth) >= round(DURATION_S * FPS)
    posed = [(r, t) for r, t in zip(rows, truth) if int(r['pose_status']) == PoseStatus.OK]
    assert len(posed) >= 0.98 * len(rows)
    yaw = np.degrees([float(r['yaw_angle_rad']) - float(t['yaw_angle_rad']) for r, t in posed])
    swing = np.degrees([float(r['swing_angle_rad']) - float(t['swing_angle_rad'])
                        for r, t in posed])
    assert np.sqrt(np.mean(yaw ** 2)) <= 0.5 and np.max(np.abs(yaw)) < 5.0
    assert np.sqrt(np.mean(swing ** 2)) <= 0.2
    report = json.loads(tracked.with_name('yaw_tracked_quality.json').read_text())
    assert report['method'] == 'markers' and report['posed'] == len(posed)
    assert report['reprojection_error_px']['p95'] < 1.0
    assert tracked.with_suffix('.png').is_file()
    # The model's yaw (the render's truth) against the tracked one.
    png = tmp_path / 'yaw_compare.png'
    assert compare_cli.main([str(folder / 'yaw_truth.csv'), str(tracked), '--yaw', '--json',
                             '-o', str(png)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['yaw_rms_error_deg'] == pytest.approx(float(np.sqrt(np.mean(yaw ** 2))),
                                                         abs=0.1)
    assert summary['a_yaw_roll_frequency_ratio'] == pytest.approx(
        summary['b_yaw_roll_frequency_ratio'], rel=0.02)
    assert png.is_file()


def test_a_modulo_half_turn_yaw_is_differenced_unwrapped() -> None:
    # A yaw turning at 2 rad/s through +-90 deg, reported in [-pi/2, pi/2).
    rates = PoseRates(YawAmbiguity.MODULO_HALF_TURN)
    states = []
    for k in range(8):
        t = 0.1 * k
        yaw = 1.3 + 2.0 * t
        folded = (yaw + 0.5 * math.pi) % math.pi - 0.5 * math.pi
        frame = PoseFrame(FrameMeasurement(k, t, 0.1, math.nan, 1.0, 2.0, 1.0, math.nan),
                          PoseMeasurement(PoseStatus.OK, 0.1, 0.0, folded,
                                          YawAmbiguity.MODULO_HALF_TURN))
        state = rates.push(frame)
        if state is not None:
            states.append(state)
    states.append(rates.flush())
    assert len(states) == 8
    assert all(s.yaw_rate_rad_s == pytest.approx(2.0, abs=1e-9) for s in states)
    assert any(s.yaw_angle_rad < 0.0 for s in states)      # it did wrap
    assert all(-0.5 * math.pi <= s.yaw_angle_rad < 0.5 * math.pi for s in states)


def test_a_lost_pose_gives_no_rate_to_its_neighbours() -> None:
    rates = PoseRates(YawAmbiguity.UNAMBIGUOUS)
    poses = [PoseMeasurement(PoseStatus.OK, 0.0, 0.0, 0.1),
             PoseMeasurement.lost(PoseStatus.NO_MARKERS, 'none in view'),
             PoseMeasurement(PoseStatus.OK, 0.0, 0.0, 0.3)]
    states = []
    for k, pose in enumerate(poses):
        frame = PoseFrame(FrameMeasurement(k, 0.1 * k, pose.roll_rad, math.nan, 1.0, 1.0,
                                           1.0, math.nan), pose)
        state = rates.push(frame)
        if state is not None:
            states.append(state)
    states.append(rates.flush())
    assert [math.isnan(s.yaw_rate_rad_s) for s in states] == [True, True, True]
    assert math.isnan(states[1].yaw_angle_rad)


def test_the_shipped_layout_renders_and_copies(tmp_path: Path) -> None:
    from slung_vision.tools.render_body_cli import default_markers_path
    layout = Path(default_markers_path())
    shutil.copy(layout, tmp_path / 'markers.yaml')
    from slung_vision.pose.layout import read_layout
    assert read_layout(tmp_path / 'markers.yaml') == read_layout(layout)
