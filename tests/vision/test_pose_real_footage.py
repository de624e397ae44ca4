"""The marker pose estimator's pieces on real footage: four photographs of a ChArUco
board by a hand-held camera (OpenCV's tutorial images, Apache-2.0; see
tests/vision/data/opencv_charuco/README.md), with the camera calibrated from them.

The reference is the board's pose from its chessboard corners (ChArUco's saddle points,
more accurate than marker corners, and independent of them). Measured against it:

- the board's pose from its 17 markers' corners, ArUco's subpixel corners against the
  estimator's edge-refined corners (:func:`refine_corners`): the refined corners must fit
  the rigid board better (lower RMS reprojection error) and give a pose within the
  issue's 0.5 deg;
- each marker alone (20 mm, ~30 px): the free single-marker pose, the weak case the
  estimator resolves with the sling; how often its better-fitting IPPE solution is the
  mirror one is reported.

Nothing is downloaded; the figures are printed (pytest -s).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np
import pytest

from slung_vision.camera.camera_file import read_camera_file
from slung_vision.camera.model import CameraIntrinsics, CameraPose
from slung_vision.pose.layout import MarkerLayout, MarkerSpec
from slung_vision.pose.markers import MarkerPoseConfig, MarkerPoseEstimator

DATA = Path(__file__).parent / 'data' / 'opencv_charuco'
FRAMES = [DATA / f'img_{k:02d}.jpg' for k in range(4)]
SQUARE_M, MARKER_M = 0.04, 0.02
REFERENCE_TARGET_DEG = 0.5


def rotation_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cosine = 0.5 * (float(np.trace(a.T @ b)) - 1.0)
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))


class BoardFit(NamedTuple):
    rotation: np.ndarray
    tvec_m: np.ndarray
    error_px: float


def fit(object_m: np.ndarray, image_px: np.ndarray, intrinsics: CameraIntrinsics) -> BoardFit:
    k, d = intrinsics.camera_matrix, intrinsics.distortion_vector
    _, rvec, tvec = cv2.solvePnP(object_m, image_px, k, d, flags=cv2.SOLVEPNP_SQPNP)
    rvec, tvec = cv2.solvePnPRefineLM(object_m, image_px, k, d, rvec, tvec)
    projected, _ = cv2.projectPoints(object_m, rvec, tvec, k, d)
    error = math.sqrt(float(np.mean(np.sum((projected.reshape(-1, 2) - image_px) ** 2, 1))))
    return BoardFit(cv2.Rodrigues(rvec)[0], tvec.reshape(3), error)


def read_grey(path: Path) -> np.ndarray:
    grey = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert grey is not None, path
    return np.asarray(grey)


def board_ids(board: cv2.aruco.CharucoBoard) -> list[int]:
    return [int(i) for i in np.asarray(board.getIds()).reshape(-1)]


def chessboard_reference(grey: np.ndarray, board: cv2.aruco.CharucoBoard,
                         intrinsics: CameraIntrinsics) -> BoardFit:
    """The board's pose from its ChArUco chessboard corners."""
    chess_px, chess_ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    corners_m = np.asarray(board.getChessboardCorners())[np.asarray(chess_ids).reshape(-1)]
    return fit(corners_m, np.asarray(chess_px).reshape(-1, 2).astype(float), intrinsics)


def marker_corners_m(board: cv2.aruco.CharucoBoard, marker_id: int) -> np.ndarray:
    index = board_ids(board).index(marker_id)
    return np.asarray(board.getObjPoints()[index], dtype=float).reshape(4, 3)


@pytest.fixture(scope='module')
def intrinsics() -> CameraIntrinsics:
    return read_camera_file(DATA / 'tutorial_camera_charuco.yml')


@pytest.fixture(scope='module')
def board() -> cv2.aruco.CharucoBoard:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250)
    return cv2.aruco.CharucoBoard((5, 7), SQUARE_M, MARKER_M, dictionary)


