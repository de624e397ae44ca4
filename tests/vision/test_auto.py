"""detector: auto on footage nobody prepared, the static-lock guard, and the quality report.

Videos are rendered with known truth (tests/vision/vision_helpers.py).
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from vision.vision_helpers import pendulum_trace, random_scene, small_geometry, truncated_video

from slung_vision.autodetect import MIN_AUTO_SCORE
from slung_vision.errors import EXIT_FLAGGED, EXIT_REFUSED
from slung_vision.render.planar import RenderEffects, read_truth_csv, render_video
from slung_vision.session import (
    TrackingSession,
    quality_path_for,
    read_measurements_csv,
)
from slung_vision.tools import track_cli

#: Targets of issue 12, on frames where the load is fully in view.
RMS_TARGET_DEG = 0.3
LOST_TARGET_FRACTION = 0.02


def pivot_values(geometry) -> dict:
    return {'pivot_u_px': geometry.pivot_u_px, 'pivot_v_px': geometry.pivot_v_px}


#: Random renders of the target (at least 20).
RANDOM_RENDERS = 20

#: (lost, in view) frames of each random render tracked so far, by seed.
_LOST_IN_VIEW: dict[int, tuple[int, int]] = {}


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(RANDOM_RENDERS))
def test_auto_on_random_renders_meets_the_targets(tmp_path, seed) -> None:
    scene = random_scene(seed, tmp_path)
    session = TrackingSession(scene.video, pivot_values(scene.geometry))   # no detector option
    measurements = session.run()
    angle = np.array([m.swing_angle_rad for m in measurements])
    in_view = scene.truth['in_view'] == 1
    tracked = np.isfinite(angle)
    assert not np.any(tracked[~in_view]), 'a frame with the load out of view was given an angle'
    error_deg = np.degrees(angle - scene.truth['swing_angle_rad'])[tracked & in_view]
    rms = float(np.sqrt(np.mean(error_deg ** 2)))
    lost = int(np.count_nonzero(~tracked & in_view))
    _LOST_IN_VIEW[seed] = (lost, int(np.count_nonzero(in_view)))
    assert rms <= RMS_TARGET_DEG, f'{scene.load}: {session.detector_name}; rms {rms:.3f} deg'


@pytest.mark.slow
def test_auto_loses_at_most_2_percent_of_the_in_view_frames_of_the_renders() -> None:
    # Over all the renders together: a render with the load in view for 36 frames loses
    # 2.8 % with one frame (a box within 1 px of the edge, its blur beyond it).
    if len(_LOST_IN_VIEW) < RANDOM_RENDERS:
        pytest.skip('needs every random render of this module (run the whole file)')
    lost = sum(n for n, _ in _LOST_IN_VIEW.values())
    in_view = sum(n for _, n in _LOST_IN_VIEW.values())
    assert lost <= LOST_TARGET_FRACTION * in_view, f'{lost} of {in_view} in-view frames lost'


def static_lock_video(tmp_path, seed: int):
    """The issue's case: an orange box swinging +-20 deg over dark static clutter."""
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 4.0)
    geometry = small_geometry(amplitude)
    effects = RenderEffects(load_bgr=(30.0, 120.0, 230.0), sling_bgr=(45.0, 90.0, 145.0),
                            background_grey=185.0, clutter_count=30, clutter_dark=True,
                            texture_std=6.0, light_gradient=0.2, noise_std=3.0,
                            flicker_amplitude=0.04, flicker_hz=7.0, seed=seed)
    video = tmp_path / f'lock_{seed}.avi'
    truth = read_truth_csv(render_video(video, t, theta, geometry, effects, 30.0, 90))
    return video, geometry, truth


