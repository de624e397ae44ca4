"""The tracker against rendered videos with known truth.

Videos: 320x240 px, 30 fps, FFV1 in .mkv (lossless) unless a test names MJPG (.avi,
quality 95). The swing is the exact nonlinear pendulum (scipy's elliptic functions)
or slung_sim's simulation of a case.
"""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest
from vision.vision_helpers import (
    BOX_HEIGHT_M,
    BOX_WIDTH_M,
    CENTRE_DISTANCE_M,
    pendulum_trace,
    render_and_track,
    small_geometry,
    track,
)

from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import (
    RenderEffects,
    SceneRenderer,
    read_truth_csv,
    render_video,
    scene_geometry_for,
)
from slung_vision.tracking import (
    BackgroundDetection,
    FrameTracker,
    HsvDetection,
    TemplateDetection,
    ThresholdDetection,
    TrackerConfig,
)
from slung_vision.video import iter_frames, learn_background

AMPLITUDE_RAD = math.radians(20.0)
OMEGA0_RAD_S = 4.5
DURATION_S = 8.0


@pytest.fixture(scope='module')
def swing():
    return pendulum_trace(AMPLITUDE_RAD, OMEGA0_RAD_S, DURATION_S)


@pytest.fixture(scope='module')
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp('tracking')


@pytest.mark.parametrize('suffix', ['.mkv', '.avi'])
def test_clean_video_rms_error_below_0p3_deg(workdir, swing, suffix) -> None:
    run = render_and_track(workdir, f'clean{suffix[1:]}', *swing, small_geometry(AMPLITUDE_RAD),
                           suffix=suffix)
    assert np.all(run.tracked), 'no frame of a clean video may be lost'
    assert run.rms_error_deg() < 0.3
    # The sub-pixel centroid itself: well below a tenth of a pixel.
    centroid_error = np.hypot(run.u_px - run.truth['centroid_u_px'],
                              run.v_px - run.truth['centroid_v_px'])
    assert np.sqrt(np.mean(centroid_error ** 2)) < 0.1
    assert np.all((run.confidence > 0.5) & (run.confidence <= 1.0))
    assert np.allclose(run.time_s, run.truth['time_s'], atol=1e-3)


def test_noisy_blurred_flickering_cluttered_video_rms_error_below_1_deg(workdir, swing) -> None:
    effects = RenderEffects(noise_std=6.0, exposure_fraction=0.5, flicker_amplitude=0.1,
                            flicker_hz=7.3, clutter_count=25, seed=3)
    run = render_and_track(workdir, 'noisy', *swing, small_geometry(AMPLITUDE_RAD), effects)
    assert np.all(run.tracked)
    assert run.rms_error_deg() < 1.0


def test_vga_video_measured_from_candidates_found_on_every_4th_pixel(workdir) -> None:
    # The benchmark's 640x480 MJPG video (noise, motion blur, clutter, a 2 px sling): the
    # load is about 110 px, so candidates are found on every 4th pixel (every 2nd in the
    # 320x240 videos) and measured at full size on their own sub-window.
    geometry = scene_geometry_for(640, 480, CENTRE_DISTANCE_M, BOX_WIDTH_M, BOX_HEIGHT_M,
                                  AMPLITUDE_RAD, sling_width_px=2.0)
    effects = RenderEffects(noise_std=4.0, exposure_fraction=0.5, clutter_count=20, seed=1)
    run = render_and_track(workdir, 'vga', *pendulum_trace(AMPLITUDE_RAD, OMEGA0_RAD_S, 3.0),
                           geometry, effects, suffix='.avi')
    assert np.all(run.tracked)
    assert run.rms_error_deg() < 0.3
    centroid_error = np.hypot(run.u_px - run.truth['centroid_u_px'],
                              run.v_px - run.truth['centroid_v_px'])
    assert np.sqrt(np.mean(centroid_error ** 2)) < 0.5


