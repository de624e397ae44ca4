"""The marker pose estimator, its filter and the pose configuration file, against the
3-D renderer's exact truth (render/body.py).

The main accuracy test renders a free-yaw run of the model (slung_sim's coupled yaw
dynamics) for an axial and a side camera at 640 x 480, with motion blur (sub-frame
renders averaged) and sensor noise, and compares each frame's pose with the trace.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np
import pytest
import yaml

from slung_vision.camera.camera_file import write_camera_file
from slung_vision.camera.model import TunnelView, view_pose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseMeasurement, PoseStatus, YawAmbiguity
from slung_vision.pose.config import build_estimator, read_pose_config
from slung_vision.pose.filter import AlphaBetaFilter, FilteredEstimator, NoFilter
from slung_vision.pose.kinematics import BoxPose
from slung_vision.pose.layout import MarkerLayout, MarkerSpec, write_layout
from slung_vision.pose.markers import (
    MarkerPoseConfig,
    MarkerPoseEstimator,
    RollPitchSource,
    marker_obliquity_deg,
)
from slung_vision.render.body import (
    CONEX_HEIGHT_M,
    CONEX_LENGTH_M,
    CONEX_WIDTH_M,
    BodyRenderer,
    BodyScene,
)
from slung_vision.render.pose_trace import free_yaw_trace

FACES = ('downstream', 'upstream', 'port', 'starboard', 'top')
MARKER_SIZE_M = 0.10
DISTANCE_M = 1.2
FPS = 12.0
DURATION_S = 3.2            # about one period of the free yaw (25 -> 105 -> 25 deg)
PITCH_DEG = 3.0             # a steady trailing angle
EXPOSURE_S = 0.01           # motion blur: a 10 ms shutter (sub-frame renders averaged)
NOISE_GREY = 2.5
#: A marker is "in view" when it faces the camera this squarely (the edge-on limit is 75).
IN_VIEW_DEG = 65.0


def conex_layout(faces: tuple[str, ...] = FACES) -> MarkerLayout:
    return MarkerLayout('DICT_4X4_50', CONEX_LENGTH_M, CONEX_WIDTH_M, CONEX_HEIGHT_M,
                        tuple(MarkerSpec(i, face, MARKER_SIZE_M) for i, face in enumerate(faces)))


def estimator_for(scene: BodyScene, **options: object) -> MarkerPoseEstimator:
    assert scene.layout is not None
    return MarkerPoseEstimator(MarkerPoseConfig(scene.layout, scene.intrinsics,
                                                scene.camera_pose, scene.centre_distance_m,
                                                **options))  # type: ignore[arg-type]


def angle_errors_deg(measured: PoseMeasurement, truth: BoxPose) -> np.ndarray:
    yaw = (measured.yaw_rad - truth.yaw_rad + math.pi) % (2.0 * math.pi) - math.pi
    return np.degrees([measured.roll_rad - truth.roll_rad,
                       measured.pitch_rad - truth.pitch_rad, yaw])


class RenderedRun(NamedTuple):
    scene: BodyScene
    truth: list[BoxPose]
    frames: list[np.ndarray]
    in_view: list[bool]


def render_run(view: TunnelView) -> RenderedRun:
    scene = BodyScene.conex(view, 640, 480, 60.0, DISTANCE_M, conex_layout())
    renderer = BodyRenderer(scene)
    trace = free_yaw_trace(DURATION_S + 1.0, 100.0, pitch_deg=PITCH_DEG)
    rng = np.random.default_rng(21)
    truth, frames, in_view = [], [], []
    assert scene.layout is not None
    for k in range(int(DURATION_S * FPS)):
        time_s = k / FPS + 0.5 * EXPOSURE_S
        subframes = [renderer.render_grey(trace.pose_at(time_s + dt))
                     for dt in (-0.5 * EXPOSURE_S, 0.0, 0.5 * EXPOSURE_S)]
        grey = np.mean(subframes, axis=0) + rng.normal(0.0, NOISE_GREY, subframes[0].shape)
        frames.append(np.clip(np.rint(grey), 0, 255).astype(np.uint8))
        pose = trace.pose_at(time_s)
        truth.append(pose)
        in_view.append(any(
            marker_obliquity_deg(scene.layout, scene.layout.marker(i), pose,
                                 scene.centre_distance_m, scene.camera_pose) < IN_VIEW_DEG
            for i in renderer.visible_marker_ids(pose)))
    return RenderedRun(scene, truth, frames, in_view)


@pytest.fixture(scope='module', params=[TunnelView.AXIAL, TunnelView.SIDE],
                ids=['axial', 'side'])
def run(request: pytest.FixtureRequest) -> RenderedRun:
    return render_run(request.param)


def run_errors(run: RenderedRun, source: RollPitchSource) -> tuple[np.ndarray, int, int]:
    """Per-frame errors [deg] of the OK frames, the frames lost while a marker is in
    view, and the frames in view."""
    estimator = estimator_for(run.scene, roll_pitch_from=source)
    errors, lost_in_view = [], 0
    for k, (frame, pose, seen) in enumerate(zip(run.frames, run.truth, run.in_view)):
        measured = estimator.measure(frame, k)
        if measured.status is PoseStatus.OK:
            errors.append(angle_errors_deg(measured, pose))
        else:
            assert math.isnan(measured.yaw_rad) and measured.reason
            lost_in_view += seen
    return np.array(errors), lost_in_view, sum(run.in_view)


def test_free_yaw_run_meets_the_targets(run: RenderedRun) -> None:
    errors, lost_in_view, in_view = run_errors(run, RollPitchSource.SLING)
    rms = np.sqrt(np.mean(errors ** 2, axis=0))
    worst = np.max(np.abs(errors), axis=0)
    print(f'\n{run.scene.camera_pose.position_m} rms roll/pitch/yaw {rms.round(3)} deg, '
          f'max {worst.round(3)} deg, lost {lost_in_view}/{in_view} in view')
    assert rms[0] <= 0.2 and rms[1] <= 0.5 and rms[2] <= 0.5
    assert worst.max() < 5.0
    assert lost_in_view < 0.02 * in_view
    assert in_view >= 0.9 * len(run.frames)


def test_sling_fit_beats_the_free_pose(run: RenderedRun) -> None:
    """Why the default is the sling fit: the free 6-DOF pose's roll/pitch from its
    rotation or from its centre are both worse on the same frames."""
    rms = {}
    for source in RollPitchSource:
        errors, _, _ = run_errors(run, source)
        rms[source] = np.sqrt(np.mean(errors ** 2, axis=0))
        print(f'\n{source.value}: rms roll/pitch/yaw {rms[source].round(3)} deg')
    for source in (RollPitchSource.ROTATION, RollPitchSource.CENTRE):
        assert np.all(rms[RollPitchSource.SLING] < rms[source])


@pytest.fixture(scope='module')
def axial() -> tuple[BodyScene, BodyRenderer]:
    scene = BodyScene.conex(TunnelView.AXIAL, 640, 480, 60.0, DISTANCE_M, conex_layout())
    return scene, BodyRenderer(scene)


def test_occluded_marker_gives_no_wrong_pose(axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, renderer = axial
    pose = BoxPose(math.radians(4.0), math.radians(2.0), math.radians(35.0))
    assert scene.layout is not None
    estimator = estimator_for(scene)
    clean = renderer.render(pose)
    seen = estimator.detect(clean)
    assert len(seen) >= 2
    for marker_id, quad in seen.items():
        image = clean.copy()
        left, top = quad.min(axis=0)
        right, bottom = quad.max(axis=0)
        middle = 0.5 * (left + right)
        cv2.rectangle(image, (round(middle), round(top) - 3), (round(right) + 3,
                      round(bottom) + 3), (128, 128, 128), -1)
        measured = estimator_for(scene).measure(image, 0)
        if measured.status is PoseStatus.OK:
            assert np.all(np.abs(angle_errors_deg(measured, pose)) < 0.5), marker_id
        else:
            assert math.isnan(measured.roll_rad)


def test_only_marker_edge_on_is_edge_on() -> None:
    scene = BodyScene.conex(TunnelView.AXIAL, 640, 480, 60.0, DISTANCE_M,
                            conex_layout(('downstream',)))
    renderer = BodyRenderer(scene)
    pose = BoxPose(0.0, 0.0, math.radians(68.0))
    assert scene.layout is not None
    obliquity = marker_obliquity_deg(scene.layout, scene.layout.markers[0], pose,
                                     scene.centre_distance_m, scene.camera_pose)
    assert 60.0 < obliquity < 75.0
    image = renderer.render(pose)
    assert estimator_for(scene).measure(image, 0).status is PoseStatus.OK
    edge_on = estimator_for(scene, edge_on_limit_deg=60.0).measure(image, 0)
    assert edge_on.status is PoseStatus.EDGE_ON and 'edge-on' in edge_on.reason


def test_perturbed_corners_fail_the_gate(axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, renderer = axial
    pose = BoxPose(math.radians(-3.0), math.radians(1.0), math.radians(30.0))
    estimator = estimator_for(scene)
    detected = estimator.detect(renderer.render(pose))
    assert len(detected) >= 2
    good = estimator.measure_corners(detected, 0)
    assert good.status is PoseStatus.OK and good.reprojection_error_px < 0.3
    assert np.all(np.abs(angle_errors_deg(good, pose)) < 0.5)
    first = min(detected)
    shifted = dict(detected)
    shifted[first] = detected[first] + np.array([8.0, 0.0])
    bad = estimator_for(scene).measure_corners(shifted, 0)
    assert bad.status is PoseStatus.REPROJECTION_ERROR, bad
    assert 'reprojection error' in bad.reason


@pytest.mark.parametrize(('shift_m', 'reason'), [((0.0, 0.0, 0.05), 'from the pivot'),
                                                 ((0.1, 0.0, 0.0), 'not on the sling')])
def test_wrong_camera_pose_is_inconsistent(axial: tuple[BodyScene, BodyRenderer],
                                           shift_m: tuple[float, float, float],
                                           reason: str) -> None:
    """A camera 5 cm higher than it is puts the box off the sling sphere; 10 cm further
    along the stream keeps it near the sphere, but the sling fit does not fit."""
    scene, renderer = axial
    assert scene.layout is not None
    wrong = MarkerPoseEstimator(MarkerPoseConfig(
        scene.layout, scene.intrinsics,
        view_pose(TunnelView.AXIAL, DISTANCE_M, np.array([0.0, 0.0, -scene.centre_distance_m])
                  + np.array(shift_m)), scene.centre_distance_m))
    measured = wrong.measure(renderer.render(BoxPose(0.05, 0.02, 0.5)), 0)
    assert measured.status is PoseStatus.INCONSISTENT and reason in measured.reason


def test_empty_frame_and_bad_size(axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, _ = axial
    estimator = estimator_for(scene)
    empty = np.full((480, 640, 3), 90, np.uint8)
    assert estimator.measure(empty, 0).status is PoseStatus.NO_MARKERS
    assert estimator.yaw_ambiguity is YawAmbiguity.UNAMBIGUOUS
    assert estimator.delay_frames == 0.0
    with pytest.raises(SlungVisionError, match='640 x 480'):
        estimator.measure(np.zeros((240, 320), np.uint8), 0)
    with pytest.raises(SlungVisionError, match='reprojection_gate_px'):
        MarkerPoseConfig(estimator.config.layout, scene.intrinsics, scene.camera_pose, 0.47,
                         reprojection_gate_px=0.0)


# ---- the filter ---------------------------------------------------------------------

def ok(roll: float, pitch: float, yaw: float) -> PoseMeasurement:
    return PoseMeasurement(PoseStatus.OK, roll, pitch, yaw)


def test_alpha_beta_follows_a_ramp_without_lag_and_unwraps_yaw() -> None:
    pose_filter = AlphaBetaFilter()
    assert pose_filter.delay_frames == 0.0
    rate = 0.05
    for k in range(200):
        yaw = (3.0 + rate * k + math.pi) % (2.0 * math.pi) - math.pi  # crosses +-pi
        out = pose_filter.update(ok(0.01 * k, -0.002 * k, yaw))
    assert out.roll_rad == pytest.approx(0.01 * 199, abs=1e-9)
    assert out.pitch_rad == pytest.approx(-0.002 * 199, abs=1e-9)
    assert out.yaw_rad == pytest.approx(yaw, abs=1e-9)
    assert pose_filter.noise_ratio() < 1.0


@pytest.mark.parametrize('frequency_per_frame', [0.01, 0.05])
def test_alpha_beta_delay_is_the_simulated_phase_lag(frequency_per_frame: float) -> None:
    """A sinusoid through the filter: the output's phase lag, fitted, is the stated delay."""
    pose_filter = AlphaBetaFilter()
    k = np.arange(3000)
    phase = 2.0 * math.pi * frequency_per_frame * k
    out = np.array([pose_filter.update(ok(math.sin(p), 0.0, 0.0)).roll_rad for p in phase])
    steady = slice(1000, None)
    basis = np.column_stack([np.sin(phase[steady]), np.cos(phase[steady])])
    (a, b), *_ = np.linalg.lstsq(basis, out[steady], rcond=None)
    lag_frames = -math.atan2(b, a) / (2.0 * math.pi * frequency_per_frame)
    assert lag_frames == pytest.approx(pose_filter.delay_frames_at(frequency_per_frame),
                                       abs=1e-6)


