"""The renderer: exact sub-pixel drawing, truth, framing and its input checks."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from vision.vision_helpers import pendulum_trace, small_geometry

from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import (
    RenderEffects,
    SceneGeometry,
    SceneRenderer,
    frame_times_s,
    read_truth_csv,
    render_frames,
    render_video,
    scene_geometry_for,
    truth_path_for,
)
from slung_vision.render.trace import check_trace, read_trace_csv
from slung_vision.video import probe_video


def coverage_centroid(coverage: np.ndarray,
                      box: tuple[int, int, int, int]) -> tuple[float, float, float]:
    """(u, v, area) of a coverage patch whose top-left pixel is (box[0], box[1])."""
    rows, cols = np.indices(coverage.shape)
    area = coverage.sum()
    return (box[0] + (coverage * cols).sum() / area, box[1] + (coverage * rows).sum() / area, area)


@pytest.mark.parametrize('angle_deg', [-37.0, -12.3, -0.4, 0.0, 3.7, 21.9, 44.0])
@pytest.mark.parametrize('pivot_u_px', [100.0, 100.37, 100.81])
def test_drawn_box_centroid_and_area_match_the_geometry(angle_deg: float,
                                                        pivot_u_px: float) -> None:
    # The coverage of the drawn box has its centroid at the box centre and its area
    # equal to width x height, at any angle and any sub-pixel position.
    geometry = SceneGeometry(width_px=200, height_px=200, pivot_u_px=pivot_u_px, pivot_v_px=10.25,
                             pixels_per_metre=200.0, centre_distance_m=0.5, box_width_m=0.15,
                             box_height_m=0.09)
    coverage, box = SceneRenderer(geometry).box_coverage(math.radians(angle_deg))
    u, v, area = coverage_centroid(coverage, box)
    true_u, true_v = geometry.centre_px(math.radians(angle_deg))
    width_px, height_px = geometry.box_size_px
    assert abs(u - true_u) < 1e-3
    assert abs(v - true_v) < 1e-3
    assert area == pytest.approx(width_px * height_px, rel=1e-4)


def test_box_corners_are_a_rectangle_about_the_centre() -> None:
    geometry = small_geometry(0.3)
    for angle in (-0.7, 0.0, 0.2, 1.1):
        corners = geometry.box_corners_px(angle)
        centre = np.array(geometry.centre_px(angle))
        assert np.allclose(corners.mean(axis=0), centre)
        sides = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
        width_px, height_px = geometry.box_size_px
        assert np.allclose(sides, [width_px, height_px, width_px, height_px])
        # The sling's far end is the pivot, its near end the middle of the top face.
        quad = geometry.sling_quad_px(angle)
        assert np.allclose(quad[:2].mean(axis=0), [geometry.pivot_u_px, geometry.pivot_v_px])
        assert np.allclose(quad[2:].mean(axis=0), corners[:2].mean(axis=0))


def test_positive_angle_is_image_right_looking_upstream_and_left_looking_downstream() -> None:
    upstream = small_geometry(0.3)
    downstream = small_geometry(0.3, image_sign=-1)
    assert upstream.centre_px(0.2)[0] > upstream.pivot_u_px
    assert downstream.centre_px(0.2)[0] < downstream.pivot_u_px


def test_default_framing_keeps_the_whole_swing_in_view() -> None:
    for amplitude in (0.05, 0.3, 0.8):
        geometry = small_geometry(amplitude)
        assert all(geometry.in_view(a) for a in np.linspace(-amplitude, amplitude, 41))


def test_leave_frame_framing_cuts_the_box_beyond_the_angle() -> None:
    geometry = small_geometry(0.5, leave_frame_rad=math.radians(15.0))
    assert geometry.in_view(math.radians(14.9)) and geometry.in_view(math.radians(-14.9))
    assert not geometry.in_view(math.radians(15.1)) and not geometry.in_view(math.radians(-15.1))


def test_truth_csv_matches_the_trace_and_the_video(tmp_path) -> None:
    t, theta = pendulum_trace(math.radians(10.0), 4.5, 1.0)
    geometry = small_geometry(math.radians(10.0))
    truth_path = render_video(tmp_path / 'a.mkv', t, theta, geometry, fps=25.0)
    assert truth_path == truth_path_for(tmp_path / 'a.mkv') == tmp_path / 'a_truth.csv'
    truth = read_truth_csv(truth_path)
    frames = frame_times_s(t, 25.0)
    assert np.array_equal(truth['frame_index'], np.arange(frames.size))
    assert np.allclose(truth['time_s'], frames - frames[0])
    assert np.allclose(truth['swing_angle_rad'], np.interp(frames, t, theta), atol=1e-7)
    u, v = geometry.centre_px(truth['swing_angle_rad'])
    assert np.allclose(truth['centroid_u_px'], u) and np.allclose(truth['centroid_v_px'], v)
    assert np.all(truth['in_view'] == 1) and np.all(truth['distractor_near'] == 0)
    info = probe_video(tmp_path / 'a.mkv')
    assert (info.width_px, info.height_px, info.fps) == (320, 240, 25.0)
    assert info.frame_count == frames.size and info.fourcc.upper() == 'FFV1'


def test_effects_change_the_frame_and_clean_frames_are_noise_free() -> None:
    t, theta = pendulum_trace(0.2, 4.5, 0.2)
    geometry = small_geometry(0.2)
    clean = [f for f, _ in render_frames(t, theta, geometry, RenderEffects(), 30.0)]
    again = [f for f, _ in render_frames(t, theta, geometry, RenderEffects(), 30.0)]
    assert all(np.array_equal(a, b) for a, b in zip(clean, again))
    # Far from the load the clean background is exactly the background grey.
    assert np.all(clean[0][200:, :40] == 200)
    noisy = next(render_frames(t, theta, geometry, RenderEffects(noise_std=5.0), 30.0))[0]
    assert 4.0 < float(np.std(noisy[200:, :40].astype(float))) < 6.0
    flickering = RenderEffects(flicker_amplitude=0.2, flicker_hz=7.0)
    flicker = [f for f, _ in render_frames(t, theta, geometry, flickering, 30.0)]
    levels = [float(f[200:, :40].mean()) for f in flicker]
    assert max(levels) - min(levels) > 20.0


def test_motion_blur_spreads_the_box_but_keeps_its_mass() -> None:
    # A fast swing: blurred and sharp frames hold the same total darkness (coverage is
    # integrated over the exposure), and the blurred one has more partly covered pixels.
    t, theta = pendulum_trace(0.6, 6.0, 0.5)
    geometry = small_geometry(0.6, sling_width_px=0.0)
    index = 4
    sharp = list(render_frames(t, theta, geometry, RenderEffects(), 30.0))[index][0]
    blurred = list(render_frames(t, theta, geometry, RenderEffects(exposure_fraction=0.8),
                                 30.0))[index][0]
    darkness = [float((200.0 - f[:, :, 0].astype(float)).sum()) for f in (sharp, blurred)]
    assert darkness[1] == pytest.approx(darkness[0], rel=5e-3)
    partial = [int(np.count_nonzero((f[:, :, 0] > 45) & (f[:, :, 0] < 195)))
               for f in (sharp, blurred)]
    assert partial[1] > 2 * partial[0]


def test_distractor_crosses_the_view_once() -> None:
    renderer = SceneRenderer(small_geometry(0.2),
                             RenderEffects(distractor=True, distractor_start_s=1.0,
                                           distractor_duration_s=2.0, distractor_size_px=30.0))
    assert renderer.distractor_centre_px(0.99) is None
    assert renderer.distractor_centre_px(3.01) is None
    start, end = renderer.distractor_centre_px(1.0), renderer.distractor_centre_px(3.0)
    assert start[0] < 0.0 and end[0] > 320.0


@pytest.mark.parametrize('time_s, angle_rad, message', [
    ([0.0, 1.0, 2.0], [0.0, 0.1, 0.2], 'at least 4'),
    ([0.0, 1.0, 1.0, 2.0], [0.0] * 4, 'strictly increasing'),
    ([0.0, 1.0, 2.0, 3.0], [0.0, math.nan, 0.0, 0.0], 'finite'),
    ([0.0, 1.0, 2.0, 3.0], [0.0, 0.1], 'same length'),
    ([0.0, 1.0, 2.0, 3.0], [0.0, 1.6, 0.0, 0.0], '90 deg'),
])
def test_bad_traces_are_refused(time_s, angle_rad, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        check_trace(np.array(time_s), np.array(angle_rad))


def test_trace_csv_errors_name_the_file(tmp_path) -> None:
    with pytest.raises(SlungVisionError, match='does not exist'):
        read_trace_csv(tmp_path / 'none.csv')
    bad = tmp_path / 'bad.csv'
    bad.write_text('t,theta\n0,0\n')
    with pytest.raises(SlungVisionError, match="no column 'time_s'"):
        read_trace_csv(bad)
    bad.write_text('time_s,swing_angle_rad\n0,zero\n')
    with pytest.raises(SlungVisionError, match='bad number'):
        read_trace_csv(bad)


@pytest.mark.parametrize('changes, message', [
    (dict(width_px=8), 'width_px'),
    (dict(pixels_per_metre=0.0), 'pixels_per_metre'),
    (dict(centre_distance_m=0.04), 'pivot would be inside the box'),
    (dict(pivot_u_px=math.inf), 'pivot_u_px'),
    (dict(image_sign=0), 'image_sign'),
])
def test_bad_geometry_is_refused(changes, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        SceneGeometry(**{**dict(box_height_m=0.1), **changes})


@pytest.mark.parametrize('changes, message', [
    (dict(noise_std=-1.0), 'noise_std'), (dict(exposure_fraction=1.5), 'exposure_fraction'),
    (dict(supersample=0), 'supersample'), (dict(load_bgr=(0.0, 0.0)), 'load_bgr'),
])
def test_bad_effects_are_refused(changes, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        RenderEffects(**changes)


def test_scene_geometry_for_refuses_a_bad_leave_angle() -> None:
    with pytest.raises(SlungVisionError, match='leave-frame angle'):
        scene_geometry_for(320, 240, 0.5, 0.1, 0.1, 0.3, leave_frame_rad=2.0)


# -- the real-footage looks (issue 24) ---------------------------------------------------

def _frames_and_truth(effects, amplitude_deg: float = 20.0, duration_s: float = 2.0):
    from slung_vision.render.planar import render_frames
    t, theta = pendulum_trace(math.radians(amplitude_deg), 4.5, duration_s)
    geometry = small_geometry(math.radians(amplitude_deg))
    pairs = list(render_frames(t, theta, geometry, effects, 30.0))
    return geometry, [f for f, _ in pairs], [row for _, row in pairs]


def test_shake_is_a_bounded_walk_from_rest_and_moves_the_whole_view() -> None:
    effects = RenderEffects(texture_std=8.0, shake_px=20.0, shake_rotation_deg=1.0, seed=2)
    geometry, frames, rows = _frames_and_truth(effects, duration_s=4.0)
    shifts = np.array([(r.camera_shift_u_px, r.camera_shift_v_px, r.camera_roll_rad)
                       for r in rows])
    assert np.all(shifts[0] == 0.0)
    assert np.all(np.abs(shifts[:, :2]) <= 20.0) and np.all(np.abs(shifts[:, 2])
                                                             <= math.radians(1.0) + 1e-12)
    assert np.max(np.abs(shifts[:, :2])) > 5.0   # it does shake
    # The background of a shaken frame is the first frame's moved by the truth's motion:
    # compare a patch far from the load after undoing the motion.
    k = int(np.argmax(np.abs(shifts[:, 0])))
    du, dv, roll = shifts[k]
    centre = np.array([0.5 * (geometry.width_px - 1), 0.5 * (geometry.height_px - 1)])
    rotation = np.array([[math.cos(roll), -math.sin(roll)], [math.sin(roll), math.cos(roll)]])
    matrix = np.hstack([rotation, (centre + np.array([du, dv]) - rotation @ centre)[:, None]])
    undone = cv2.warpAffine(frames[k], matrix, (geometry.width_px, geometry.height_px),
                            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
    patch = (slice(30, 60), slice(30, 60))     # top-left, away from the swing
    assert np.mean(np.abs(undone[patch].astype(float) - frames[0][patch])) < 3.0
    assert np.mean(np.abs(frames[k][patch].astype(float) - frames[0][patch])) > 3.0


def test_occluders_hide_the_box_and_the_truth_says_when() -> None:
    effects = RenderEffects(occluders=2, occluder_start_s=0.2, occluder_duration_s=0.8)
    _geometry, frames, rows = _frames_and_truth(effects)
    occluded = np.array([r.occluded for r in rows])
    assert 0 < np.count_nonzero(occluded) < len(rows)
    for frame, row in zip(frames, rows):
        u, v = round(row.centroid_u_px), round(row.centroid_v_px)
        seen_load = np.allclose(frame[v, u], effects.load_bgr, atol=2)
        if not row.occluded:
            assert seen_load
        # The centre may show either (a partial occlusion); a covered centre is never the load.


def test_decoys_are_in_the_load_colour_and_off_its_arc() -> None:
    effects = RenderEffects(load_bgr=(200.0, 90.0, 30.0), decoys=4, seed=3)
    geometry, frames, rows = _frames_and_truth(effects, duration_s=0.5)
    mask = np.all(np.abs(frames[0].astype(float) - effects.load_bgr) < 3, axis=2)
    count, labels = cv2.connectedComponents(mask.astype(np.uint8))
    assert count - 1 == 5   # the box and four decoys
    radius = geometry.centre_distance_m * geometry.pixels_per_metre
    for label in range(1, count):
        v, u = np.nonzero(labels == label)
        distance = math.hypot(u.mean() - geometry.pivot_u_px, v.mean() - geometry.pivot_v_px)
        is_box = math.hypot(u.mean() - rows[0].centroid_u_px, v.mean() - rows[0].centroid_v_px) < 2
        assert is_box or abs(distance - radius) > 0.75 * max(geometry.box_size_px)


def test_shadow_darkens_one_side_and_see_through_lets_the_background_show() -> None:
    effects = RenderEffects(shadow=0.5, see_through_top=0.6)
    geometry, frames, rows = _frames_and_truth(effects, duration_s=0.5)
    frame = frames[0].astype(float)
    left = frame[5, 5].mean()
    right = frame[5, geometry.width_px - 5].mean()
    assert right == pytest.approx(0.5 * left, abs=1.5)
    # Below the centre the box is opaque, above it see-through (a blend with the view).
    u, v = rows[0].centroid_u_px, rows[0].centroid_v_px
    row = rows[0]
    size = geometry.box_size_px[1]
    angle = row.swing_angle_rad
    down_v, down_u = 0.25 * size * math.cos(angle), -0.25 * size * math.sin(angle)
    below = frame[round(v + down_v), round(u + down_u)]
    above = frame[round(v - down_v), round(u - down_u)]
    assert below.mean() < above.mean() < left


def test_a_second_pendulum_swings_beside_the_first() -> None:
    effects = RenderEffects(second_pendulum_px=120.0)
    _geometry, frames, _ = _frames_and_truth(effects, amplitude_deg=10.0, duration_s=0.5)
    dark = np.all(frames[0] < 100, axis=2).astype(np.uint8)
    _count, _, stats, _ = cv2.connectedComponentsWithStats(cv2.morphologyEx(
        dark, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8)))
    assert sum(1 for s in stats[1:] if s[cv2.CC_STAT_AREA] > 500) == 2


def test_a_truth_file_from_before_the_new_looks_still_reads(tmp_path) -> None:
    path = tmp_path / 'old_truth.csv'
    path.write_text('frame_index,time_s,swing_angle_rad,centroid_u_px,centroid_v_px,in_view,'
                    'distractor_near\n0,0.0,0.1,10.0,20.0,1,0\n')
    truth = read_truth_csv(path)
    assert truth['occluded'].tolist() == [0] and truth['camera_roll_rad'].tolist() == [0.0]
