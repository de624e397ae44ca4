"""Pivot calibration: the circle through the centroids' arc."""
from __future__ import annotations

import math

import numpy as np
import pytest
from vision.vision_helpers import pendulum_trace, render_and_track, small_geometry

from slung_vision.camera.pivot import calibrate_pivot, fit_pivot
from slung_vision.errors import RefusedToGuess, SlungVisionError
from slung_vision.render.planar import RenderEffects, render_video
from slung_vision.tracking import TrackerConfig


@pytest.mark.parametrize('arc_deg', [12.0, 40.0, 120.0])
def test_exact_points_on_an_arc_give_the_centre(arc_deg: float) -> None:
    angles = np.radians(np.linspace(-arc_deg / 2, arc_deg / 2, 50))
    u = 153.25 + 161.5 * np.sin(angles)
    v = 17.75 + 161.5 * np.cos(angles)
    fit = fit_pivot(u, v)
    assert fit.pivot_u_px == pytest.approx(153.25, abs=1e-6)
    assert fit.pivot_v_px == pytest.approx(17.75, abs=1e-6)
    assert fit.radius_px == pytest.approx(161.5, abs=1e-6)
    assert fit.arc_deg == pytest.approx(arc_deg, rel=1e-6)
    assert fit.residual_rms_px < 1e-6 and fit.sample_count == 50


def test_noisy_points_give_the_centre_within_the_expected_spread() -> None:
    # Radial noise sigma over an arc of +-20 deg: the centre along the sling is
    # determined to about sigma / (1 - cos 20 deg) / sqrt(n); across it much better.
    rng = np.random.default_rng(4)
    angles = np.radians(20.0) * np.sin(np.linspace(0.0, 40.0, 600))
    sigma = 0.05
    u = 160.0 + 150.0 * np.sin(angles) + rng.normal(0.0, sigma, angles.size)
    v = 20.0 + 150.0 * np.cos(angles) + rng.normal(0.0, sigma, angles.size)
    fit = fit_pivot(u, v)
    assert abs(fit.pivot_u_px - 160.0) < 0.05
    assert abs(fit.pivot_v_px - 20.0) < (
        5 * sigma / (1 - math.cos(math.radians(20.0))) / math.sqrt(600))
    assert fit.residual_rms_px == pytest.approx(sigma, rel=0.2)


def test_lost_frames_are_skipped() -> None:
    angles = np.radians(np.linspace(-15.0, 15.0, 40))
    u = 100.0 + 80.0 * np.sin(angles)
    v = 5.0 + 80.0 * np.cos(angles)
    u[::3] = np.nan
    fit = fit_pivot(u, v)
    assert fit.sample_count == 40 - 14
    assert fit.pivot_u_px == pytest.approx(100.0, abs=1e-6)


@pytest.mark.parametrize('u, v, message', [
    ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], 'at least 5'),
    ([0.0, 1.0, 2.0, 3.0, 4.0, 5.0], [0.0, 1.0, 2.0, 3.0, 4.0, 5.0], 'collinear|arc'),
    ([1.0] * 6, [2.0] * 6, 'collinear|coincide'),
])
def test_degenerate_centroids_are_refused(u, v, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        fit_pivot(u, v)


def test_a_short_arc_is_refused() -> None:
    angles = np.radians(np.linspace(-2.0, 2.0, 30))
    with pytest.raises(SlungVisionError, match=r'span 4\.0 deg'):
        fit_pivot(50.0 + 100.0 * np.sin(angles), 100.0 * np.cos(angles))


def test_calibrating_a_rendered_swing_finds_the_pivot_and_tracks_as_well(tmp_path) -> None:
    amplitude = math.radians(20.0)
    t, theta = pendulum_trace(amplitude, 4.5, 4.0)
    geometry = small_geometry(amplitude)
    effects = RenderEffects(noise_std=3.0)
    video = tmp_path / 'calibrate.mkv'
    render_video(video, t, theta, geometry, effects)
    fit = calibrate_pivot(video, TrackerConfig())
    assert abs(fit.pivot_u_px - geometry.pivot_u_px) < 0.1
    assert abs(fit.pivot_v_px - geometry.pivot_v_px) < 0.25
    assert fit.radius_px == pytest.approx(
        geometry.centre_distance_m * geometry.pixels_per_metre, abs=0.25)
    run = render_and_track(tmp_path, 'calibrated', t, theta, geometry, effects,
                           pivot_u_px=fit.pivot_u_px, pivot_v_px=fit.pivot_v_px)
    assert run.rms_error_deg() < 0.3


def arc_points(angles_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    angles = np.radians(angles_deg)
    return 160.0 + 150.0 * np.sin(angles), 20.0 + 150.0 * np.cos(angles)


def test_a_load_seen_only_near_the_ends_of_its_swing_is_refused() -> None:
    # The disc found only near its extremes: two clusters fix no circle.
    rng = np.random.default_rng(2)
    angles = np.concatenate([rng.uniform(-7.0, -6.0, 25), rng.uniform(6.0, 7.0, 22)])
    u, v = arc_points(angles)
    with pytest.raises(RefusedToGuess, match=r'clusters.*--pivot-u-px/--pivot-v-px'):
        fit_pivot(u, v)


def test_a_one_sided_arc_is_refused_for_an_axial_camera() -> None:
    # One side of every swing lost: the arc lies on one side of the vertical.
    u, v = arc_points(20.0 * np.abs(np.sin(np.linspace(0.0, 30.0, 400))))
    with pytest.raises(RefusedToGuess, match=r'one side of its vertical'):
        fit_pivot(u, v, axial=True)
    # A side camera's trailing load may well stay on one side.
    assert fit_pivot(u, v, axial=False).pivot_u_px == pytest.approx(160.0, abs=1e-6)


def test_a_load_tracked_in_under_half_of_the_frames_is_refused() -> None:
    u, v = arc_points(20.0 * np.sin(np.linspace(0.0, 30.0, 400)))
    u[::3] = np.nan
    u[1::3] = np.nan
    with pytest.raises(RefusedToGuess, match=r'tracked in 133 of 400'):
        fit_pivot(u, v)


def test_a_short_arc_is_a_refusal_too() -> None:
    u, v = arc_points(np.linspace(-2.0, 2.0, 30))
    with pytest.raises(RefusedToGuess, match=r'span 4\.0 deg.*--pivot-u-px'):
        fit_pivot(u, v)


def test_centroids_off_one_arc_are_refused() -> None:
    # A centroid that slides along the sling on one side of the swing (a see-through
    # top in shade there): the arc is bent and its circle's centre is a guess.
    angles = 20.0 * np.sin(np.linspace(0.0, 30.0, 400))
    radius = 300.0 - 8.0 * (angles > 0.0)
    u = 160.0 + radius * np.sin(np.radians(angles))
    v = 20.0 + radius * np.cos(np.radians(angles))
    with pytest.raises(RefusedToGuess, match=r'off the fitted circle.*--pivot-u-px'):
        fit_pivot(u, v)