def test_alpha_beta_reduces_noise_by_its_noise_ratio() -> None:
    rng = np.random.default_rng(3)
    pose_filter = AlphaBetaFilter()
    noise = rng.normal(0.0, 0.01, 20000)
    out = np.array([pose_filter.update(ok(n, 0.0, n)).roll_rad for n in noise])
    assert np.std(out[100:]) / np.std(noise) == pytest.approx(pose_filter.noise_ratio(),
                                                              rel=0.05)


def test_alpha_beta_passes_lost_frames_and_restarts_after_a_gap() -> None:
    pose_filter = AlphaBetaFilter(max_gap_frames=2)
    for k in range(100):
        pose_filter.update(ok(0.1 * k, 0.0, 0.0))
    lost = PoseMeasurement.lost(PoseStatus.NO_MARKERS, 'none')
    assert pose_filter.update(lost) is lost
    coasted = pose_filter.update(ok(10.1, 0.0, 0.0))  # one frame lost: still on the ramp
    assert coasted.roll_rad == pytest.approx(10.1, abs=1e-9)
    for _ in range(3):
        pose_filter.update(lost)
    restarted = pose_filter.update(ok(-1.0, 0.2, 0.3))
    assert (restarted.roll_rad, restarted.pitch_rad, restarted.yaw_rad) == (-1.0, 0.2, 0.3)
    assert NoFilter().update(restarted) is restarted
    with pytest.raises(SlungVisionError, match='alpha'):
        AlphaBetaFilter(alpha=1.5)