def test_sling_does_not_bias_the_centroid(workdir, swing) -> None:
    # The opening removes the sling before the blob is measured; without it the sling
    # is part of the blob and pulls the centroid toward the pivot.
    geometry = small_geometry(AMPLITUDE_RAD, sling_width_px=2.0)
    run = render_and_track(workdir, 'sling', *swing, geometry)
    truth_radius = np.hypot(run.truth['centroid_u_px'] - geometry.pivot_u_px,
                            run.truth['centroid_v_px'] - geometry.pivot_v_px)
    radius = np.hypot(run.u_px - geometry.pivot_u_px, run.v_px - geometry.pivot_v_px)
    assert abs(np.mean(radius - truth_radius)) < 0.05
    unopened = track(run.video, TrackerConfig(pivot_u_px=geometry.pivot_u_px,
                                              pivot_v_px=geometry.pivot_v_px, opening_px=0))
    biased = np.hypot(unopened['centroid_u_px'] - geometry.pivot_u_px,
                      unopened['centroid_v_px'] - geometry.pivot_v_px)
    # (Without the opening the blob's area swings with the sling's share, and many
    # frames fail the area gate; those tracked are pulled toward the pivot.)
    assert np.count_nonzero(np.isfinite(biased)) > 0
    assert np.nanmean(biased - truth_radius) < -0.3


def test_frames_out_of_view_are_lost_and_the_track_is_reacquired(workdir, swing) -> None:
    t, _ = swing
    _, theta = pendulum_trace(math.radians(28.0), OMEGA0_RAD_S, DURATION_S)
    geometry = small_geometry(math.radians(28.0), leave_frame_rad=math.radians(18.0))
    run = render_and_track(workdir, 'leaving', t, theta, geometry)
    out_of_view = run.truth['in_view'] == 0
    assert 20 < np.count_nonzero(out_of_view) < out_of_view.size - 100
    assert not np.any(run.tracked[out_of_view]), 'a frame with the box cut by the edge was tracked'
    assert np.all(np.isnan(run.u_px[out_of_view])) and np.all(run.confidence[out_of_view] == 0.0)
    # Frames whose box is clear of the edges by a few pixels are all tracked again.
    corners = np.array([geometry.box_corners_px(a) for a in run.truth['swing_angle_rad']])
    clearance = np.minimum(corners[:, :, 0].min(axis=1),
                           geometry.width_px - 1 - corners[:, :, 0].max(axis=1))
    assert np.all(run.tracked[clearance > 5.0])
    reacquisitions = np.count_nonzero(~run.tracked[:-1] & run.tracked[1:])
    assert reacquisitions >= 8
    assert run.rms_error_deg() < 0.3


def test_a_distractor_is_never_taken_for_the_load(workdir, swing) -> None:
    geometry = small_geometry(AMPLITUDE_RAD)
    effects = RenderEffects(distractor=True, distractor_start_s=1.0, distractor_duration_s=3.0,
                            distractor_size_px=geometry.box_size_px[0] * 1.2)
    run = render_and_track(workdir, 'distractor', *swing, geometry, effects)
    near = run.truth['distractor_near'] == 1
    assert np.count_nonzero(near) > 0
    # Honest: every angle given is right; frames are lost only where the distractor
    # touches the load.
    assert np.max(np.abs(run.angle_error_deg[run.tracked])) < 0.3
    assert np.all(run.tracked[~near])
    assert run.rms_error_deg() < 0.3


def test_tracked_frequency_matches_the_simulation_within_0p5_percent(workdir) -> None:
    from slung_sim.physics import analysis, cases, presets
    from slung_sim.physics.pendulum import integrate
    base = presets.ExperimentConfig.from_parameters({}).replace(duration_s=12.0)
    trajectory = integrate.simulate(cases.case_config(1, base))
    assert trajectory.ok
    amplitude = float(np.max(np.abs(trajectory.swing_angle_rad)))
    geometry = small_geometry(amplitude, centre_distance_m=base.centre_distance_m,
                              box_width_m=base.box_width_m, box_height_m=base.box_height_m)
    run = render_and_track(workdir, 'case1', trajectory.time_s, trajectory.swing_angle_rad,
                           geometry, RenderEffects(noise_std=4.0, exposure_fraction=0.5))
    assert np.all(run.tracked)
    simulated = analysis.dominant_frequency_rad_s(trajectory.time_s, trajectory.swing_angle_rad)
    tracked = analysis.dominant_frequency_rad_s(run.time_s, run.angle_rad)
    assert tracked == pytest.approx(simulated, rel=5e-3)


def test_camera_looking_downstream_with_angle_sign_minus_one(workdir, swing) -> None:
    geometry = small_geometry(AMPLITUDE_RAD, image_sign=-1)
    run = render_and_track(workdir, 'downstream', *swing, geometry, angle_sign=-1)
    assert run.rms_error_deg() < 0.3


def test_bright_load_on_dark_background(workdir, swing) -> None:
    effects = RenderEffects(background_grey=35.0, load_bgr=(225.0, 225.0, 225.0),
                            sling_bgr=(200.0, 200.0, 200.0), noise_std=3.0)
    run = render_and_track(workdir, 'bright', *swing, small_geometry(AMPLITUDE_RAD), effects,
                           detection=ThresholdDetection(polarity='bright'))
    assert np.all(run.tracked) and run.rms_error_deg() < 0.3