@pytest.mark.parametrize('seed', [3, 5, 11])
def test_a_track_locked_on_the_background_is_flagged(tmp_path, seed) -> None:
    video, geometry, _ = static_lock_video(tmp_path, seed)
    session = TrackingSession(video, {**pivot_values(geometry), 'detector': 'threshold',
                                      'static_window_s': 2.0})
    measurements = session.run()
    u = np.array([m.centroid_u_px for m in measurements])
    v = np.array([m.centroid_v_px for m in measurements])
    # The precondition of this case: the dark threshold holds a static patch most of the
    # time (the load swings through +-50 px).
    still = np.hypot(u - np.nanmedian(u), v - np.nanmedian(v)) < 1.0
    assert np.count_nonzero(still) >= 0.9 * np.count_nonzero(np.isfinite(u))
    report = session.report()
    assert 'static_lock' in report.flags and 'static lock' in report.static_lock
    assert all(m.confidence <= 0.1 for m, s in zip(measurements, still) if s)
    assert report.lost + report.tracked == len(measurements)


def test_auto_does_not_lock_on_the_static_clutter(tmp_path) -> None:
    video, geometry, truth = static_lock_video(tmp_path, 3)
    session = TrackingSession(video, pivot_values(geometry))
    measurements = session.run()
    angle = np.array([m.swing_angle_rad for m in measurements])
    assert 'static_lock' not in session.report().flags
    assert session.detector_name.startswith('auto: ')
    error = np.degrees(angle - truth['swing_angle_rad'])
    assert np.count_nonzero(np.isfinite(error)) >= 0.98 * error.size
    assert np.sqrt(np.nanmean(error ** 2)) <= RMS_TARGET_DEG


def test_a_load_at_rest_is_tracked_without_a_lock_alarm(tmp_path) -> None:
    t = np.linspace(0.0, 4.0, 401)
    theta = np.full_like(t, math.radians(3.0))
    geometry = small_geometry(math.radians(10.0))
    effects = RenderEffects(noise_std=3.0, clutter_count=15, texture_std=5.0, seed=2)
    video = tmp_path / 'rest.avi'
    truth = read_truth_csv(render_video(video, t, theta, geometry, effects, 30.0, 90))
    session = TrackingSession(video, {**pivot_values(geometry), 'static_window_s': 1.0})
    measurements = session.run()
    report = session.report()
    # Not a static lock; but a constant angle is said: from the track alone a load at
    # rest and a static object look alike, so the confidence proves only a steady blob.
    assert report.flags == ('constant_angle',)
    assert 'not that it is the load' in report.constant_angle
    assert 'at rest' in session.detector_reason
    angle = np.array([m.swing_angle_rad for m in measurements])
    assert np.all(np.isfinite(angle))
    assert np.max(np.abs(np.degrees(angle - truth['swing_angle_rad']))) < RMS_TARGET_DEG


def test_truncated_video_is_reported_with_both_numbers(tmp_path, capsys) -> None:
    cut, geometry = truncated_video(tmp_path)
    out = tmp_path / 'cut_tracked.csv'
    assert track_cli.main([str(cut), '--pivot-u-px', str(geometry.pivot_u_px), '--pivot-v-px',
                           str(geometry.pivot_v_px), '-o', str(out), '--no-plot']) == 0
    decoded = len(read_measurements_csv(out)['frame_index'])
    text = capsys.readouterr().out
    assert f'truncated video: {decoded} frames decoded of 301 declared' in text
    report = json.loads(quality_path_for(out).read_text())
    assert 'truncated' in report['flags'] and '301 declared' in report['truncation']
    assert not out.with_suffix('.png').exists()


def test_slung_track_writes_the_report_and_the_plot(tmp_path, capsys) -> None:
    amplitude = math.radians(25.0)
    t, theta = pendulum_trace(amplitude, 4.5, 2.0)
    geometry = small_geometry(amplitude, leave_frame_rad=math.radians(18.0))
    video = tmp_path / 'run.mkv'
    truth = read_truth_csv(render_video(video, t, theta, geometry, RenderEffects()))
    out = tmp_path / 'run_tracked.csv'
    assert track_cli.main([str(video), '--pivot-u-px', str(geometry.pivot_u_px), '--pivot-v-px',
                           str(geometry.pivot_v_px), '-o', str(out)]) == 0
    text = capsys.readouterr().out
    assert 'detector: auto: ' in text and 'confidence p5' in text
    report = json.loads(quality_path_for(out).read_text())
    lost = int(np.count_nonzero(np.isnan(read_measurements_csv(out)['swing_angle_rad'])))
    assert report['lost'] == lost and report['frames'] == truth['frame_index'].size
    assert report['tracked'] + report['lost'] == report['frames']
    assert 'frames_at_edge' in report['flags'] and report['lost_at_edge'] > 0
    assert report['detector'].startswith('auto: ') and report['detector_reason']
    assert report['pivot_residual_px'] is None
    assert 0.0 < report['confidence_percentiles']['p5'] <= report['confidence_percentiles']['p95']
    png = out.with_suffix('.png')
    assert png.stat().st_size > 10000 and png.read_bytes()[:4] == b'\x89PNG'