def test_modulo_half_turn_yaw_is_unwrapped_by_half_a_turn() -> None:
    pose_filter = AlphaBetaFilter()
    for k in range(100):
        yaw = (0.03 * k + 0.5 * math.pi) % math.pi - 0.5 * math.pi
        out = pose_filter.update(PoseMeasurement(PoseStatus.OK, 0.0, math.nan, yaw,
                                                 YawAmbiguity.MODULO_HALF_TURN))
    assert out.yaw_rad == pytest.approx(yaw, abs=1e-9) and math.isnan(out.pitch_rad)


# ---- the pose file ------------------------------------------------------------------

def write_pose_files(folder: Path, scene: BodyScene, **entries: object) -> Path:
    assert scene.layout is not None
    write_camera_file(folder / 'camera.yaml', scene.intrinsics)
    write_layout(folder / 'markers.yaml', scene.layout)
    data: dict[str, object] = {
        'method': 'markers', 'camera_file': 'camera.yaml',
        'camera_pose': {'view': 'axial', 'distance_m': DISTANCE_M},
        'marker_layout': 'markers.yaml', 'centre_distance_m': scene.centre_distance_m,
        'reprojection_gate_px': 2.0, 'filter': 'none'}
    data.update(entries)
    path = folder / 'pose.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


