"""Markerless yaw (issue 21, item 2): the planform from above/below and the axial camera's
faces, against the 3-D renderer's exact truth; clutter and empty frames give no pose."""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import cv2
import numpy as np
import pytest

from slung_vision.camera.model import TunnelView
from slung_vision.errors import SlungVisionError
from slung_vision.pose.axial_width import AxialWidthYawEstimator
from slung_vision.pose.base import PoseStatus, YawAmbiguity
from slung_vision.pose.kinematics import BoxPose, fold_magnitude, wrap_half_turn
from slung_vision.pose.planform import PlanformYawEstimator
from slung_vision.pose.silhouette import mask_moments, polygon_moments
from slung_vision.render.body import BodyRenderer, BodyScene

LENGTH_M, WIDTH_M, HEIGHT_M, SLING_M = 0.22168, 0.16626, 0.16626, 0.47238
#: A dark tunnel (the default grey 70 is an unlit face's own grey: no silhouette there).
BACKGROUND_GREY = 20
NOISE_GREY = 3.0
#: The brief's targets.
PLANFORM_YAW_RMS_DEG = 1.5
SWING_RMS_DEG = 0.3
AXIAL_YAW_RMS_DEG = 3.0
AXIAL_BAND_DEG = (15.0, 75.0)

#: (distance from the box's rest centre [m], horizontal field of view [deg]) per view.
VIEWS = {TunnelView.TOP: (0.6, 60.0), TunnelView.BOTTOM: (0.5, 60.0),
         TunnelView.AXIAL: (1.2, 40.0)}


class Rig(NamedTuple):
    renderer: BodyRenderer
    estimator: PlanformYawEstimator | AxialWidthYawEstimator
    background: np.ndarray


def make_rig(view: TunnelView, background: bool = True) -> Rig:
    distance_m, fov_deg = VIEWS[view]
    scene = BodyScene.conex(view, width_px=640, height_px=480, fov_deg=fov_deg,
                            distance_m=distance_m, background_grey=BACKGROUND_GREY)
    empty = np.full((480, 640), BACKGROUND_GREY, np.uint8)
    kind = AxialWidthYawEstimator if view is TunnelView.AXIAL else PlanformYawEstimator
    estimator = kind(scene.intrinsics, scene.camera_pose, LENGTH_M, WIDTH_M, HEIGHT_M,
                     SLING_M, background=empty if background else None)
    return Rig(BodyRenderer(scene), estimator, empty)


@pytest.fixture(scope='module')
def rigs() -> dict[TunnelView, Rig]:
    return {view: make_rig(view) for view in VIEWS}