def estimator_for(intrinsics: CameraIntrinsics, board: cv2.aruco.CharucoBoard
                  ) -> MarkerPoseEstimator:
    """The estimator, for its detection: a layout with the board's ids (the box and the
    camera's pose play no part in detect())."""
    ids = board_ids(board)
    faces = ('downstream', 'upstream', 'port', 'starboard', 'top', 'bottom')
    layout = MarkerLayout('DICT_6X6_250', 0.3, 0.3, 0.3, tuple(
        MarkerSpec(i, faces[n % 6], MARKER_M, (0.11 * ((n // 6) % 3 - 1), 0.0))
        for n, i in enumerate(ids)))
    camera = CameraPose.look_at((1.0, 0.0, -0.5), (0.0, 0.0, -0.5))
    return MarkerPoseEstimator(MarkerPoseConfig(layout, intrinsics, camera, 0.5))


def test_frames_are_in_the_repository() -> None:
    assert all(frame.is_file() for frame in FRAMES)
    assert sum(frame.stat().st_size for frame in FRAMES) < 2_000_000


def test_refined_corners_fit_the_board_better_and_agree_with_the_chessboard(
        intrinsics: CameraIntrinsics, board: cv2.aruco.CharucoBoard) -> None:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    aruco = cv2.aruco.ArucoDetector(board.getDictionary(), params)
    estimator = estimator_for(intrinsics, board)
    for path in FRAMES:
        grey = read_grey(path)
        reference = chessboard_reference(grey, board, intrinsics)
        corners, ids, _ = aruco.detectMarkers(grey)
        raw = {int(i): np.asarray(q, dtype=float).reshape(4, 2)
               for q, i in zip(corners, np.asarray(ids).reshape(-1))}
        refined = estimator.detect(grey)
        assert set(refined) == set(raw) and len(raw) >= 15
        object_m = np.vstack([marker_corners_m(board, i) for i in raw])
        fits = {name: fit(object_m, np.vstack([found[i] for i in raw]), intrinsics)
                for name, found in (('aruco', raw), ('refined', refined))}
        angles = {name: rotation_angle_deg(f.rotation, reference.rotation)
                  for name, f in fits.items()}
        print(f'\n{path.name}: {len(raw)} markers; chessboard fit {reference.error_px:.3f} px; '
              + '; '.join(f'{name} corners: board fit {f.error_px:.3f} px, '
                          f'{angles[name]:.3f} deg and '
                          f'{1000 * np.linalg.norm(f.tvec_m - reference.tvec_m):.2f} mm '
                          'from the chessboard pose' for name, f in fits.items()))
        assert fits['refined'].error_px < fits['aruco'].error_px
        assert angles['refined'] < REFERENCE_TARGET_DEG


def test_single_marker_poses_on_real_frames(intrinsics: CameraIntrinsics,
                                            board: cv2.aruco.CharucoBoard) -> None:
    """Each 20 mm marker alone against the chessboard pose: reported, and the pose whose
    rotation is right must be one of IPPE's two (so the sling can pick it)."""
    estimator = estimator_for(intrinsics, board)
    half = 0.5 * MARKER_M
    square = np.array([[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0],
                       [-half, -half, 0.0]])
    k, d = intrinsics.camera_matrix, intrinsics.distortion_vector
    best_errors, either_errors, mirrored = [], [], 0
    for path in FRAMES:
        grey = read_grey(path)
        reference = chessboard_reference(grey, board, intrinsics)
        for marker_id, quad in estimator.detect(grey).items():
            corners_m = marker_corners_m(board, marker_id)
            centred = corners_m - corners_m.mean(axis=0)
            u, _, vt = np.linalg.svd(centred.T @ square)
            marker_to_board = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
            assert np.allclose(square @ marker_to_board.T, centred, atol=1e-9)
            _, rvecs, _, errors = cv2.solvePnPGeneric(square, quad, k, d,
                                                      flags=cv2.SOLVEPNP_IPPE_SQUARE)
            angles = [rotation_angle_deg(cv2.Rodrigues(r)[0] @ marker_to_board.T,
                                         reference.rotation) for r in rvecs]
            best = angles[int(np.argmin(np.asarray(errors).reshape(-1)))]
            best_errors.append(best)
            either_errors.append(min(angles))
            mirrored += best > min(angles) + 1e-9
    best_array, either_array = np.array(best_errors), np.array(either_errors)
    print(f'\nsingle markers: {len(best_array)}; better-fitting IPPE pose: median '
          f'{np.median(best_array):.2f} deg, max {best_array.max():.2f} deg, mirror one '
          f'chosen {mirrored} times; the right one of the two: median '
          f'{np.median(either_array):.2f} deg, max {either_array.max():.2f} deg')
    assert len(best_array) >= 60
    assert np.median(either_array) < 2.0
