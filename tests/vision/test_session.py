"""The shared session and the LoadState fields (finite-difference rates)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from vision.vision_helpers import pendulum_trace, small_geometry

from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import RenderEffects, read_truth_csv, render_video
from slung_vision.session import SwingRates, TrackingSession


def states_of(angles, times):
    rates = SwingRates()
    states = [rates.push(k, t, a) for k, (t, a) in enumerate(zip(times, angles))]
    assert states[0] is None
    return [*states[1:], rates.flush()]


def test_central_difference_rate_of_a_sine() -> None:
    # Central differences are second order: error ~ A w^3 dt^2 / 6.
    dt, omega, amplitude = 1.0 / 30.0, 4.5, 0.3
    times = np.arange(60) * dt
    angles = amplitude * np.sin(omega * times)
    states = states_of(angles, times)
    rates = np.array([s.swing_rate_rad_s for s in states])
    exact = amplitude * omega * np.cos(omega * times)
    bound = amplitude * omega ** 3 * dt ** 2 / 6 * 1.01
    assert np.max(np.abs(rates[1:-1] - exact[1:-1])) < bound
    # The ends have one neighbour: one-sided, first order.
    assert abs(rates[0] - exact[0]) < amplitude * omega ** 2 * dt
    assert [s.frame_index for s in states] == list(range(60))


def test_lost_frames_give_nan_and_lend_no_rate() -> None:
    times = np.arange(7) * 0.1
    angles = np.array([0.1, 0.2, math.nan, 0.4, math.nan, math.nan, 0.7])
    states = states_of(angles, times)
    rates = [s.swing_rate_rad_s for s in states]
    assert rates[0] == pytest.approx(1.0) and rates[1] == pytest.approx(1.0)   # one-sided
    assert math.isnan(rates[2]) and math.isnan(rates[4]) and math.isnan(rates[5])
    assert math.isnan(rates[3]) and math.isnan(rates[6])   # no tracked neighbour
    assert math.isnan(states[2].swing_angle_rad)


def test_session_learns_the_background_when_no_image_is_given(tmp_path) -> None:
    amplitude = math.radians(35.0)
    t, theta = pendulum_trace(amplitude, 4.5, 3.0)
    geometry = small_geometry(amplitude)
    video = tmp_path / 'bg.mkv'
    truth = read_truth_csv(render_video(video, t, theta, geometry, RenderEffects(clutter_count=20)))
    session = TrackingSession(video, {'detector': 'background', 'pivot_u_px': geometry.pivot_u_px,
                                      'pivot_v_px': geometry.pivot_v_px, 'background_frames': 45})
    measurements = session.run()
    angles = np.array([m.swing_angle_rad for m in measurements])
    assert np.all(np.isfinite(angles))
    assert np.sqrt(np.mean(np.degrees(angles - truth['swing_angle_rad']) ** 2)) < 0.3


def test_session_checks_the_video_and_the_pivot_first(tmp_path) -> None:
    with pytest.raises(SlungVisionError, match='does not exist'):
        TrackingSession(tmp_path / 'none.mkv', {'calibrate_pivot': True})
    t, theta = pendulum_trace(0.2, 4.5, 0.5)
    video = tmp_path / 'ok.mkv'
    render_video(video, t, theta, small_geometry(0.2))
    with pytest.raises(SlungVisionError, match='pivot pixel is not given'):
        TrackingSession(video, {})


def test_a_tracked_csv_from_before_the_occlusion_columns_still_reads(tmp_path) -> None:
    from slung_vision.session import read_measurements_csv
    path = tmp_path / 'old_tracked.csv'
    path.write_text('frame_index,time_s,swing_angle_rad,trailing_angle_rad,centroid_u_px,'
                    'centroid_v_px,confidence,area_px\n0,0.0,0.1,nan,10.0,20.0,0.9,100.0\n')
    table = read_measurements_csv(path)
    assert table['occluded'].tolist() == [0.0] and math.isnan(table['predicted_angle_rad'][0])
