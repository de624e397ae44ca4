"""pose/marker_track.py: ArUco markers tracked through a video, frame to frame.

Rendered: one marker warped into each frame by the exact homography of a known motion
(4x supersampled, area-averaged, grey noise), passing within 3 deg of face-on where
IPPE_SQUARE's two solutions meet. Truth: the marker's rotation and corners. Checked: the
pose is on the true branch (nearer the truth than the mirror solution of the true
corners), the corners within refine_corners' accuracy, no jump; on a tiny marker,
continuity keeps the true branch where the lowest-error choice alone flips.

Real: public clips with no licence (so not in the repository); the test runs when they are
in $SLUNG_REAL_ARUCO_DIR (default /tmp/slung_real_aruco) and is skipped otherwise. See
docs/vision.md (tracking real footage) for where they come from and the figures.
"""
from __future__ import annotations

import hashlib
import itertools
import math
import os
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np
import pytest

from slung_vision.camera.model import CameraIntrinsics
from slung_vision.errors import SlungVisionError
from slung_vision.pose.marker_track import (
    TrackConfig,
    TrackFlag,
    assumed_intrinsics,
    normal_spread_deg,
    read_video,
    rotation_angle_deg,
    track_frames,
)

DICTIONARY = 'DICT_4X4_50'
MARKER_ID = 7
SIZE_M = 0.1
SUPERSAMPLE = 4
FRAMES = 48


def _rot(axis: int, angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    i, j = [k for k in range(3) if k != axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


class Truth(NamedTuple):
    rotation: np.ndarray
    translation_m: np.ndarray
    corners_px: np.ndarray


def _truth(k: int, intrinsics: CameraIntrinsics) -> Truth:
    """Marker -> camera at frame k: facing the camera (z toward it), tilted 25 deg down to
    about 3 deg and back about a swinging axis, turning in plane, drifting sideways."""
    phase = 2.0 * math.pi * k / FRAMES
    tilt = math.radians(14.0 + 11.0 * math.cos(phase))
    axis_angle = 0.6 * math.sin(phase)
    face = np.diag([1.0, -1.0, -1.0])  # marker z toward the camera, marker y up in the image
    rotation = (face @ _rot(2, axis_angle) @ _rot(0, tilt) @ _rot(2, -axis_angle)
                @ _rot(2, math.radians(20.0) * math.sin(0.5 * phase)))
    translation = np.array([0.05 * math.sin(phase), -0.03, 0.8 + 0.05 * math.cos(phase)])
    half = 0.5 * SIZE_M
    square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                       [-half, -half, 0.0]])
    rvec, _ = cv2.Rodrigues(rotation)
    corners, _ = cv2.projectPoints(square, rvec, translation, intrinsics.camera_matrix,
                                   intrinsics.distortion_vector)
    return Truth(rotation, translation, corners.reshape(4, 2))