def noisy(image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    grey = image.astype(float) + rng.normal(0.0, NOISE_GREY, image.shape[:2])[..., None]
    return np.clip(np.round(grey), 0, 255).astype(np.uint8)


def free_yaw_like(frames: int) -> list[BoxPose]:
    """Yaw sweeping 0..180 deg, swing +-10 deg, a little trail (pitch +-2 deg)."""
    return [BoxPose(math.radians(10.0) * math.sin(2.0 * math.pi * k / 11.3),
                    math.radians(2.0) * math.sin(k / 5.0),
                    math.pi * (k + 0.3) / frames) for k in range(frames)]


@pytest.mark.parametrize(('view', 'frames'), [(TunnelView.TOP, 24), (TunnelView.BOTTOM, 12)])
def test_planform_trace_meets_targets(rigs: dict[TunnelView, Rig], view: TunnelView,
                                      frames: int) -> None:
    rig = rigs[view]
    rng = np.random.default_rng(21)
    yaw_errors, roll_errors = [], []
    for k, pose in enumerate(free_yaw_like(frames)):
        result = rig.estimator.measure(noisy(rig.renderer.render(pose), rng), k)
        assert result.status is PoseStatus.OK, result.reason
        assert result.yaw_ambiguity is YawAmbiguity.MODULO_HALF_TURN
        assert -0.5 * math.pi <= result.yaw_rad < 0.5 * math.pi
        assert math.isnan(result.pitch_rad)
        yaw_errors.append(wrap_half_turn(result.yaw_rad - pose.yaw_rad))
        roll_errors.append(result.roll_rad - pose.roll_rad)
    assert math.degrees(float(np.sqrt(np.mean(np.square(yaw_errors))))) <= PLANFORM_YAW_RMS_DEG
    assert math.degrees(float(np.sqrt(np.mean(np.square(roll_errors))))) <= SWING_RMS_DEG


def test_axial_trace_meets_targets_and_flags_the_rest(rigs: dict[TunnelView, Rig]) -> None:
    rig = rigs[TunnelView.AXIAL]
    assert rig.estimator.yaw_ambiguity is YawAmbiguity.MAGNITUDE_ONLY
    rng = np.random.default_rng(22)
    in_band, in_band_lost = [], 0
    for k, pose in enumerate(free_yaw_like(45)):
        truth_deg = math.degrees(fold_magnitude(pose.yaw_rad))
        result = rig.estimator.measure(noisy(rig.renderer.render(pose), rng), k)
        inside = AXIAL_BAND_DEG[0] <= truth_deg <= AXIAL_BAND_DEG[1]
        if result.status is PoseStatus.OK:
            assert result.yaw_ambiguity is YawAmbiguity.MAGNITUDE_ONLY
            assert 0.0 <= result.yaw_rad <= 0.5 * math.pi
            error_deg = math.degrees(result.yaw_rad) - truth_deg
            if inside:
                in_band.append(error_deg)
            else:
                # Outside the band a reported yaw must still be right (to the target).
                assert abs(error_deg) <= AXIAL_YAW_RMS_DEG, (truth_deg, error_deg)
        else:
            # Never a wrong pose: a frame it cannot tell is flagged, yaw NaN.
            assert result.status is PoseStatus.YAW_AMBIGUOUS, result.reason
            assert math.isnan(result.yaw_rad)
            in_band_lost += inside
        if abs(truth_deg - 90.0) < 2.0:
            # The end face is a sliver: the width alone has two answers.
            assert result.status is PoseStatus.YAW_AMBIGUOUS, (truth_deg, result)
    assert in_band_lost <= 0.1 * (len(in_band) + in_band_lost)
    assert math.sqrt(float(np.mean(np.square(in_band)))) <= AXIAL_YAW_RMS_DEG


def test_axial_swing_from_the_silhouette(rigs: dict[TunnelView, Rig]) -> None:
    rig = rigs[TunnelView.AXIAL]
    rng = np.random.default_rng(23)
    errors = []
    for k, swing_deg in enumerate((-10.0, -4.0, 3.0, 9.0)):
        pose = BoxPose(math.radians(swing_deg), 0.0, math.radians(40.0))
        result = rig.estimator.measure(noisy(rig.renderer.render(pose), rng), k)
        assert result.status is PoseStatus.OK, result.reason
        errors.append(result.roll_rad - pose.roll_rad)
    assert math.degrees(float(np.sqrt(np.mean(np.square(errors))))) <= SWING_RMS_DEG


@pytest.mark.parametrize('view', list(VIEWS))
@pytest.mark.parametrize('with_background', [True, False])
def test_empty_frame_has_no_silhouette(view: TunnelView, with_background: bool) -> None:
    rig = make_rig(view, background=with_background)
    frame = noisy(np.full((480, 640, 3), BACKGROUND_GREY, np.uint8), np.random.default_rng(5))
    result = rig.estimator.measure(frame, 0)
    assert result.status is PoseStatus.NO_SILHOUETTE
    assert math.isnan(result.yaw_rad) and math.isnan(result.roll_rad) and result.reason


def clutter(seed: int) -> np.ndarray:
    """A busy view without the load: rectangles, discs, lines and texture of any grey."""
    rng = np.random.default_rng(seed)
    texture = rng.normal(BACKGROUND_GREY + 60, 25, (480, 640)).clip(0, 255).astype(np.uint8)
    image = np.asarray(cv2.GaussianBlur(texture, (0, 0), 3.0), np.uint8)
    for _ in range(25):
        grey = int(rng.integers(0, 256))
        centre = (int(rng.integers(0, 640)), int(rng.integers(0, 480)))
        size = (float(rng.uniform(20, 260)), float(rng.uniform(20, 260)))
        kind = int(rng.integers(0, 3))
        if kind == 0:
            box = cv2.boxPoints((centre, size, float(rng.uniform(0, 180))))
            cv2.fillConvexPoly(image, np.round(box).astype(np.int32), grey)
        elif kind == 1:
            cv2.circle(image, centre, int(size[0] / 2), grey, -1)
        else:
            cv2.line(image, centre, (int(rng.integers(0, 640)), int(rng.integers(0, 480))),
                     grey, int(rng.integers(2, 12)))
    return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)


@pytest.mark.parametrize('view', list(VIEWS))
def test_clutter_never_gives_a_pose(rigs: dict[TunnelView, Rig], view: TunnelView) -> None:
    for estimator in (rigs[view].estimator, make_rig(view, background=False).estimator):
        for seed in range(6):
            result = estimator.measure(clutter(seed), seed)
            assert result.status is not PoseStatus.OK, (seed, result)
            assert math.isnan(result.yaw_rad) and math.isnan(result.roll_rad)