def test_pose_file_builds_the_estimator(tmp_path: Path,
                                        axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, renderer = axial
    config = read_pose_config(write_pose_files(tmp_path, scene))
    assert np.allclose(config.camera_pose.rotation, scene.camera_pose.rotation)
    assert np.allclose(config.camera_pose.position_m, scene.camera_pose.position_m)
    estimator = build_estimator(config)
    assert isinstance(estimator, MarkerPoseEstimator)
    pose = BoxPose(0.1, 0.03, -0.4)
    measured = estimator.measure(renderer.render(pose), 0)
    assert np.all(np.abs(angle_errors_deg(measured, pose)) < 0.5)
    filtered = build_estimator(read_pose_config(write_pose_files(
        tmp_path, scene, filter='alpha_beta', camera_pose={
            'position_m': [DISTANCE_M, 0.0, -scene.centre_distance_m],
            'look_at_m': [0.0, 0.0, -scene.centre_distance_m]})))
    assert isinstance(filtered, FilteredEstimator) and filtered.delay_frames == 0.0


def test_pose_file_refuses_unknown_keys(tmp_path: Path,
                                        axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, _ = axial
    with pytest.raises(SlungVisionError, match='gate_pixels'):
        read_pose_config(write_pose_files(tmp_path, scene, gate_pixels=3))
    with pytest.raises(SlungVisionError, match='distance'):
        read_pose_config(write_pose_files(tmp_path, scene, camera_pose={
            'view': 'axial', 'distance': 1.0}))
    with pytest.raises(SlungVisionError, match='method'):
        read_pose_config(write_pose_files(tmp_path, scene, method='sonar'))
    with pytest.raises(SlungVisionError, match='marker_layout'):
        path = write_pose_files(tmp_path, scene)
        data = yaml.safe_load(path.read_text())
        del data['marker_layout']
        path.write_text(yaml.safe_dump(data))
        read_pose_config(path)


def test_pose_file_builds_the_markerless_estimators(
        tmp_path: Path, axial: tuple[BodyScene, BodyRenderer]) -> None:
    scene, _ = axial
    planform = build_estimator(read_pose_config(write_pose_files(
        tmp_path, scene, method='planform', camera_pose={'view': 'top', 'distance_m': 1.0})))
    assert planform.yaw_ambiguity is YawAmbiguity.MODULO_HALF_TURN
    axial_width = build_estimator(read_pose_config(write_pose_files(
        tmp_path, scene, method='axial_width')))
    assert axial_width.yaw_ambiguity is YawAmbiguity.MAGNITUDE_ONLY