def test_fixed_threshold(workdir, swing) -> None:
    run = render_and_track(workdir, 'fixed', *swing, small_geometry(AMPLITUDE_RAD),
                           detection=ThresholdDetection(method='fixed', level=120.0))
    assert np.all(run.tracked) and run.rms_error_deg() < 0.3


def test_hsv_colour_range_on_a_grey_cluttered_background(workdir, swing) -> None:
    # An orange box among grey clutter: only its colour sets it apart.
    effects = RenderEffects(load_bgr=(30.0, 120.0, 230.0), clutter_count=20, noise_std=3.0, seed=5)
    run = render_and_track(workdir, 'hsv', *swing, small_geometry(AMPLITUDE_RAD), effects,
                           detection=HsvDetection(lower=(5, 120, 80), upper=(25, 255, 255)))
    assert np.all(run.tracked) and run.rms_error_deg() < 0.3


def test_hsv_range_wrapping_through_red(workdir, swing) -> None:
    effects = RenderEffects(load_bgr=(40.0, 20.0, 210.0))
    run = render_and_track(workdir, 'hsvred', *swing, small_geometry(AMPLITUDE_RAD), effects,
                           detection=HsvDetection(lower=(170, 120, 80), upper=(10, 255, 255)))
    assert np.all(run.tracked) and run.rms_error_deg() < 0.3


def test_background_subtraction_against_a_given_empty_view(workdir, swing) -> None:
    geometry = small_geometry(AMPLITUDE_RAD)
    effects = RenderEffects(clutter_count=30, seed=7)
    empty = workdir / 'empty_view.png'
    background = SceneRenderer(geometry, effects).background
    cv2.imwrite(str(empty), np.clip(background + 0.5, 0, 255).astype(np.uint8))
    run = render_and_track(workdir, 'bgstatic', *swing, geometry, effects,
                           detection=BackgroundDetection(background_path=str(empty)))
    assert np.all(run.tracked) and run.rms_error_deg() < 0.3


def test_a_narrow_swing_leaves_a_ghost_in_the_median_but_not_in_the_dark_percentile(
        workdir) -> None:
    # +-20 deg carries the box (57 px) 55 px to either side: near x = +-28 px it covers
    # a pixel about half of the time, and the median there is the load's grey.
    amplitude = math.radians(20.0)
    trace = pendulum_trace(amplitude, OMEGA0_RAD_S, 6.0)
    geometry = small_geometry(amplitude)
    effects = RenderEffects(noise_std=0.0, seed=7)
    video = workdir / 'ghost.mkv'
    render_video(video, *trace, geometry, effects)
    true_grey = cv2.cvtColor(np.clip(SceneRenderer(geometry, effects).background + 0.5,
                                     0, 255).astype(np.uint8), cv2.COLOR_BGR2GRAY)
    dark = BackgroundDetection(background_image=true_grey, load_polarity='dark')
    median = learn_background(video, 60)
    percentile = learn_background(video, 60, percentile=dark.empty_view_percentile)
    # The sling crosses the pivot's column in every frame: leave that column out.
    away = np.abs(np.arange(geometry.width_px) - geometry.pivot_u_px) > 3
    assert np.max(np.abs(median.astype(int) - true_grey)[:, away]) > 40
    assert np.max(np.abs(percentile.astype(int) - true_grey)[:, away]) <= 3
    with pytest.raises(SlungVisionError, match='load_polarity'):
        BackgroundDetection(load_polarity='darker')


def test_background_learned_as_the_median_of_the_video(workdir) -> None:
    # The median sees the empty view where the load covers a pixel in fewer than half of
    # the frames: a swing of 35 deg carries the box (0.17 m) 0.27 m to either side.
    amplitude = math.radians(35.0)
    trace = pendulum_trace(amplitude, OMEGA0_RAD_S, DURATION_S)
    geometry = small_geometry(amplitude)
    effects = RenderEffects(clutter_count=30, noise_std=2.0, seed=7)
    video = workdir / 'bglearned.mkv'
    truth = read_truth_csv(render_video(video, *trace, geometry, effects))
    learned = learn_background(video, 60)
    true_background = np.clip(SceneRenderer(geometry, effects).background + 0.5,
                              0, 255).astype(np.uint8)
    true_grey = cv2.cvtColor(true_background, cv2.COLOR_BGR2GRAY)
    assert np.percentile(np.abs(learned.astype(int) - true_grey), 99) <= 3
    result = track(video, TrackerConfig(detection=BackgroundDetection(background_image=learned),
                                        pivot_u_px=geometry.pivot_u_px,
                                        pivot_v_px=geometry.pivot_v_px))
    assert np.all(np.isfinite(result['swing_angle_rad']))
    error = np.degrees(result['swing_angle_rad'] - truth['swing_angle_rad'])
    assert np.sqrt(np.mean(error ** 2)) < 0.3


