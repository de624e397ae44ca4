"""Camera calibration from rendered board views, and the camera file's two YAML layouts.

The views are drawn by ray casting through a known lens (camera/targets.py), so the
calibration is checked against the exact intrinsics it was drawn with.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from slung_vision.camera.calibrate import (
    CalibrationFrame,
    CalibrationResult,
    calibrate_frames,
    detect_board,
)
from slung_vision.camera.camera_file import (
    CameraFileLayout,
    read_camera_file,
    read_camera_file_details,
    write_camera_file,
)
from slung_vision.camera.model import CameraIntrinsics, CameraPose, project_points
from slung_vision.camera.targets import (
    BoardKind,
    BoardSpec,
    corner_points_m,
    render_board_view,
    undistort_normalised,
    varied_board_poses,
)
from slung_vision.errors import SlungVisionError
from slung_vision.tools import calibrate_cli

#: The truth: 640 x 480, barrel distortion k1 = -0.2, a little tangential distortion,
#: an off-centre principal point and slightly non-square pixels.
TRUTH = CameraIntrinsics(640, 480, 600.0, 597.0, 322.5, 236.8, (-0.2, 0.05, 0.0005, -0.0003, 0.0))
CHECKERBOARD = BoardSpec(BoardKind.CHECKERBOARD, 9, 6, 0.025)
CHARUCO = BoardSpec(BoardKind.CHARUCO, 9, 6, 0.03, 0.022, 'DICT_4X4_50')

#: The issue's targets.
FOCAL_TOLERANCE = 0.005
PRINCIPAL_POINT_TOLERANCE_PX = 2.0


def _frames(spec: BoardSpec, poses: list[CameraPose]) -> list[CalibrationFrame]:
    return [CalibrationFrame(f'view_{k:02d}', render_board_view(spec, TRUTH, pose))
            for k, pose in enumerate(poses)]


@pytest.fixture(scope='module')
def checkerboard_frames() -> list[CalibrationFrame]:
    return _frames(CHECKERBOARD, varied_board_poses(CHECKERBOARD, TRUTH, 15, seed=0))


def _assert_recovers_truth(result: CalibrationResult, truth: CameraIntrinsics) -> None:
    found = result.intrinsics
    assert abs(found.fx_px / truth.fx_px - 1.0) < FOCAL_TOLERANCE
    assert abs(found.fy_px / truth.fy_px - 1.0) < FOCAL_TOLERANCE
    assert abs(found.cx_px - truth.cx_px) < PRINCIPAL_POINT_TOLERANCE_PX
    assert abs(found.cy_px - truth.cy_px) < PRINCIPAL_POINT_TOLERANCE_PX
    assert (found.width_px, found.height_px) == (truth.width_px, truth.height_px)


def test_undistortion_inverts_the_lens_exactly() -> None:
    pixels = np.array([[0.0, 0.0], [639.0, 479.0], [322.5, 236.8], [600.0, 20.0], [5.0, 470.0]])
    rays = undistort_normalised(TRUTH, pixels)
    back, _ = cv2.projectPoints(np.column_stack([rays, np.ones(len(rays))]), np.zeros(3),
                                np.zeros(3), TRUTH.camera_matrix, TRUTH.distortion_vector)
    assert np.abs(back.reshape(-1, 2) - pixels).max() < 1e-9


def test_rendered_corners_are_where_the_camera_projects_them(
        checkerboard_frames: list[CalibrationFrame]) -> None:
    poses = varied_board_poses(CHECKERBOARD, TRUTH, 15, seed=0)
    errors = []
    for frame, pose in zip(checkerboard_frames[:5], poses[:5]):
        corners = detect_board(frame.image, CHECKERBOARD)
        assert not isinstance(corners, str), corners
        truth = project_points(corner_points_m(CHECKERBOARD), TRUTH, pose)
        found = corners.image_points_px
        if np.linalg.norm(found[0] - truth[0]) > np.linalg.norm(found[-1] - truth[0]):
            found = found[::-1]  # the detector may start from the opposite corner
        errors.append(np.linalg.norm(found - truth, axis=1))
    # A quarter pixel: the detector's precision on anti-aliased corners, not a bias.
    assert math.sqrt(float(np.mean(np.concatenate(errors) ** 2))) < 0.25


def test_poses_are_deterministic_tilted_and_fit_the_image() -> None:
    first = varied_board_poses(CHECKERBOARD, TRUTH, 15, seed=3)
    again = varied_board_poses(CHECKERBOARD, TRUTH, 15, seed=3)
    assert all(np.array_equal(a.rotation, b.rotation) for a, b in zip(first, again))
    tilts = [math.degrees(math.acos(p.rotation[2, 2])) for p in first]
    assert min(tilts) >= 30.0 - 1e-9 and max(tilts) <= 45.0 + 1e-9
    # Together the views' corners cover the image: every cell of a 3 x 3 grid has some.
    corners = np.concatenate([project_points(corner_points_m(CHECKERBOARD), TRUTH, p)
                              for p in first])
    cells = {(int(3 * u / TRUTH.width_px), int(3 * v / TRUTH.height_px)) for u, v in corners}
    assert cells == {(i, j) for i in range(3) for j in range(3)}


def test_checkerboard_calibration_recovers_the_camera(
        checkerboard_frames: list[CalibrationFrame]) -> None:
    result = calibrate_frames(checkerboard_frames, CHECKERBOARD)
    _assert_recovers_truth(result, TRUTH)
    assert len(result.views_used) == 15 and result.frames_rejected == ()
    assert len(result.per_view_errors_px) == 15
    assert result.rms_reprojection_error_px < 0.25
    assert result.intrinsics.distortion[0] == pytest.approx(TRUTH.distortion[0], abs=0.02)


def test_charuco_calibration_recovers_the_camera() -> None:
    frames = _frames(CHARUCO, varied_board_poses(CHARUCO, TRUTH, 15, seed=0))
    result = calibrate_frames(frames, CHARUCO)
    _assert_recovers_truth(result, TRUTH)
    assert len(result.views_used) == 15


def test_a_frame_without_the_board_is_rejected_with_a_reason(
        checkerboard_frames: list[CalibrationFrame]) -> None:
    blank = CalibrationFrame('blank', np.full((480, 640, 3), 110, np.uint8))
    result = calibrate_frames([*checkerboard_frames[:9], blank], CHECKERBOARD)
    assert [r.label for r in result.frames_rejected] == ['blank']
    assert 'not found' in result.frames_rejected[0].reason


def test_too_few_views_are_refused_in_one_line(
        checkerboard_frames: list[CalibrationFrame]) -> None:
    with pytest.raises(SlungVisionError, match='only 5 usable views') as refusal:
        calibrate_frames(checkerboard_frames[:5], CHECKERBOARD)
    assert '\n' not in str(refusal.value)


def test_parallel_views_are_refused_in_one_line() -> None:
    # Ten views with the board turned the same way (20 deg about x), only moved: the
    # planes are parallel and the focal length is not observable.
    rotation, _ = cv2.Rodrigues(np.array([math.radians(20.0), 0.0, 0.0]))
    half = np.array([0.1125, 0.075, 0.0])
    poses = []
    for u in (-0.06, 0.0, 0.06):
        for v in (-0.04, 0.0, 0.04):
            poses.append(CameraPose(rotation, half - rotation.T @ np.array([u, v, 0.45])))
    poses.append(CameraPose(rotation, half - rotation.T @ np.array([0.0, 0.0, 0.5])))
    frames = _frames(CHECKERBOARD, poses)
    with pytest.raises(SlungVisionError, match='nearly parallel') as refusal:
        calibrate_frames(frames, CHECKERBOARD)
    assert '\n' not in str(refusal.value)


@pytest.mark.parametrize('layout', list(CameraFileLayout))
def test_camera_file_round_trip(tmp_path: Path, layout: CameraFileLayout) -> None:
    path = tmp_path / 'camera.yaml'
    write_camera_file(path, TRUTH, layout, camera_name='tunnel_axial')
    read = read_camera_file_details(path)
    assert read.intrinsics == TRUTH
    assert read.layout is layout and read.camera_name == 'tunnel_axial'


def test_opencv_filestorage_file_is_read(tmp_path: Path) -> None:
    path = tmp_path / 'opencv.yml'
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    storage.write('calibration_time', 'today')
    storage.write('image_width', 640)
    storage.write('image_height', 480)
    storage.write('camera_matrix', TRUTH.camera_matrix)
    storage.write('distortion_coefficients', TRUTH.distortion_vector.reshape(5, 1).copy())
    storage.write('avg_reprojection_error', 0.1)
    storage.release()
    assert path.read_text().startswith('%YAML')
    assert read_camera_file(path) == TRUTH
    assert read_camera_file_details(path).layout is CameraFileLayout.OPENCV


def _ros_text(tmp_path: Path) -> str:
    path = tmp_path / 'ros.yaml'
    write_camera_file(path, TRUTH)
    return path.read_text()


@pytest.mark.parametrize('change, message', [
    (('camera_matrix:', 'camera_matrx:'), "missing key 'camera_matrix' .*'camera_matrx'"),
    (('plumb_bob', 'equidistant'), "distortion_model 'equidistant' is not supported"),
    (('  rows: 3\n  cols: 3\n  data: [600.0', '  rows: 2\n  cols: 3\n  data: [600.0'),
     'camera_matrix is 2 x 3; it must be 3 x 3'),
    (('data: [600.0,', 'data: [-600.0,'), 'fx=-600.0 must be a positive focal length'),
    (('image_height: 480\n', ''), "missing key 'image_height'"),
])
def test_bad_camera_files_are_refused_in_one_line(tmp_path: Path, change: tuple[str, str],
                                                  message: str) -> None:
    text = _ros_text(tmp_path)
    assert change[0] in text
    path = tmp_path / 'bad.yaml'
    path.write_text(text.replace(change[0], change[1], 1))
    with pytest.raises(SlungVisionError, match=message) as refusal:
        read_camera_file(path)
    assert '\n' not in str(refusal.value)


def test_rational_polynomial_needs_zero_extra_terms(tmp_path: Path) -> None:
    text = _ros_text(tmp_path).replace('plumb_bob', 'rational_polynomial')
    text = text.replace('  cols: 5\n  data: [-0.2, 0.05, 0.0005, -0.0003, 0.0]',
                        '  cols: 8\n  data: [-0.2, 0.05, 0.0005, -0.0003, 0.0, 0.0, 0.0, 0.0]')
    path = tmp_path / 'rational.yaml'
    path.write_text(text)
    assert read_camera_file(path) == TRUTH
    path.write_text(text.replace('0.0, 0.0, 0.0]', '0.0, 0.01, 0.0]'))
    with pytest.raises(SlungVisionError, match='non-zero terms beyond'):
        read_camera_file(path)


def test_cli_renders_views_then_calibrates(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    truth_path = tmp_path / 'truth.yaml'
    write_camera_file(truth_path, TRUTH, 'opencv')
    views = tmp_path / 'views'
    assert calibrate_cli.main(['--render-views', str(views), '--camera-truth',
                               str(truth_path)]) == 0
    frames = sorted(str(p) for p in views.glob('view_*.png'))
    assert len(frames) == 15
    assert read_camera_file(views / 'camera_truth.yaml') == TRUTH
    output = tmp_path / 'camera.yaml'
    capsys.readouterr()
    assert calibrate_cli.main([*frames, '-o', str(output)]) == 0
    printed = capsys.readouterr().out
    assert 'RMS reprojection error' in printed and '15 of 15 views used' in printed
    calibrated = read_camera_file_details(output)
    assert calibrated.layout is CameraFileLayout.ROS
    assert abs(calibrated.intrinsics.fx_px / TRUTH.fx_px - 1.0) < FOCAL_TOLERANCE
    assert abs(calibrated.intrinsics.cx_px - TRUTH.cx_px) < PRINCIPAL_POINT_TOLERANCE_PX
    assert (tmp_path / 'camera_views.png').stat().st_size > 0
    # An existing output is refused (one error line, status 2); too few views too.
    assert calibrate_cli.main([*frames, '-o', str(output)]) == 2
    assert 'already exists' in capsys.readouterr().err
    assert calibrate_cli.main([*frames[:4], '-o', str(tmp_path / 'few.yaml')]) == 2
    error = capsys.readouterr().err
    assert error.startswith('error: only 4 usable views') and error.count('\n') == 1
