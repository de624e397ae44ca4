"""The pose configuration file (the node's and slung-track's ``pose_file``), and the
estimator it describes.

Pure Python/numpy; no rclpy. The file (YAML; paths relative to its folder)::

    method: markers            # markers | planform (top/bottom camera) | axial_width
    camera_file: camera.yaml   # intrinsics (camera/camera_file.py, ROS or OpenCV layout)
    camera_pose: {view: axial, distance_m: 1.2}    # aimed at the box's rest centre
    #   or {view: side, distance_m: 1.0, target_m: [0, 0, -0.47]}
    #   or {position_m: [1.2, 0, -0.47], look_at_m: [0, 0, -0.47], up: [0, 0, 1]}
    marker_layout: markers.yaml          # markers: required; otherwise its box is used
    centre_distance_m: 0.47238
    reprojection_gate_px: 2.0            # markers only
    filter: none                         # none | alpha_beta
    background_image: empty.png          # planform / axial_width only, optional
    box_m: [0.22168, 0.16626, 0.16626]   # without a layout: the box (length, width, height)

Unknown keys are refused with their names.
"""
from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from slung_vision.camera.model import CameraIntrinsics, CameraPose, TunnelView, view_pose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.base import PoseEstimator
from slung_vision.pose.layout import MarkerLayout, read_layout

#: The 1/11 CONEX box (length, width, height) [m], used without a marker layout.
CONEX_BOX_M: tuple[float, float, float] = (0.22168, 0.16626, 0.16626)


class PoseMethod(enum.StrEnum):
    """How the pose is measured (a str: f-strings and reports show its value)."""

    MARKERS = 'markers'
    PLANFORM = 'planform'
    AXIAL_WIDTH = 'axial_width'


class FilterKind(enum.StrEnum):
    """The filter on the angles (:mod:`slung_vision.pose.filter`)."""

    NONE = 'none'
    ALPHA_BETA = 'alpha_beta'


@dataclass(frozen=True)
class PoseConfig:
    """A pose configuration file, read (see the module docstring)."""

    method: PoseMethod
    intrinsics: CameraIntrinsics
    camera_pose: CameraPose
    centre_distance_m: float
    layout: MarkerLayout | None = None
    box_m: tuple[float, float, float] = CONEX_BOX_M
    reprojection_gate_px: float = 2.0
    filter: FilterKind = FilterKind.NONE
    background_path: Path | None = None


_KEYS = {'method', 'camera_file', 'camera_pose', 'marker_layout', 'centre_distance_m',
         'reprojection_gate_px', 'filter', 'background_image', 'box_m'}
_POSE_KEYS = {'view', 'distance_m', 'target_m', 'position_m', 'look_at_m', 'up'}


def _vector(value: Any, where: str) -> np.ndarray:
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SlungVisionError(f'{where} must be three numbers') from None
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise SlungVisionError(f'{where} must be three finite numbers')
    return vector


def _number(data: Mapping[str, Any], key: str, where: str, default: float | None = None
            ) -> float:
    if key not in data:
        if default is None:
            raise SlungVisionError(f'{where}: missing key {key!r}')
        return default
    try:
        value = float(data[key])
    except (TypeError, ValueError):
        raise SlungVisionError(f'{where}: {key}={data[key]!r} must be a number') from None
    if not (math.isfinite(value) and value > 0.0):
        raise SlungVisionError(f'{where}: {key}={value!r} must be positive')
    return value


def camera_pose_from_mapping(data: Any, centre_distance_m: float, where: str) -> CameraPose:
    """``camera_pose`` of the file: a view (aimed at ``target_m``, default the box's rest
    centre (0, 0, -l)) or a position, a point looked at and an up direction."""
    if not isinstance(data, Mapping):
        raise SlungVisionError(f'{where}: camera_pose must be a mapping')
    unknown = set(data) - _POSE_KEYS
    if unknown:
        raise SlungVisionError(f'{where}: camera_pose has unknown keys {sorted(unknown)} '
                               f'(expected {sorted(_POSE_KEYS)})')
    if 'view' in data:
        if {'position_m', 'look_at_m', 'up'} & set(data):
            raise SlungVisionError(f'{where}: camera_pose takes view and distance_m, or '
                                   'position_m and look_at_m, not both')
        try:
            view = TunnelView(str(data['view']))
        except ValueError:
            raise SlungVisionError(f'{where}: camera_pose view {data["view"]!r} is not one of '
                                   f'{[v.value for v in TunnelView]}') from None
        target = _vector(data.get('target_m', (0.0, 0.0, -centre_distance_m)),
                         f'{where}: camera_pose target_m')
        return view_pose(view, _number(data, 'distance_m', f'{where}: camera_pose'), target)
    if not {'position_m', 'look_at_m'} <= set(data) or 'distance_m' in data \
            or 'target_m' in data:
        raise SlungVisionError(f'{where}: camera_pose needs view and distance_m, or '
                               'position_m and look_at_m (and optionally up)')
    return CameraPose.look_at(_vector(data['position_m'], f'{where}: camera_pose position_m'),
                              _vector(data['look_at_m'], f'{where}: camera_pose look_at_m'),
                              _vector(data.get('up', (0.0, 0.0, 1.0)), f'{where}: camera_pose up'))