def test_template_match(workdir) -> None:
    t, theta = pendulum_trace(math.radians(8.0), OMEGA0_RAD_S, 4.0)
    geometry = small_geometry(math.radians(8.0))
    video = workdir / 'template.mkv'
    render_video(video, t, theta, geometry)
    # A template of the box hanging at rest, centred on the box.
    renderer = SceneRenderer(geometry)
    frame = renderer.render(lambda times: np.zeros_like(times), 0.0, 1.0 / 30.0)
    u, v = geometry.centre_px(0.0)
    half = int(geometry.box_size_px[0] / 2) + 6
    template = workdir / 'template.png'
    cv2.imwrite(str(template), frame[round(v) - half:round(v) + half + 1,
                                     round(u) - half:round(u) + half + 1])
    result = track(video, TrackerConfig(detection=TemplateDetection(str(template)),
                                        pivot_u_px=geometry.pivot_u_px + (round(u) - u),
                                        pivot_v_px=geometry.pivot_v_px + (round(v) - v)))
    assert np.all(result['confidence'] > 0.6)
    truth = np.interp(result['time_s'], t, theta)
    error = np.degrees(result['swing_angle_rad'] - truth)
    assert np.sqrt(np.mean(error ** 2)) < 0.3


def test_region_of_interest_keeps_out_a_darker_object(workdir, swing) -> None:
    # A box-sized object darker than the load sits in the top-left corner: without a
    # region of interest the tracker acquires it (strongest contrast); with one it
    # follows the load.
    geometry = small_geometry(AMPLITUDE_RAD)
    video = workdir / 'roi_source.mkv'
    render_video(video, swing[0][:3001], swing[1][:3001], geometry)
    size = int(0.6 * geometry.box_size_px[0])
    frames = []
    for frame in iter_frames(video):
        image = frame.image.copy()
        image[4:4 + size, 4:4 + size] = 5
        frames.append(image)
    config = TrackerConfig(pivot_u_px=geometry.pivot_u_px, pivot_v_px=geometry.pivot_v_px)
    truth_u, _ = geometry.centre_px(np.interp(np.arange(len(frames)) / 30.0, swing[0], swing[1]))
    whole = FrameTracker(config)
    fooled = [whole.analyse(image).centroid_u_px for image in frames]
    assert abs(fooled[0] - (4 + (size - 1) / 2)) < 1.0
    roi = (size + 10, 0, 320 - size - 10, 240)
    assert geometry.box_corners_px(-AMPLITUDE_RAD)[:, 0].min() > roi[0] + 5
    inside = FrameTracker(replace(config, roi=roi))
    tracked = np.array([inside.analyse(image).centroid_u_px for image in frames])
    assert np.max(np.abs(tracked - truth_u)) < 0.1


def test_nothing_to_track_is_lost_not_invented() -> None:
    tracker = FrameTracker(TrackerConfig(pivot_u_px=160.0, pivot_v_px=10.0))
    blank = np.full((240, 320, 3), 200, np.uint8)
    noise = np.random.default_rng(0).normal(128, 20, (240, 320, 3)).clip(0, 255).astype(np.uint8)
    for index, frame in enumerate([blank, noise, blank]):
        measurement = tracker.analyse(frame, index, index / 30.0)
        assert measurement.lost and measurement.confidence == 0.0
        assert math.isnan(measurement.swing_angle_rad) and math.isnan(measurement.centroid_u_px)
        assert measurement.frame_index == index and measurement.time_s == index / 30.0


def test_unknown_pivot_gives_centroids_but_no_angle(workdir, swing) -> None:
    geometry = small_geometry(AMPLITUDE_RAD)
    video = workdir / 'nopivot.mkv'
    render_video(video, *swing, geometry)
    result = track(video, TrackerConfig())
    assert np.all(np.isfinite(result['centroid_u_px']))
    assert np.all(np.isnan(result['swing_angle_rad']))


