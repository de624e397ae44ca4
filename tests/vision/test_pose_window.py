"""The marker estimator's window: looking for the markers only around the box's predicted
projection must give exactly what the whole frame gives.

A free-yaw run of the CONEX with its default markers (config/markers/conex.yaml), seen
by the axial camera at 1 m (640 x 480, sensor noise), is measured twice: by
``measure`` (the window around the previous pose, the whole frame when that fails) and
by the whole frame every time (``measure_corners(detect(frame))``). Every frame must
agree, and all but the first must have been measured in a window. ArUco returns its
corners in float32, rounded differently in the window's coordinates than in the
frame's (~1e-5 px at 640 px): the refined corners then agree to ~1e-5 px, the angles
to ~1e-8 rad, hence the 1e-6 rad (and 1e-4 px) below. A box that jumps out of the
window between two frames must be found over the whole frame.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from slung_vision.camera.model import TunnelView
from slung_vision.pose.base import PoseMeasurement, PoseStatus
from slung_vision.pose.kinematics import BoxPose
from slung_vision.pose.layout import read_layout
from slung_vision.pose.markers import MarkerPoseConfig, MarkerPoseEstimator
from slung_vision.render.body import BodyRenderer, BodyScene
from slung_vision.render.pose_trace import free_yaw_trace
from slung_vision.tools.render_body_cli import default_markers_path

FPS = 30.0
FRAMES = 30
NOISE_GREY = 3.0


@pytest.fixture(scope='module')
def scene() -> BodyScene:
    return BodyScene.conex(TunnelView.AXIAL, 640, 480, 60.0, 1.0,
                           read_layout(default_markers_path()))


def estimator_for(scene: BodyScene) -> MarkerPoseEstimator:
    assert scene.layout is not None
    return MarkerPoseEstimator(MarkerPoseConfig(scene.layout, scene.intrinsics,
                                                scene.camera_pose, scene.centre_distance_m))


def noisy(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return np.clip(np.rint(image + rng.normal(0.0, NOISE_GREY, image.shape)), 0,
                   255).astype(np.uint8)


def count_windows(estimator: MarkerPoseEstimator, monkeypatch: pytest.MonkeyPatch
                  ) -> list[bool]:
    """Record, for each detection, whether it was in a window."""
    windows: list[bool] = []
    real = estimator._detect_in

    def spy(frame: np.ndarray, window: Any) -> dict[int, np.ndarray]:
        windows.append(window is not None)
        return real(frame, window)
    monkeypatch.setattr(estimator, '_detect_in', spy)
    return windows


def assert_same(windowed: PoseMeasurement, whole: PoseMeasurement) -> None:
    assert windowed.status is whole.status and windowed.markers_used == whole.markers_used
    if whole.status is PoseStatus.OK:
        for name, tolerance in (('roll_rad', 1e-6), ('pitch_rad', 1e-6), ('yaw_rad', 1e-6),
                                ('reprojection_error_px', 1e-4)):
            assert math.isclose(getattr(windowed, name), getattr(whole, name),
                                rel_tol=0.0, abs_tol=tolerance), name


def test_window_gives_what_the_whole_frame_gives(scene: BodyScene,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    renderer = BodyRenderer(scene)
    trace = free_yaw_trace(FRAMES / FPS + 0.5, 200.0)
    rng = np.random.default_rng(6)
    frames = [noisy(renderer.render_grey(trace.pose_at(k / FPS)), rng) for k in range(FRAMES)]
    windowed, whole = estimator_for(scene), estimator_for(scene)
    windows = count_windows(windowed, monkeypatch)
    posed = 0
    for k, frame in enumerate(frames):
        expected = whole.measure_corners(whole.detect(frame), k)
        assert_same(windowed.measure(frame, k), expected)
        posed += expected.status is PoseStatus.OK
    assert posed == FRAMES
    # The first frame over the whole image; the others in a window, none again.
    assert windows == [False] + [True] * (FRAMES - 1)


def test_a_box_that_leaves_the_window_is_found(scene: BodyScene,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    renderer = BodyRenderer(scene)
    rng = np.random.default_rng(7)
    still = BoxPose(math.radians(2.0), 0.0, math.radians(25.0))
    swung = BoxPose(math.radians(16.0), 0.0, math.radians(30.0))  # ~0.11 m, ~70 px across
    first = noisy(renderer.render(still).astype(float), rng)
    second = noisy(renderer.render(swung).astype(float), rng)
    windowed, whole = estimator_for(scene), estimator_for(scene)
    windows = count_windows(windowed, monkeypatch)
    for k, frame in enumerate((first, second)):
        expected = whole.measure_corners(whole.detect(frame), k)
        assert expected.status is PoseStatus.OK
        assert_same(windowed.measure(frame, k), expected)
    # Frame 1: a window around the still box first, then the whole frame.
    assert windows == [False, True, False]