def test_auto_refuses_when_nothing_moves_like_a_pendulum(tmp_path, capsys) -> None:
    # The load has the background's grey (not there for any detector); a hand crosses.
    t, theta = pendulum_trace(math.radians(20.0), 4.5, 3.0)
    geometry = small_geometry(math.radians(20.0))
    effects = RenderEffects(load_bgr=(200.0, 200.0, 200.0), sling_bgr=(200.0, 200.0, 200.0),
                            noise_std=2.0, distractor=True, distractor_start_s=0.5, seed=4)
    video = tmp_path / 'empty.avi'
    render_video(video, t, theta, geometry, effects, 30.0, 90)
    out = tmp_path / 'empty_tracked.csv'
    status = track_cli.main([str(video), *pivot_options(geometry), '-o', str(out), '--no-plot'])
    err = capsys.readouterr().err.strip()
    assert status == EXIT_REFUSED
    assert err.startswith('refused: detector auto found nothing') and '\n' not in err
    assert f'below the floor {MIN_AUTO_SCORE}' in err and '--detector' in err
    assert not out.exists()


def pivot_options(geometry) -> list[str]:
    return ['--pivot-u-px', str(geometry.pivot_u_px), '--pivot-v-px', str(geometry.pivot_v_px)]


def test_many_lost_frames_raise_a_flag_and_fail_strict_mode(tmp_path, capsys) -> None:
    # The box leaves the frame beyond 18 deg of a 25 deg swing: about half the frames.
    amplitude = math.radians(25.0)
    t, theta = pendulum_trace(amplitude, 4.5, 3.0)
    geometry = small_geometry(amplitude, leave_frame_rad=math.radians(18.0))
    video = tmp_path / 'leaves.mkv'
    truth = read_truth_csv(render_video(video, t, theta, geometry, RenderEffects(noise_std=2.0)))
    out = tmp_path / 'leaves_tracked.csv'
    assert track_cli.main([str(video), *pivot_options(geometry), '-o', str(out),
                           '--no-plot']) == 0
    report = json.loads(quality_path_for(out).read_text())
    lost = report['lost']
    assert lost == np.count_nonzero(np.isnan(read_measurements_csv(out)['swing_angle_rad']))
    assert lost > 0.1 * truth['frame_index'].size
    assert 'lost_frames' in report['flags'] and f'{lost} of {report["frames"]}' in \
        report['lost_frames']
    assert 'WARNING: lost frames' in capsys.readouterr().out
    # The same outputs again, so --force (an existing result is never replaced silently).
    assert track_cli.main([str(video), *pivot_options(geometry), '-o', str(out), '--no-plot',
                           '--strict', '--force']) == EXIT_FLAGGED
    err = capsys.readouterr().err.strip()
    assert err.startswith('error: --strict') and 'lost_frames' in err
    assert out.exists()   # written before the strict verdict


def test_strict_mode_passes_a_clean_run(tmp_path) -> None:
    amplitude = math.radians(15.0)
    t, theta = pendulum_trace(amplitude, 4.5, 2.0)
    geometry = small_geometry(amplitude)
    video = tmp_path / 'clean.mkv'
    render_video(video, t, theta, geometry, RenderEffects(noise_std=2.0))
    assert track_cli.main([str(video), *pivot_options(geometry), '--no-plot', '--quiet',
                           '--strict']) == 0