def test_side_view_gives_the_trailing_angle(workdir) -> None:
    t = np.linspace(0.0, 2.0, 201)
    phi = np.full_like(t, math.radians(9.0))
    geometry = small_geometry(math.radians(9.0))
    video = workdir / 'side.mkv'
    render_video(video, t, phi, geometry)
    result = track(video, TrackerConfig(pivot_u_px=geometry.pivot_u_px,
                                            pivot_v_px=geometry.pivot_v_px, camera_view='side'))
    assert np.all(np.isnan(result['swing_angle_rad']))
    assert np.degrees(result['trailing_angle_rad']) == pytest.approx(9.0, abs=0.05)


def test_frame_checks() -> None:
    tracker = FrameTracker(TrackerConfig(pivot_u_px=1.0, pivot_v_px=1.0))
    tracker.analyse(np.zeros((40, 50, 3), np.uint8))
    with pytest.raises(SlungVisionError, match='differs from the first frame'):
        tracker.analyse(np.zeros((41, 50, 3), np.uint8))
    with pytest.raises(SlungVisionError, match='uint8 image'):
        tracker.analyse(np.zeros((40, 50, 3), np.float32))
    # A grey frame is accepted.
    assert tracker.analyse(np.zeros((40, 50), np.uint8)).lost
    roi_tracker = FrameTracker(TrackerConfig(roi=(10, 10, 100, 100)))
    with pytest.raises(SlungVisionError, match='reaches outside'):
        roi_tracker.analyse(np.zeros((40, 50, 3), np.uint8))


@pytest.mark.parametrize('make, message', [
    (lambda: TrackerConfig(pivot_u_px=1.0), 'give both'),
    (lambda: TrackerConfig(roi=(0, 0, 10)), 'roi'),
    (lambda: TrackerConfig(roi=(0, 0, 0, 10)), 'roi'),
    (lambda: TrackerConfig(camera_view='top'), 'camera_view'),
    (lambda: TrackerConfig(angle_sign=2), 'angle_sign'),
    (lambda: TrackerConfig(min_area_px=0.0), 'min_area_px'),
    (lambda: TrackerConfig(min_area_px=50.0, max_area_px=10.0), 'max_area_px'),
    (lambda: TrackerConfig(min_confidence=1.5), 'min_confidence'),
    (lambda: TrackerConfig(area_tolerance=math.nan), 'area_tolerance'),
    (lambda: ThresholdDetection(method='adaptive'), 'method'),
    (lambda: ThresholdDetection(polarity='grey'), 'polarity'),
    (lambda: ThresholdDetection(level=300.0), 'level'),
    (lambda: HsvDetection(lower=(0, 0), upper=(10, 255, 255)), '3 values'),
    (lambda: HsvDetection(lower=(0, 0, 0), upper=(200, 255, 255)), 'hue'),
    (lambda: HsvDetection(lower=(0, 200, 0), upper=(10, 100, 255)), 'above'),
    (lambda: BackgroundDetection(difference_threshold=0.0), 'difference_threshold'),
    (lambda: BackgroundDetection(background_image=np.zeros((4, 4, 3), np.uint8)), 'grey'),
    (lambda: TemplateDetection(''), 'template_path'),
    (lambda: TemplateDetection('x.png', min_score=0.0), 'min_score'),
])
def test_bad_configuration_is_refused(make, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        make()


def test_missing_template_or_background_image(tmp_path) -> None:
    with pytest.raises(SlungVisionError, match=r'template image .* does not exist'):
        FrameTracker(TrackerConfig(detection=TemplateDetection(str(tmp_path / 'none.png'))))
    junk = tmp_path / 'junk.png'
    junk.write_bytes(b'not an image')
    with pytest.raises(SlungVisionError, match='cannot be read as an image'):
        FrameTracker(TrackerConfig(detection=BackgroundDetection(background_path=str(junk))))
    with pytest.raises(SlungVisionError, match='needs background_path'):
        FrameTracker(TrackerConfig(detection=BackgroundDetection()))


def test_iterated_video_and_tracker_agree_with_frame_by_frame_calls(workdir, swing) -> None:
    geometry = small_geometry(AMPLITUDE_RAD)
    video = workdir / 'twice.mkv'
    render_video(video, swing[0][:1000], swing[1][:1000], geometry)
    config = TrackerConfig(pivot_u_px=geometry.pivot_u_px, pivot_v_px=geometry.pivot_v_px)
    first = track(video, config)
    tracker = FrameTracker(config)
    second = [tracker.analyse(f.image, f.index, f.time_s) for f in iter_frames(video, prefetch=2)]
    assert np.array_equal(first['swing_angle_rad'], [m.swing_angle_rad for m in second])