def _render(truth: Truth, intrinsics: CameraIntrinsics, rng: np.random.Generator,
            noise_std: float = 1.5) -> np.ndarray:
    """The marker (black 30 / white 225, one white cell of quiet zone) on grey 90."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    cells = dictionary.markerSize + 2
    per_cell = 40
    code = cv2.aruco.generateImageMarker(dictionary, MARKER_ID, cells * per_cell)
    texture = cv2.copyMakeBorder(code, per_cell, per_cell, per_cell, per_cell,
                                 cv2.BORDER_CONSTANT, value=255).astype(np.float32)
    texture = 30.0 + texture * (195.0 / 255.0)
    n = texture.shape[0]
    side = SIZE_M * (cells + 2) / cells
    # texture pixel (i, j) -> marker plane (x, y), pixel centres at integers
    to_plane = np.array([[side / n, 0.0, side * (0.5 / n - 0.5)],
                         [0.0, -side / n, side * (0.5 - 0.5 / n)], [0.0, 0.0, 1.0]])
    rt = np.column_stack([truth.rotation[:, 0], truth.rotation[:, 1], truth.translation_m])
    s = SUPERSAMPLE
    to_fine = np.array([[s, 0.0, 0.5 * (s - 1)], [0.0, s, 0.5 * (s - 1)], [0.0, 0.0, 1.0]])
    homography = to_fine @ intrinsics.camera_matrix @ rt @ to_plane
    size = (intrinsics.width_px * s, intrinsics.height_px * s)
    fine = cv2.warpPerspective(texture, homography, size, flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=90.0)
    grey = cv2.resize(fine, (intrinsics.width_px, intrinsics.height_px),
                      interpolation=cv2.INTER_AREA)
    grey = grey + rng.normal(0.0, noise_std, grey.shape)
    image: np.ndarray = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return image


@pytest.fixture(scope='module')
def rendered() -> tuple[CameraIntrinsics, list[Truth], list[np.ndarray]]:
    intrinsics = CameraIntrinsics.ideal(640, 480, 60.0)
    rng = np.random.default_rng(21)
    truths = [_truth(k, intrinsics) for k in range(FRAMES)]
    return intrinsics, truths, [_render(t, intrinsics, rng) for t in truths]


def _mirror_rotation(truth: Truth, intrinsics: CameraIntrinsics) -> np.ndarray:
    """The IPPE solution of the exact corners that is not the truth (the flip)."""
    half = 0.5 * SIZE_M
    square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                       [-half, -half, 0.0]])
    _, rvecs, _, _ = cv2.solvePnPGeneric(square, truth.corners_px, intrinsics.camera_matrix,
                                         intrinsics.distortion_vector,
                                         flags=cv2.SOLVEPNP_IPPE_SQUARE)
    rotations = [cv2.Rodrigues(r)[0] for r in rvecs]
    return np.asarray(max(rotations, key=lambda r: rotation_angle_deg(r, truth.rotation)),
                      dtype=float)


def test_rendered_track_matches_truth(
        rendered: tuple[CameraIntrinsics, list[Truth], list[np.ndarray]]) -> None:
    intrinsics, truths, images = rendered
    config = TrackConfig(DICTIONARY, marker_size_m=SIZE_M)
    frames, summary = track_frames(images, config, intrinsics)
    assert summary.frames == FRAMES and summary.frames_with_pose == FRAMES
    truth_steps = [rotation_angle_deg(a.rotation, b.rotation)
                   for a, b in itertools.pairwise(truths)]
    for frame, truth in zip(frames, truths):
        assert frame.ids_seen == (MARKER_ID,)
        (obs,) = frame.observations
        # refine_corners is ~0.05 px on clean renders: allow 3x that with the noise
        corner_rms = math.sqrt(float(np.mean(np.sum((obs.corners_px - truth.corners_px) ** 2,
                                                    axis=1))))
        assert corner_rms < 0.15, (frame.frame_index, corner_rms)
        error_deg = rotation_angle_deg(obs.rotation, truth.rotation)
        mirror_deg = rotation_angle_deg(obs.rotation, _mirror_rotation(truth, intrinsics))
        assert error_deg < mirror_deg, (frame.frame_index, error_deg, mirror_deg)  # branch
        distance_m = float(np.linalg.norm(truth.translation_m))
        assert float(np.linalg.norm(obs.translation_m - truth.translation_m)) < 0.01 * distance_m
        assert not obs.flags & TrackFlag.JUMP
    assert summary.jumps == 0
    # no frame-to-frame change far beyond the true motion's
    assert summary.step_max_deg < max(truth_steps) + 2.0
    assert summary.error_p95_px < 0.3


def _ippe_rotations(corners_px: np.ndarray, intrinsics: CameraIntrinsics) -> list[np.ndarray]:
    """IPPE_SQUARE's rotations for ``corners_px``, lowest reprojection error first."""
    half = 0.5 * SIZE_M
    square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                       [-half, -half, 0.0]])
    _, rvecs, _, errors = cv2.solvePnPGeneric(square, corners_px, intrinsics.camera_matrix,
                                              intrinsics.distortion_vector,
                                              flags=cv2.SOLVEPNP_IPPE_SQUARE)
    order = np.argsort(np.asarray(errors).reshape(-1))
    return [cv2.Rodrigues(rvecs[int(i)])[0] for i in order]


