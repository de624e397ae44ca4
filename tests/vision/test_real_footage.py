"""Issue 24: the real-footage looks (shake, a second pendulum, decoys, people walking by,
a shadow over half the swing, a see-through top), one at a time and combined, tracked
by ``slung-track``'s defaults against the rendered truth; camera motion compensation;
occlusion marked, never filled in.

Targets, on frames where the load is visible (wholly in view, not covered): swing RMS
<= 0.5 deg, lost <= 2 % of the visible frames, and no frame with an error above 5 deg
reported as tracked (visible or not).
"""
from __future__ import annotations

import csv
import json
import math
from typing import Any

import numpy as np
import pytest
from vision.vision_helpers import pendulum_trace, small_geometry

from slung_vision.render.planar import RenderEffects, read_truth_csv, render_video
from slung_vision.session import TrackingSession, camera_path_for, quality_path_for
from slung_vision.tools import track_cli

RMS_TARGET_DEG = 0.5
LOST_TARGET_FRACTION = 0.02
WORST_TRACKED_DEG = 5.0

BASE: dict[str, Any] = dict(texture_std=6.0, clutter_count=10, noise_std=3.0, seed=7)
BLUE: dict[str, Any] = dict(load_bgr=(200.0, 90.0, 30.0), sling_bgr=(120.0, 80.0, 50.0),
                            background_grey=180.0)
LOOKS: dict[str, dict[str, Any]] = {
    'shake': dict(shake_px=20.0, shake_rotation_deg=1.0),
    'second_pendulum': dict(second_pendulum_px=-150.0, second_amplitude_deg=8.0),
    'decoys': dict(decoys=3, **BLUE),
    'occluders': dict(occluders=3, occluder_start_s=0.5, occluder_duration_s=1.5),
    'shadow': dict(shadow=0.5),
    'see_through_top': dict(see_through_top=0.7),
}
LOOKS['combined'] = {k: v for look in LOOKS.values() for k, v in look.items()}


def render_look(tmp_path, name: str, duration_s: float = 6.0):
    look = LOOKS[name]
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, duration_s)
    # A second pendulum needs room beside the first.
    wide = 'second_pendulum_px' in look
    geometry = small_geometry(amplitude, width_px=480 if wide else 320,
                              pivot_u_px=319.0 if wide else None)
    video = tmp_path / f'{name}.avi'
    truth = read_truth_csv(render_video(video, t, theta, geometry,
                                        RenderEffects(**{**BASE, **look}), 30.0, 90))
    return video, geometry, truth


def check_targets(measurements, truth, name: str) -> None:
    angle = np.array([m.swing_angle_rad for m in measurements])
    error = np.degrees(angle - truth['swing_angle_rad'])
    tracked = np.isfinite(angle)
    visible = (truth['in_view'] == 1) & (truth['occluded'] == 0)
    rms = float(np.sqrt(np.mean(error[tracked & visible] ** 2)))
    lost = int(np.count_nonzero(visible & ~tracked))
    worst = float(np.max(np.abs(error[tracked])))
    assert rms <= RMS_TARGET_DEG, f'{name}: rms {rms:.3f} deg where visible'
    assert lost <= LOST_TARGET_FRACTION * np.count_nonzero(visible), \
        f'{name}: {lost} of {np.count_nonzero(visible)} visible frames lost'
    assert worst <= WORST_TRACKED_DEG, f'{name}: a tracked frame is {worst:.2f} deg off'
    # Occluded frames are marked, never measured.
    occluded = np.array([m.occluded for m in measurements])
    assert not np.any(occluded & tracked)


def pivot_values(geometry) -> dict[str, float]:
    return {'pivot_u_px': geometry.pivot_u_px, 'pivot_v_px': geometry.pivot_v_px}


@pytest.mark.parametrize('name', ['shake', 'combined'])
def test_the_new_looks_meet_the_targets(tmp_path, name) -> None:
    video, geometry, truth = render_look(tmp_path, name)
    session = TrackingSession(video, pivot_values(geometry))
    check_targets(session.run(), truth, name)


@pytest.mark.slow
@pytest.mark.parametrize('name', ['second_pendulum', 'decoys', 'occluders',
                                  'shadow', 'see_through_top'])
def test_each_new_look_alone_meets_the_targets(tmp_path, name) -> None:
    video, geometry, truth = render_look(tmp_path, name)
    session = TrackingSession(video, pivot_values(geometry))
    check_targets(session.run(), truth, name)


def test_without_stabilisation_the_shake_reaches_the_angles(tmp_path) -> None:
    # The precondition of the compensation: 20 px of shake is degrees of error.
    video, geometry, truth = render_look(tmp_path, 'shake', duration_s=3.0)
    session = TrackingSession(video, {**pivot_values(geometry), 'stabilise': False})
    angle = np.array([m.swing_angle_rad for m in session.run()])
    error = np.degrees(angle - truth['swing_angle_rad'])
    assert np.nanmax(np.abs(error)) > 3.0
    assert session.report().camera_motion == ''


