"""Drag from the trailing angle: the formula, its checks, and a rendered side view."""
from __future__ import annotations

import math

import numpy as np
import pytest
from vision.vision_helpers import small_geometry

from slung_vision.drag import (
    DragWindow,
    drag_coefficient,
    dynamic_pressure_pa,
    estimate_drag,
    trailing_angle_rad,
)
from slung_vision.errors import SlungVisionError
from slung_vision.render.planar import RenderEffects, render_video
from slung_vision.tools import drag_cli


def test_balance_of_moments_about_the_pivot() -> None:
    # Drag D at the centre, weight m g: D l cos(phi) = m g l sin(phi), so D = m g tan(phi).
    mass, g, q, area = 1.37, 9.80665, 27.5, 0.0276
    for phi in np.radians([0.0, 3.0, 10.0, 30.0, 60.0]):
        drag = mass * g * math.tan(phi)
        assert drag_coefficient(mass, phi, q, area, g) == pytest.approx(drag / (q * area),
                                                                        rel=1e-12)


def test_dynamic_pressure() -> None:
    assert dynamic_pressure_pa(1.225, 6.7056) == pytest.approx(0.5 * 1.225 * 6.7056 ** 2)


@pytest.mark.parametrize('cd', [0.0, 0.3, 1.05, 2.2])
def test_trailing_angle_is_the_inverse(cd: float) -> None:
    phi = trailing_angle_rad(1.5, cd, 27.0, 0.03)
    assert drag_coefficient(1.5, phi, 27.0, 0.03) == pytest.approx(cd, abs=1e-12)


@pytest.mark.parametrize('args, message', [
    ((0.0, 0.1, 27.0, 0.03), 'mass_kg'),
    ((1.0, -0.1, 27.0, 0.03), 'trailing_angle_rad'),
    ((1.0, math.pi / 2, 27.0, 0.03), 'trailing_angle_rad'),
    ((1.0, math.nan, 27.0, 0.03), 'trailing_angle_rad'),
    ((1.0, 0.1, 0.0, 0.03), 'dynamic_pressure_pa'),
    ((1.0, 0.1, 27.0, math.inf), 'reference_area_m2'),
])
def test_bad_inputs_are_named(args, message) -> None:
    with pytest.raises(SlungVisionError, match=message):
        drag_coefficient(*args)


def test_estimate_skips_lost_frames_and_reports_the_spread() -> None:
    angles = [0.1, math.nan, 0.12, 0.11, math.nan]
    result = estimate_drag(angles, 2.0, 30.0, 0.05)
    assert result.sample_count == 3
    assert result.trailing_angle_rad == pytest.approx(0.11)
    assert result.trailing_angle_std_rad == pytest.approx(np.std([0.1, 0.12, 0.11], ddof=1))
    assert result.drag_coefficient == pytest.approx(drag_coefficient(2.0, 0.11, 30.0, 0.05))
    empty = estimate_drag([math.nan], 2.0, 30.0, 0.05)
    assert empty.sample_count == 0 and math.isnan(empty.drag_coefficient)


def test_sliding_window_forgets_old_frames() -> None:
    window = DragWindow(1.0, 2.0, 30.0, 0.05)
    assert window.estimate() is None
    for k in range(30):
        window.add(k * 0.125, 0.05 if k < 20 else 0.2)
    result = window.estimate()
    assert result.sample_count == 9   # t = 2.625 .. 3.625
    assert result.trailing_angle_rad == pytest.approx(0.2)
    with pytest.raises(SlungVisionError, match='mass_kg'):
        DragWindow(1.0, -2.0, 30.0, 0.05)


def test_drag_from_a_rendered_side_view(tmp_path, capsys) -> None:
    # The load hangs back at the trailing angle a known C_D gives; slung-drag recovers C_D.
    mass, speed, density, area, cd = 1.4, 6.7, 1.225, 0.0369, 1.05
    q = dynamic_pressure_pa(density, speed)
    phi = trailing_angle_rad(mass, cd, q, area)
    t = np.linspace(0.0, 3.0, 301)
    # A little buffeting about the mean, as in a real tunnel.
    angle = phi + math.radians(0.3) * np.sin(2.0 * math.pi * 1.7 * t)
    geometry = small_geometry(phi + 0.01)
    video = tmp_path / 'side.mkv'
    render_video(video, t, angle, geometry, RenderEffects(noise_std=3.0), fps=30.0)
    status = drag_cli.main([str(video), '--pivot-u-px', str(geometry.pivot_u_px),
                            '--pivot-v-px', str(geometry.pivot_v_px), '--mass-kg', str(mass),
                            '--freestream-speed-m-s', str(speed),
                            '--air-density-kg-m3', str(density),
                            '--reference-area-m2', str(area)])
    assert status == 0
    lines = dict(line.split(' ', 1) for line in capsys.readouterr().out.splitlines())
    measured = float(lines['drag_coefficient'])
    # The mean of the buffeting over 3 s (5.1 cycles) is not exactly zero; the
    # angle's error maps to C_D through d(tan phi)/tan phi.
    mean_angle = float(np.mean(np.interp(np.arange(91) / 30.0, t, angle)))
    assert measured == pytest.approx(drag_coefficient(mass, mean_angle, q, area), rel=2e-3)
    assert measured == pytest.approx(cd, rel=0.02)
