"""The 3-D body renderer against exact ground truth: geometry, markers, shading,
distortion, the truth files, the free-yaw trace and the seeded effects."""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest

from slung_vision.camera.camera_file import read_camera_file
from slung_vision.camera.model import (
    CameraIntrinsics,
    CameraPose,
    TunnelView,
    project_points,
    view_pose,
)
from slung_vision.errors import SlungVisionError
from slung_vision.pose.kinematics import BoxPose
from slung_vision.pose.layout import FACE_AXES, read_layout
from slung_vision.render.body import PAINT_ALBEDO, BodyRenderer, BodyScene
from slung_vision.render.body_video import read_body_truth_csv, render_body_video
from slung_vision.render.effects3d import BodyEffects, EffectsRenderer, exposure_times_s
from slung_vision.render.pose_trace import (
    PoseTrace,
    check_pose_trace,
    free_yaw_trace,
    read_pose_trace,
    write_pose_trace,
)
from slung_vision.tools.render_body_cli import default_markers_path, main
from slung_vision.video import iter_frames

LAYOUT_PATH = Path(default_markers_path())
LAYOUT = read_layout(LAYOUT_PATH)


def plain_scene(view: TunnelView, width: int = 320, height: int = 240,
                distance_m: float = 0.6, **options: object) -> BodyScene:
    """The CONEX, no markers, no sling, an ideal 60 deg camera."""
    options.setdefault('sling_width_m', 0.0)
    return BodyScene.conex(view, width, height, 60.0, distance_m, None, **options)


def coverage(grey: np.ndarray, face_grey: float, background: float) -> np.ndarray:
    """Fraction of each pixel the (single, flat) face covers."""
    return (grey - background) / (face_grey - background)