def test_the_camera_motion_is_reported_per_frame_and_matches_the_truth(tmp_path,
                                                                        capsys) -> None:
    video, geometry, truth = render_look(tmp_path, 'shake', duration_s=3.0)
    out = tmp_path / 'shake_tracked.csv'
    assert track_cli.main([str(video), '--pivot-u-px', str(geometry.pivot_u_px),
                           '--pivot-v-px', str(geometry.pivot_v_px), '-o', str(out),
                           '--no-plot']) == 0
    with camera_path_for(out).open() as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == truth['frame_index'].size
    assert all(row['estimated'] == '1' for row in rows)
    # The truth's shift is of the scene under a roll about the centre: the frame centre
    # moves by the shift exactly.
    shift_u = np.array([float(r['shift_u_px']) for r in rows])
    shift_v = np.array([float(r['shift_v_px']) for r in rows])
    assert np.max(np.abs(shift_u - truth['camera_shift_u_px'])) < 0.5
    assert np.max(np.abs(shift_v - truth['camera_shift_v_px'])) < 0.5
    roll = np.array([float(r['roll_rad']) for r in rows])
    assert np.max(np.abs(roll - truth['camera_roll_rad'])) < math.radians(0.1)
    report = json.loads(quality_path_for(out).read_text())
    assert 'camera motion against the first frame: up to' in report['camera_motion']
    assert 'camera_motion_failed' not in report['flags']
    assert 'camera motion against the first frame' in capsys.readouterr().out


def test_a_plain_background_leaves_the_camera_fixed_and_says_so(tmp_path) -> None:
    # No background features: the only corners are the load's, which move on their own.
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 2.0)
    geometry = small_geometry(amplitude)
    video = tmp_path / 'plain.mkv'
    truth = read_truth_csv(render_video(video, t, theta, geometry, RenderEffects(noise_std=2.0)))
    session = TrackingSession(video, pivot_values(geometry))
    angle = np.array([m.swing_angle_rad for m in session.run()])
    assert np.max(np.abs(np.degrees(angle - truth['swing_angle_rad']))) < 0.5
    assert session.report().camera_motion.startswith('camera motion not followed')
    assert session.motion_records == []


def test_a_static_lock_is_flagged_with_20_px_of_shake(tmp_path) -> None:
    # The pen on the whiteboard: a dark threshold holds a static patch while
    # the camera drifts; in the first frame's coordinates the patch does not move.
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 4.0)
    geometry = small_geometry(amplitude)
    effects = RenderEffects(load_bgr=(30.0, 120.0, 230.0), sling_bgr=(45.0, 90.0, 145.0),
                            background_grey=185.0, clutter_count=30, clutter_dark=True,
                            texture_std=6.0, light_gradient=0.2, noise_std=3.0,
                            shake_px=20.0, shake_rotation_deg=0.5, seed=3)
    video = tmp_path / 'lock_shake.avi'
    render_video(video, t, theta, geometry, effects, 30.0, 90)
    session = TrackingSession(video, {**pivot_values(geometry), 'detector': 'threshold',
                                      'static_window_s': 2.0})
    measurements = session.run()
    report = session.report()
    assert max(r.magnitude_px for r in session.motion_records) > 15.0
    assert 'static_lock' in report.flags and 'constant_angle' in report.flags
    u = np.array([m.centroid_u_px for m in measurements])
    v = np.array([m.centroid_v_px for m in measurements])
    still = np.hypot(u - np.nanmedian(u), v - np.nanmedian(v)) < 1.0
    assert all(m.confidence <= 0.1 for m, s in zip(measurements, still) if s)


def test_occluded_frames_are_predicted_not_measured(tmp_path) -> None:
    video, geometry, truth = render_look(tmp_path, 'occluders')
    session = TrackingSession(video, pivot_values(geometry))
    measurements = session.run()
    occluded = np.array([m.occluded for m in measurements])
    predicted = np.array([m.predicted_angle_rad for m in measurements])
    angle = np.array([m.swing_angle_rad for m in measurements])
    assert np.count_nonzero(occluded) >= 10
    # Marked frames are lost (no measurement), their prediction near the truth, and the
    # truth says the load was hidden or partly hidden there.
    assert np.all(np.isnan(angle[occluded])) and np.all(np.isfinite(predicted[occluded]))
    assert np.all(np.isnan(predicted[~occluded]))
    error = np.degrees(predicted[occluded] - truth['swing_angle_rad'][occluded])
    assert np.max(np.abs(error)) < 2.0
    report = session.report()
    assert report.occluded == np.count_nonzero(occluded)
    assert f'{report.occluded} occluded: predicted, not measured' in report.lines()[0]


def test_the_pivot_is_calibrated_through_the_shake(tmp_path) -> None:
    # The arc is fitted in the first frame's coordinates: 20 px of shake do not bend it.
    video, geometry, truth = render_look(tmp_path, 'shake', duration_s=4.0)
    session = TrackingSession(video, {'calibrate_pivot': True})
    fit = session.pivot_fit
    assert fit is not None
    # Across the sling the arc fixes the pivot well; along it a +-20 deg arc amplifies
    # the centroids' error (the stabiliser's ~0.1 px) about 1 / (1 - cos 20 deg) = 17
    # times, so only the angles are held to the target.
    assert abs(fit.pivot_u_px - geometry.pivot_u_px) < 1.0
    angle = np.array([m.swing_angle_rad for m in session.run()])
    error = np.degrees(angle - truth['swing_angle_rad'])
    assert np.sqrt(np.nanmean(error ** 2)) <= RMS_TARGET_DEG