@pytest.mark.parametrize('view', [TunnelView.TOP, TunnelView.AXIAL])
def test_box_like_impostors_give_no_pose(rigs: dict[TunnelView, Rig], view: TunnelView) -> None:
    """Shapes of the box's area but not its shape: a long bar, an ellipse, and from above
    a square (end-on, a plain square is what the box at zero yaw shows)."""
    rig = rigs[view]
    aspects = (1.0, 2.2) if view is TunnelView.TOP else (2.2,)
    area = float(np.sqrt(rig.estimator.finder.min_area_px * rig.estimator.finder.max_area_px))
    side = math.sqrt(area)
    for angle in (0.0, 25.0):
        frames = []
        for aspect in aspects:
            frame = np.full((480, 640), BACKGROUND_GREY, np.uint8)
            size = (side * math.sqrt(aspect), side / math.sqrt(aspect))
            box = cv2.boxPoints(((320.0, 240.0), size, angle))
            cv2.fillConvexPoly(frame, np.round(box).astype(np.int32), 160)
            frames.append(frame)
        frame = np.full((480, 640), BACKGROUND_GREY, np.uint8)
        cv2.ellipse(frame, (320, 240), (int(0.6 * side), int(0.5 * side)), angle, 0, 360, 160, -1)
        frames.append(frame)
        for frame in frames:
            result = rig.estimator.measure(frame, 0)
            assert result.status is not PoseStatus.OK, result


def composite(renderer: BodyRenderer, pose: BoxPose, backdrop: np.ndarray) -> np.ndarray:
    """The load rendered over ``backdrop`` (grey), exact: the render over two plain greys
    gives each pixel's coverage by the load."""
    scene = renderer.scene
    first = renderer.render_grey(pose)
    other = BodyRenderer(dataclasses.replace(scene, background_grey=200))
    second = other.render_grey(pose)
    uncovered = (second - first) / (200.0 - scene.background_grey)
    load = first - uncovered * scene.background_grey
    return np.asarray(np.clip(np.round(load + uncovered * backdrop), 0, 255), np.uint8)


def test_static_clutter_behind_the_box_is_the_background(rigs: dict[TunnelView, Rig]) -> None:
    """With the cluttered empty view as the background model, the box is still measured."""
    rig = rigs[TunnelView.BOTTOM]
    backdrop = cv2.cvtColor(clutter(11), cv2.COLOR_BGR2GRAY)
    # A dark floor's clutter: every face (its least grey is the ambient's, about 70) stays
    # clear of it; a face as grey as what is behind it has no silhouette to find.
    backdrop = (backdrop.astype(float) * 0.15).astype(np.uint8)
    estimator = PlanformYawEstimator(rig.renderer.scene.intrinsics,
                                     rig.renderer.scene.camera_pose, LENGTH_M, WIDTH_M,
                                     HEIGHT_M, SLING_M, background=backdrop)
    rng = np.random.default_rng(24)
    for k, pose in enumerate(free_yaw_like(24)[::6]):
        frame = noisy(composite(rig.renderer, pose, backdrop.astype(float))[..., None], rng)
        result = estimator.measure(frame[..., 0], k)
        assert result.status is PoseStatus.OK, result.reason
        assert abs(math.degrees(wrap_half_turn(result.yaw_rad - pose.yaw_rad))) <= \
            3.0 * PLANFORM_YAW_RMS_DEG


def test_moments_of_a_rectangle_are_exact() -> None:
    width, height, angle = 120.0, 70.0, math.radians(30.0)
    corners = cv2.boxPoints(((200.3, 150.7), (width, height), math.degrees(angle)))
    exact = polygon_moments(corners)
    assert exact.area_px == pytest.approx(width * height, rel=1e-5)
    assert (exact.u_px, exact.v_px) == pytest.approx((200.3, 150.7), abs=1e-3)
    c, s = math.cos(angle), math.sin(angle)
    assert exact.uu_px2 == pytest.approx((width ** 2 * c * c + height ** 2 * s * s) / 12.0,
                                         rel=1e-4)
    assert exact.orientation_rad == pytest.approx(angle, abs=1e-5)
    # A pixel-aligned mask: rows 10..29, columns 20..59 (pixel centres at integers).
    mask = np.zeros((50, 80), np.uint8)
    mask[10:30, 20:60] = 255
    drawn = mask_moments(mask)
    assert (drawn.area_px, drawn.u_px, drawn.v_px) == (800.0, 39.5, 19.5)
    assert drawn.uu_px2 == pytest.approx((40 ** 2 - 1) / 12.0)
    assert drawn.vv_px2 == pytest.approx((20 ** 2 - 1) / 12.0)


def test_bad_input_is_refused(rigs: dict[TunnelView, Rig]) -> None:
    scene = rigs[TunnelView.TOP].renderer.scene
    with pytest.raises(SlungVisionError, match='box_width_m'):
        PlanformYawEstimator(scene.intrinsics, scene.camera_pose, LENGTH_M, -1.0, HEIGHT_M,
                             SLING_M)
    with pytest.raises(SlungVisionError, match='background'):
        AxialWidthYawEstimator(scene.intrinsics, scene.camera_pose, LENGTH_M, WIDTH_M,
                               HEIGHT_M, SLING_M, background=np.zeros((10, 10), np.uint8))
    with pytest.raises(SlungVisionError, match='image'):
        rigs[TunnelView.TOP].estimator.measure(np.zeros((480, 640, 4), np.uint8), 0)