def _read_intrinsics(path: Path, where: str) -> CameraIntrinsics:
    from slung_vision.camera.camera_file import read_camera_file

    if not path.is_file():
        raise SlungVisionError(f'{where}: camera_file {str(path)!r} does not exist: calibrate '
                               'the camera (slung-calibrate) and write its file there, or point '
                               'camera_file at its calibration')
    return read_camera_file(path)


def read_pose_config(path: str | Path) -> PoseConfig:
    """Read a pose configuration file (module docstring)."""
    path = Path(path)
    where = f'pose file {path}'
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise SlungVisionError(f'cannot read pose file {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise SlungVisionError(f'{where} is not valid YAML: {error}') from None
    if not isinstance(data, Mapping):
        raise SlungVisionError(f'{where}: expected a mapping with {sorted(_KEYS)}')
    unknown = set(data) - _KEYS
    if unknown:
        raise SlungVisionError(f'{where}: unknown keys {sorted(unknown)} (expected '
                               f'{sorted(_KEYS)})')
    for key in ('method', 'camera_file', 'camera_pose', 'centre_distance_m'):
        if key not in data:
            raise SlungVisionError(f'{where}: missing key {key!r}')
    try:
        method = PoseMethod(str(data['method']))
    except ValueError:
        raise SlungVisionError(f'{where}: method {data["method"]!r} is not one of '
                               f'{[m.value for m in PoseMethod]}') from None
    try:
        pose_filter = FilterKind(str(data.get('filter', 'none')))
    except ValueError:
        raise SlungVisionError(f'{where}: filter {data["filter"]!r} is not one of '
                               f'{[f.value for f in FilterKind]}') from None
    folder = path.parent
    centre_distance = _number(data, 'centre_distance_m', where)
    layout = (read_layout(folder / str(data['marker_layout']))
              if 'marker_layout' in data else None)
    if method is PoseMethod.MARKERS and layout is None:
        raise SlungVisionError(f'{where}: method markers needs marker_layout')
    box: tuple[float, ...]
    if layout is not None:
        box = (layout.box_length_m, layout.box_width_m, layout.box_height_m)
        if 'box_m' in data and not np.allclose(_vector(data['box_m'], f'{where}: box_m'), box):
            raise SlungVisionError(f'{where}: box_m differs from the marker layout\'s box')
    else:
        box = tuple(float(v) for v in _vector(data.get('box_m', CONEX_BOX_M), f'{where}: box_m'))
    background = data.get('background_image')
    if background is not None and method is PoseMethod.MARKERS:
        raise SlungVisionError(f'{where}: background_image is for planform/axial_width only')
    return PoseConfig(
        method=method, intrinsics=_read_intrinsics(folder / str(data['camera_file']), where),
        camera_pose=camera_pose_from_mapping(data['camera_pose'], centre_distance, where),
        centre_distance_m=centre_distance, layout=layout,
        box_m=(float(box[0]), float(box[1]), float(box[2])),
        reprojection_gate_px=_number(data, 'reprojection_gate_px', where, 2.0),
        filter=pose_filter,
        background_path=None if background is None else folder / str(background))


def build_estimator(config: PoseConfig) -> PoseEstimator:
    """The estimator of ``config``, with its filter."""
    from slung_vision.pose.filter import AlphaBetaFilter, FilteredEstimator

    estimator: PoseEstimator
    if config.method is PoseMethod.MARKERS:
        from slung_vision.pose.markers import MarkerPoseConfig, MarkerPoseEstimator

        assert config.layout is not None
        estimator = MarkerPoseEstimator(MarkerPoseConfig(
            config.layout, config.intrinsics, config.camera_pose, config.centre_distance_m,
            reprojection_gate_px=config.reprojection_gate_px))
    else:
        background = None
        if config.background_path is not None:
            import cv2

            background = cv2.imread(str(config.background_path), cv2.IMREAD_COLOR)
            if background is None:
                raise SlungVisionError(f'cannot read background_image {config.background_path}')
        length, width, height = config.box_m
        if config.method is PoseMethod.PLANFORM:
            from slung_vision.pose.planform import PlanformYawEstimator

            estimator = PlanformYawEstimator(config.intrinsics, config.camera_pose, length,
                                             width, height, config.centre_distance_m,
                                             background=background)
        else:
            from slung_vision.pose.axial_width import AxialWidthYawEstimator

            estimator = AxialWidthYawEstimator(config.intrinsics, config.camera_pose, length,
                                               width, height, config.centre_distance_m,
                                               background=background)
    if config.filter is FilterKind.ALPHA_BETA:
        return FilteredEstimator(estimator, AlphaBetaFilter())
    return estimator