def test_small_marker_continuity_and_ambiguity() -> None:
    """An 18 px marker (130 deg lens) with noise 4: the two IPPE solutions' errors often
    do not differ clearly. Where the true and the mirror pose are well apart (more than
    twice the continuity margin) the tracker is on the true branch in every frame, also
    where the lower-error solution is the flip; it may follow the wrong branch only where
    the two are closer than that (near face-on), and flags AMBIGUOUS there."""
    intrinsics = CameraIntrinsics.ideal(640, 480, 130.0)
    rng = np.random.default_rng(21)
    truths = [_truth(k, intrinsics) for k in range(FRAMES)]
    images = [_render(t, intrinsics, rng, noise_std=4.0) for t in truths]
    config = TrackConfig(DICTIONARY, marker_size_m=SIZE_M)
    frames, summary = track_frames(images, config, intrinsics)
    assert summary.frames_with_pose == FRAMES
    apart_deg = 2.0 * config.continuity_margin_deg
    naive_flips_avoided = 0
    for frame, truth in zip(frames, truths):
        (obs,) = frame.observations
        mirror = _mirror_rotation(truth, intrinsics)
        separation_deg = rotation_angle_deg(truth.rotation, mirror)
        on_truth = (rotation_angle_deg(obs.rotation, truth.rotation)
                    < rotation_angle_deg(obs.rotation, mirror))
        lowest = _ippe_rotations(obs.corners_px, intrinsics)[0]
        naive_on_truth = (rotation_angle_deg(lowest, truth.rotation)
                          < rotation_angle_deg(lowest, mirror))
        if separation_deg > apart_deg:
            assert on_truth, (frame.frame_index, separation_deg)
            naive_flips_avoided += int(not naive_on_truth)
    assert naive_flips_avoided > 0, 'the lowest-error choice must flip somewhere here'
    assert summary.flips_avoided >= naive_flips_avoided
    near = [f for f, t in zip(frames, truths)
            if rotation_angle_deg(t.rotation, _mirror_rotation(t, intrinsics)) < apart_deg]
    assert near and any(f.flags & TrackFlag.AMBIGUOUS for f in near)
    assert summary.jumps == 0


def test_config_checks() -> None:
    with pytest.raises(SlungVisionError, match='dictionary'):
        TrackConfig('DICT_NOPE')
    with pytest.raises(SlungVisionError, match='marker_size_m'):
        TrackConfig(DICTIONARY, marker_size_m=0.0)
    intrinsics = assumed_intrinsics(64, 48, 60.0)
    with pytest.raises(SlungVisionError, match='64 x 48'):
        track_frames([np.zeros((10, 10), np.uint8)], TrackConfig(DICTIONARY), intrinsics)


class RealClip(NamedTuple):
    """A public clip, what to track in it, and what was measured on it."""

    file_name: str
    dictionary: str
    width_px: int
    height_px: int
    horizontal_fov_deg: float
    marker_ids: frozenset[int] | None
    #: Measured frames-with-a-pose fraction, less a margin of two frames in a hundred.
    min_pose_fraction: float
    #: The file's SHA-256, so the figures are those of this very clip.
    sha256: str


REAL_CLIPS = (
    # jacky841102/887_Project ar.mp4: hand-held phone over a sheet of six 6x6 markers.
    # Id 98 is excluded: the author's AR overlay pastes a spinning warped image over it.
    RealClip('jacky841102_887_Project_ar.mp4', 'DICT_6X6_1000', 384, 216, 50.0,
             frozenset({23, 40, 62, 124, 203}), 564 / 565 - 0.02,
             '4b260823f57bf52fd4bcee26058ab5bca77cd9914e2a6e5e5301f548ab37480a'),
    # HSaddiq/IDP aruco.avi: fixed overhead camera, a hand moves a paper marker (id 6).
    RealClip('HSaddiq_IDP_aruco.avi', 'DICT_ARUCO_ORIGINAL', 1280, 720, 60.0, None,
             220 / 227 - 0.02,
             '1c194eeee62a8dbeacbb4de73ae5281778b1e31cec67c3526feaa913b08a2bc3'),
)


@pytest.mark.parametrize('clip', REAL_CLIPS, ids=[c.file_name for c in REAL_CLIPS])
def test_real_clip_is_consistent(clip: RealClip) -> None:
    path = Path(os.environ.get('SLUNG_REAL_ARUCO_DIR', '/tmp/slung_real_aruco')) / clip.file_name
    if not path.is_file():
        pytest.skip(f'{path} absent (public clip without a licence; not in the repository)')
    if hashlib.sha256(path.read_bytes()).hexdigest() != clip.sha256:
        pytest.skip(f'{path} is not the clip the figures were measured on (SHA-256 differs)')
    config = TrackConfig(clip.dictionary, marker_ids=clip.marker_ids)
    intrinsics = assumed_intrinsics(clip.width_px, clip.height_px, clip.horizontal_fov_deg)
    frames, summary = track_frames(read_video(str(path)), config, intrinsics)
    assert summary.frames_with_pose / summary.frames >= clip.min_pose_fraction
    assert summary.jumps == 0
    assert summary.error_p95_px < 1.0
    spreads = [s for s in (normal_spread_deg(f) for f in frames) if math.isfinite(s)]
    if spreads:  # markers on one flat sheet: their normals agree
        assert float(np.percentile(spreads, 95)) < 10.0