@pytest.mark.parametrize('view', [TunnelView.AXIAL, TunnelView.SIDE, TunnelView.TOP])
@pytest.mark.parametrize('k1', [0.0, -0.2])
def test_silhouette_centroid_is_the_projected_box_centre(view, k1):
    # Face-on, centred principal point: the one visible face is symmetric about the
    # projected centre, radial distortion keeps that symmetry.
    scene = plain_scene(view)
    if k1:
        scene = replace(scene, intrinsics=replace(scene.intrinsics,
                                                  distortion=(k1, 0.0, 0.0, 0.0, 0.0)))
    renderer = BodyRenderer(scene)
    pose = BoxPose(0.0, 0.0, 0.0)
    grey = renderer.render_grey(pose)
    h, w = grey.shape
    cover = coverage(grey, grey[h // 2, w // 2], scene.background_grey)
    rows, cols = np.indices(cover.shape)
    u = float((cover * cols).sum() / cover.sum())
    v = float((cover * rows).sum() / cover.sum())
    centre = renderer.box_centre_px(pose)
    assert centre == pytest.approx((scene.intrinsics.cx_px, scene.intrinsics.cy_px), abs=1e-9)
    assert abs(u - centre[0]) < 0.1 and abs(v - centre[1]) < 0.1, (u, v, centre)


def test_an_edge_is_drawn_where_the_camera_model_puts_it_to_the_supersampling():
    # Axial view face-on: the front face's left edge (y = -w/2) is a straight vertical
    # line; its position in each row from the coverage is exact to 1 / (2 s^2) px.
    scene = plain_scene(TunnelView.AXIAL, supersample=4)
    renderer = BodyRenderer(scene)
    grey = renderer.render_grey(BoxPose(0.0, 0.0, 0.0))
    h, w = grey.shape
    cover = coverage(grey, grey[h // 2, w // 2], scene.background_grey)
    half = scene.half_size_m
    edge = project_points(np.array([[half[0], -half[1], -scene.centre_distance_m]]),
                          scene.intrinsics, scene.camera_pose)[0, 0]
    right = math.floor(edge) + 3
    measured = right - 0.5 - cover[h // 2 - 5:h // 2 + 5, right - 8:right].sum(axis=1)
    np.testing.assert_allclose(measured, edge, atol=1.0 / 32 + 1e-9)


def test_distortion_curves_a_straight_edge_as_project_points_says():
    k1 = -0.3
    scene = plain_scene(TunnelView.AXIAL, distance_m=0.45, supersample=4)
    scene = replace(scene, intrinsics=replace(scene.intrinsics,
                                              distortion=(k1, 0.0, 0.0, 0.0, 0.0)))
    renderer = BodyRenderer(scene)
    grey = renderer.render_grey(BoxPose(0.0, 0.0, 0.0))
    h, w = grey.shape
    cover = coverage(grey, grey[h // 2, w // 2], scene.background_grey)
    half = scene.half_size_m
    z = np.linspace(-half[2], half[2], 2001) - scene.centre_distance_m
    edge_3d = np.column_stack([np.full_like(z, half[0]), np.full_like(z, -half[1]), z])
    curve = project_points(edge_3d, scene.intrinsics, scene.camera_pose)
    order = np.argsort(curve[:, 1])
    rows = np.arange(math.ceil(curve[:, 1].min()) + 3, math.floor(curve[:, 1].max()) - 2)
    truth_u = np.interp(rows, curve[order, 1], curve[order, 0])
    # The edge really is curved: its middle bows out of the chord by more than a pixel.
    chord = np.interp(rows, [rows[0], rows[-1]], [truth_u[0], truth_u[-1]])
    assert np.max(np.abs(truth_u - chord)) > 1.0
    right = math.floor(truth_u.max()) + 3
    left = math.floor(truth_u.min()) - 3
    measured = right - 0.5 - cover[rows, left:right].sum(axis=1)
    # Within a row the curved edge is nearly straight: exact to the supersampling.
    np.testing.assert_allclose(measured, truth_u, atol=0.05)


def test_markers_are_detected_where_their_corners_project():
    # Markers seen within 60 deg of face-on (an edge-on marker's detected corners are
    # the detector's problem, and the pose estimator drops them).
    parameters = cv2.aruco.DetectorParameters()
    parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    parameters.cornerRefinementWinSize = 3
    parameters.cornerRefinementMinAccuracy = 0.001
    parameters.cornerRefinementMaxIterations = 100
    detector = cv2.aruco.ArucoDetector(LAYOUT.aruco_dictionary(), parameters)
    checked = []
    for view, pose in ((TunnelView.AXIAL, BoxPose(0.05, 0.02, 0.3)),
                       (TunnelView.AXIAL, BoxPose(-0.1, 0.0, -0.7)),
                       (TunnelView.SIDE, BoxPose(0.1, 0.05, 0.2)),
                       (TunnelView.SIDE, BoxPose(-0.05, 0.1, -0.4)),
                       (TunnelView.BOTTOM, BoxPose(0.05, 0.0, 0.5))):
        # 320 x 240 at 30 deg: the pixel scale of 640 x 480 at 60 deg, a quarter the rays.
        scene = BodyScene.conex(view, 320, 240, 30.0, 0.8, LAYOUT, supersample=4)
        renderer = BodyRenderer(scene)
        corners, ids, _ = detector.detectMarkers(renderer.render(pose))
        assert ids is not None
        rotation, centre = renderer.box_rotation_centre(pose)
        assert set(ids.ravel().tolist()) <= set(renderer.visible_marker_ids(pose))
        for found, marker_id in zip(corners, ids.ravel()):
            marker = LAYOUT.marker(int(marker_id))
            points = LAYOUT.corners_body_m(marker) @ rotation.T + centre
            normal = rotation @ LAYOUT.face_normal_body(marker.face)
            sight = scene.camera_pose.position_m - points.mean(axis=0)
            if normal @ sight < math.cos(math.radians(60.0)) * np.linalg.norm(sight):
                continue
            truth = project_points(points, scene.intrinsics, scene.camera_pose)
            error = np.abs(found.reshape(4, 2) - truth).max()
            assert error < 0.3, (view, marker_id, error)
            checked.append(int(marker_id))
    assert len(checked) >= 6 and {0, 2, 3, 4} <= set(checked)


@pytest.mark.parametrize('view, pose', [(TunnelView.AXIAL, BoxPose(0.1, 0.3, 0.5)),
                                        (TunnelView.SIDE, BoxPose(-0.2, 0.1, -0.9)),
                                        (TunnelView.TOP, BoxPose(0.05, 0.05, 1.2))])
def test_an_oblique_silhouette_is_the_hull_of_the_projected_corners(view, pose):
    # Nearly all ambient light: every face has the same grey, so grey is coverage. No
    # distortion: the silhouette is the convex hull of the 8 projected corners.
    scene = plain_scene(view, supersample=4, ambient=1.0 - 1e-9, fill_fraction=0.0)
    renderer = BodyRenderer(scene)
    grey = renderer.render_grey(pose)
    face = 255.0 * PAINT_ALBEDO
    cover = coverage(grey, face, scene.background_grey)
    rotation, centre = renderer.box_rotation_centre(pose)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    corners = (signs * scene.half_size_m) @ rotation.T + centre
    image = project_points(corners, scene.intrinsics, scene.camera_pose)
    order = cv2.convexHull(image.astype(np.float32).reshape(-1, 1, 2), returnPoints=False)
    hull = image[order.ravel()]
    x, y = hull[:, 0], hull[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = 0.5 * cross.sum()
    hull_u = ((x + np.roll(x, -1)) * cross).sum() / (6.0 * area)
    hull_v = ((y + np.roll(y, -1)) * cross).sum() / (6.0 * area)
    perimeter = float(np.linalg.norm(hull - np.roll(hull, -1, axis=0), axis=1).sum())
    rows, cols = np.indices(cover.shape)
    # Each boundary pixel's sampled coverage is off by at most 1 / s^2 of a pixel (s = 4)
    # per crossing, errors of both signs: a bound, and the centroid far inside it.
    assert abs(cover.sum() - abs(area)) < perimeter / 16.0
    assert abs((cover * cols).sum() / cover.sum() - hull_u) < 0.02
    assert abs((cover * rows).sum() / cover.sum() - hull_v) < 0.02


def test_each_visible_face_has_its_own_grey_from_the_lambert_shading():
    scene = plain_scene(TunnelView.AXIAL)
    renderer = BodyRenderer(scene)
    pose = BoxPose(0.1, 0.3, 0.5)
    image = renderer.render_grey(pose)
    rotation, centre = renderer.box_rotation_centre(pose)
    expected = []
    for normal, _, _ in FACE_AXES.values():
        n_body = np.asarray(normal, dtype=float)
        n_tunnel = rotation @ n_body
        face_centre = centre + rotation @ (n_body * scene.half_size_m)
        if n_tunnel @ (scene.camera_pose.position_m - face_centre) > 0.0:
            expected.append(255.0 * PAINT_ALBEDO * float(renderer.face_grey(n_tunnel[None])[0]))
    assert len(expected) == 3
    assert min(abs(a - b) for i, a in enumerate(expected) for b in expected[i + 1:]) > 4.0
    # Interior pixels (all 3x3 neighbours equal) other than the background.
    flat = (cv2.dilate(image, np.ones((3, 3))) == cv2.erode(image, np.ones((3, 3))))
    values = np.unique(np.round(image[flat & (image != scene.background_grey)], 6))
    np.testing.assert_allclose(np.sort(values), np.sort(expected), atol=1e-6)


def test_the_sling_is_drawn_dark_between_the_pivot_and_the_box():
    scene = plain_scene(TunnelView.SIDE, distance_m=0.8, sling_width_m=0.006)
    renderer = BodyRenderer(scene)
    grey = renderer.render_grey(BoxPose(0.0, 0.0, 0.0))
    mid = project_points(np.array([[0.0, 0.0, -0.5 * scene.centre_distance_m]]),
                         scene.intrinsics, scene.camera_pose)[0]
    u, v = round(mid[0]), round(mid[1])
    assert grey[v, u] < scene.background_grey - 20
    assert grey[v, u + 4] == scene.background_grey


def test_bad_scenes_are_refused():
    scene = plain_scene(TunnelView.AXIAL)
    with pytest.raises(SlungVisionError, match='supersample'):
        replace(scene, supersample=0)
    with pytest.raises(SlungVisionError, match='differs from the rendered box'):
        replace(scene, layout=LAYOUT, box_length_m=0.3)
    renderer = BodyRenderer(scene)
    moved = CameraPose(scene.camera_pose.rotation, scene.camera_pose.position_m + 0.1)
    with pytest.raises(SlungVisionError, match='not move it'):
        renderer.render(BoxPose(0.0, 0.0, 0.0), camera_pose=moved)


def test_pose_trace_round_trip_and_checks(tmp_path):
    times = np.linspace(0.0, 1.0, 11)
    trace = PoseTrace(times, 0.1 * np.sin(times), np.full_like(times, 0.05), np.cos(times))
    path = tmp_path / 'poses.csv'
    write_pose_trace(path, trace)
    back = read_pose_trace(path)
    for a, b in zip(trace, back):
        np.testing.assert_array_equal(a, b)
    assert back.pose_at(0.05) == pytest.approx(BoxPose(
        0.5 * (trace.roll_rad[0] + trace.roll_rad[1]), 0.05,
        0.5 * (trace.yaw_rad[0] + trace.yaw_rad[1])))
    with pytest.raises(SlungVisionError, match='strictly increasing'):
        check_pose_trace(times[::-1], *trace[1:])
    with pytest.raises(SlungVisionError, match='yaw_angle_rad must be finite'):
        check_pose_trace(times, trace.roll_rad, trace.pitch_rad,
                         np.where(times > 0.5, np.nan, 0.0))
    (tmp_path / 'bad.csv').write_text('time_s,swing_angle_rad,yaw_angle_rad\n0,0,0\n')
    with pytest.raises(SlungVisionError, match='pitch_angle_rad'):
        read_pose_trace(tmp_path / 'bad.csv')


def test_a_free_yaw_trace_moves_in_yaw_and_swing():
    trace = free_yaw_trace(3.0, 50.0, initial_swing_deg=8.0, initial_yaw_deg=25.0,
                           pitch_deg=5.0)
    np.testing.assert_allclose(trace.time_s, np.arange(151) / 50.0)
    assert trace.yaw_rad[0] == pytest.approx(math.radians(25.0))
    assert trace.roll_rad[0] == pytest.approx(math.radians(8.0))
    assert np.ptp(trace.yaw_rad) > math.radians(30.0)
    assert np.ptp(trace.roll_rad) > math.radians(10.0)
    assert trace.yaw_rad.min() < 0.0 < trace.yaw_rad.max()  # it swings through zero
    np.testing.assert_array_equal(trace.pitch_rad, math.radians(5.0))


def test_effects_are_seeded_and_reproducible():
    renderer = BodyRenderer(plain_scene(TunnelView.AXIAL, 160, 120, 0.5))
    effects = BodyEffects(exposure_fraction=0.5, blur_subframes=3, noise_std=4.0,
                          flicker_amplitude=0.1, flicker_hz=0.0, shake_deg=0.3, seed=5)

    def pose_at(t: float) -> BoxPose:
        return BoxPose(0.2 * math.sin(3.0 * t), 0.0, 0.5 * t)

    first = EffectsRenderer(renderer, effects)
    frames = [first.frame(pose_at, k, k / 30.0, 1 / 30.0) for k in range(3)]
    second = EffectsRenderer(renderer, effects)
    # Frame 2 alone, before the others: the same image (draws are seeded per frame).
    again = second.frame(pose_at, 2, 2 / 30.0, 1 / 30.0)
    np.testing.assert_array_equal(frames[2].image, again.image)
    assert frames[2].gain == again.gain
    other = EffectsRenderer(renderer, replace(effects, seed=6)).frame(pose_at, 2, 2 / 30.0,
                                                                      1 / 30.0)
    assert not np.array_equal(other.image, again.image)


def test_motion_blur_averages_the_exposure_and_noise_has_its_std():
    renderer = BodyRenderer(plain_scene(TunnelView.AXIAL, 160, 120, 0.5))

    def pose_at(t: float) -> BoxPose:
        return BoxPose(0.0, 0.0, 3.0 * t)

    blur = BodyEffects(exposure_fraction=0.6, blur_subframes=4)
    made = EffectsRenderer(renderer, blur).frame(pose_at, 0, 0.1, 0.04)
    times = exposure_times_s(0.1, 0.04, blur)
    np.testing.assert_allclose(times, 0.1 + 0.024 * (np.arange(4) + 0.5) / 4 - 0.012)
    mean = np.mean([renderer.render_grey(pose_at(t)) for t in times], axis=0)
    np.testing.assert_array_equal(made.image[:, :, 0], np.rint(mean).astype(np.uint8))
    clean = renderer.render_grey(pose_at(0.1))
    noisy = EffectsRenderer(renderer, BodyEffects(noise_std=4.0, seed=1)).frame(
        pose_at, 0, 0.1, 0.04).image[:, :, 0].astype(float)
    # Rounding adds a uniform error of variance 1/12.
    assert np.std(noisy - clean) == pytest.approx(math.sqrt(16.0 + 1.0 / 12.0), rel=0.03)


def test_video_truth_and_camera_files_round_trip(tmp_path):
    times = np.linspace(0.0, 0.3, 31)
    trace = PoseTrace(times, 0.1 * np.sin(5 * times), np.zeros_like(times), 2.0 * times)
    scene = BodyScene.conex(TunnelView.AXIAL, 160, 120, 60.0, 1.0, LAYOUT)
    files = render_body_video(tmp_path / 'run.mkv', trace, scene, fps=20.0,
                              layout_path=LAYOUT_PATH)
    assert files.truth == tmp_path / 'run_truth.csv'
    rows = read_body_truth_csv(files.truth)
    renderer = BodyRenderer(scene)
    assert [r.frame_index for r in rows] == list(range(7))
    frames = list(iter_frames(files.video))
    assert len(frames) == 7
    for row, frame in zip(rows, frames):
        pose = trace.pose_at(row.frame_index / 20.0)
        assert row.time_s == pytest.approx(row.frame_index / 20.0, abs=1e-12)
        assert (row.roll_rad, row.pitch_rad, row.yaw_rad) == tuple(pose)
        assert (row.centre_u_px, row.centre_v_px) == renderer.box_centre_px(pose)
        assert row.markers_visible == renderer.visible_marker_ids(pose)
        np.testing.assert_array_equal(frame.image, renderer.render(pose))
    assert rows[0].markers_visible == (0,)
    assert read_camera_file(files.camera_truth) == scene.intrinsics
    # The pose file tracks the render once its camera is calibrated: with the true
    # camera copied in as the calibration, it reads back as the scene.
    from slung_vision.pose.config import PoseMethod, read_pose_config
    (tmp_path / 'run_camera.yaml').write_bytes(files.camera_truth.read_bytes())
    config = read_pose_config(files.pose_file)
    assert config.method is PoseMethod.MARKERS and config.layout == LAYOUT
    assert config.intrinsics == scene.intrinsics
    assert config.centre_distance_m == scene.centre_distance_m
    np.testing.assert_allclose(config.camera_pose.rotation, scene.camera_pose.rotation,
                               atol=1e-12)
    np.testing.assert_allclose(config.camera_pose.position_m, scene.camera_pose.position_m,
                               atol=1e-12)


def test_the_cli_renders_a_free_yaw_run_with_a_camera_file(tmp_path, capsys):
    camera = tmp_path / 'camera.yaml'
    from slung_vision.camera.camera_file import write_camera_file
    intrinsics = replace(CameraIntrinsics.ideal(160, 120, 70.0),
                         distortion=(-0.1, 0.01, 0.0, 0.0, 0.0))
    write_camera_file(camera, intrinsics)
    video = tmp_path / 'out' / 'side.avi'
    status = main([str(video), '--camera-view', 'side', '--yaw', 'free', '--duration-s',
                   '0.2', '--fps', '10', '--camera-file', str(camera), '--noise-std', '2',
                   '--supersample', '1'])
    assert status == 0, capsys.readouterr().err
    assert read_camera_file(tmp_path / 'out' / 'side_camera_truth.yaml') == intrinsics
    assert 'camera_file: side_camera.yaml' in (tmp_path / 'out' / 'side_pose.yaml').read_text()
    rows = read_body_truth_csv(tmp_path / 'out' / 'side_truth.csv')
    assert len(rows) == 3 and rows[0].yaw_rad == pytest.approx(math.radians(25.0))
    assert 3 in rows[0].markers_visible
    assert main([str(video), '--camera-view', 'side', '--yaw', 'free']) == 2  # exists
    assert main([str(tmp_path / 'x.mkv'), '--camera-view', 'side']) == 2
    assert 'exactly one of --pose-trace' in capsys.readouterr().err
    assert view_pose(TunnelView.SIDE, 1.0) is not None
    assert Path(default_markers_path()).is_file()


def test_shake_turns_the_camera_and_the_truth_follows_it():
    renderer = BodyRenderer(plain_scene(TunnelView.AXIAL, 160, 120, 0.5))
    shaky = EffectsRenderer(renderer, BodyEffects(shake_deg=1.0, seed=3))
    pose = BoxPose(0.0, 0.0, 0.0)
    angles = []
    for k in range(40):
        made = shaky.frame(lambda t: pose, k, k / 30.0, 1 / 30.0)
        np.testing.assert_array_equal(made.image, renderer.render(pose, made.camera_pose))
        turn = made.camera_pose.rotation @ renderer.scene.camera_pose.rotation.T
        angles.append(math.degrees(np.linalg.norm(cv2.Rodrigues(turn)[0])))
    assert 0.1 < float(np.median(angles)) < 5.0
    # The truth centre is the projection in the shaken camera, not the nominal one.
    u, v = renderer.box_centre_px(pose, made.camera_pose)
    assert math.hypot(u - renderer.scene.intrinsics.cx_px,
                      v - renderer.scene.intrinsics.cy_px) > 0.5
