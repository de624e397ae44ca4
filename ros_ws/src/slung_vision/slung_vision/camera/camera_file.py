"""A camera's intrinsics in a YAML file: OpenCV's FileStorage layout or ROS camera_info.

:func:`read_camera_file` tells the two layouts apart and returns the
:class:`~slung_vision.camera.model.CameraIntrinsics`; :func:`write_camera_file` writes
either. OpenCV's layout is what ``cv2.FileStorage`` writes (``%YAML:1.0`` header,
``!!opencv-matrix`` tags, ``camera_matrix`` and ``distortion_coefficients`` with rows,
cols, dt, data); ROS's is camera_calibration_parsers' (``camera_name``,
``distortion_model: plumb_bob``, rectification and projection matrices). A file that
does not fit is refused with one line naming the key and what is wrong. No rclpy.
"""
from __future__ import annotations

import difflib
import enum
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import cv2
import numpy as np
import yaml

from slung_vision.camera.model import CameraIntrinsics
from slung_vision.errors import SlungVisionError


class CameraFileLayout(enum.Enum):
    """The YAML layouts of a camera file."""

    #: camera_calibration_parsers' layout (ROS camera_info).
    ROS = 'ros'
    #: cv2.FileStorage's layout (OpenCV's calibration sample).
    OPENCV = 'opencv'


class CameraFile(NamedTuple):
    """A camera file read: the intrinsics, the layout found and the camera's name."""

    intrinsics: CameraIntrinsics
    layout: CameraFileLayout
    camera_name: str


#: The distortion models read: plumb_bob (OpenCV's 5 coefficients) and
#: rational_polynomial (8) when its extra coefficients k4, k5, k6 are zero.
DISTORTION_MODELS: tuple[str, ...] = ('plumb_bob', 'rational_polynomial')

_TAG = re.compile(r'!!opencv-(matrix|nd-matrix)')


def _closest(key: str, found: Mapping[str, Any]) -> str:
    near = difflib.get_close_matches(key, [str(k) for k in found], n=1, cutoff=0.6)
    return f' (found {near[0]!r}: a typo?)' if near else ''


def _require(document: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in document:
        raise SlungVisionError(f'{where}: missing key {key!r}{_closest(key, document)}')
    return document[key]


def _load(path: Path) -> tuple[dict[str, Any], bool]:
    """The YAML document (OpenCV's header and tags stripped) and whether it had them."""
    try:
        text = path.read_text(encoding='utf-8')
    except UnicodeDecodeError as error:
        raise SlungVisionError(f'camera file {str(path)!r} is not text: {error}') from None
    opencv_marks = text.lstrip().startswith('%YAML') or bool(_TAG.search(text))
    lines = [line for line in text.splitlines() if not line.lstrip().startswith('%YAML')]
    cleaned = _TAG.sub('', '\n'.join(lines))
    try:
        document = yaml.safe_load(cleaned)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        at = f' at line {mark.line + 1}' if mark is not None else ''
        raise SlungVisionError(f'camera file {str(path)!r} is not valid YAML{at}') from None
    if not isinstance(document, dict):
        raise SlungVisionError(f'camera file {str(path)!r} must be a YAML mapping of keys')
    return document, opencv_marks


def _matrix(document: Mapping[str, Any], key: str, where: str,
            shapes: tuple[tuple[int, int], ...]) -> np.ndarray:
    """A ``{rows, cols, data}`` matrix of one of ``shapes``."""
    node = _require(document, key, where)
    if not isinstance(node, dict):
        raise SlungVisionError(f'{where}: {key} must be a mapping with rows, cols and data')
    rows = _require(node, 'rows', f'{where}: {key}')
    cols = _require(node, 'cols', f'{where}: {key}')
    data = _require(node, 'data', f'{where}: {key}')
    if not isinstance(rows, int) or not isinstance(cols, int):
        raise SlungVisionError(f'{where}: {key} rows and cols must be integers')
    if (rows, cols) not in shapes:
        wanted = ' or '.join(f'{r} x {c}' for r, c in shapes)
        raise SlungVisionError(f'{where}: {key} is {rows} x {cols}; it must be {wanted}')
    if not isinstance(data, list) or len(data) != rows * cols:
        raise SlungVisionError(f'{where}: {key} data must be a list of {rows * cols} numbers '
                               f'({rows} x {cols})')
    try:
        values = np.array([float(value) for value in data])
    except (TypeError, ValueError):
        raise SlungVisionError(f'{where}: {key} data must be numbers') from None
    if not np.all(np.isfinite(values)):
        raise SlungVisionError(f'{where}: {key} data must be finite numbers')
    return values.reshape(rows, cols)


def _size(document: Mapping[str, Any], key: str, where: str) -> int:
    value = _require(document, key, where)
    if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
        raise SlungVisionError(f'{where}: {key}={value!r} must be a positive integer')
    return value


def _intrinsics(document: Mapping[str, Any], where: str, distortion: np.ndarray,
                model: str) -> CameraIntrinsics:
    width = _size(document, 'image_width', where)
    height = _size(document, 'image_height', where)
    k = _matrix(document, 'camera_matrix', where, ((3, 3),))
    if k[0, 1] != 0.0 or k[1, 0] != 0.0 or not np.array_equal(k[2], [0.0, 0.0, 1.0]):
        raise SlungVisionError(f'{where}: camera_matrix must be [[fx, 0, cx], [0, fy, cy], '
                               f'[0, 0, 1]] (no skew); got {k.tolist()}')
    for name, value in (('fx', k[0, 0]), ('fy', k[1, 1])):
        if not value > 0.0:
            raise SlungVisionError(f'{where}: camera_matrix {name}={float(value)!r} must be a '
                                   'positive focal length in pixels')
    coefficients = distortion.reshape(-1)
    if coefficients.size == 4:
        coefficients = np.append(coefficients, 0.0)
    if coefficients.size > 5 and np.any(coefficients[5:] != 0.0):
        raise SlungVisionError(
            f'{where}: {model} distortion with {coefficients.size} coefficients has '
            f'non-zero terms beyond k1 k2 p1 p2 k3 ({coefficients[5:].tolist()}); only the '
            'plumb_bob model is supported: recalibrate with 5 coefficients')
    try:
        return CameraIntrinsics(width, height, float(k[0, 0]), float(k[1, 1]),
                                float(k[0, 2]), float(k[1, 2]),
                                tuple(float(c) for c in coefficients[:5]))
    except SlungVisionError as error:
        raise SlungVisionError(f'{where}: {error}') from None


def _read_ros(document: Mapping[str, Any], where: str) -> CameraFile:
    model = _require(document, 'distortion_model', where)
    if model not in DISTORTION_MODELS:
        raise SlungVisionError(f'{where}: distortion_model {model!r} is not supported; '
                               f'it must be one of {", ".join(DISTORTION_MODELS)}')
    shapes = ((1, 5), (5, 1)) if model == 'plumb_bob' else ((1, 8), (8, 1))
    distortion = _matrix(document, 'distortion_coefficients', where, shapes)
    if 'rectification_matrix' in document:
        rectification = _matrix(document, 'rectification_matrix', where, ((3, 3),))
        if not np.allclose(rectification, np.eye(3), atol=1e-9):
            raise SlungVisionError(f'{where}: rectification_matrix is not the identity (a '
                                   'stereo camera?); only a monocular camera is supported')
    if 'projection_matrix' in document:
        _matrix(document, 'projection_matrix', where, ((3, 4),))
    name = document.get('camera_name', '')
    return CameraFile(_intrinsics(document, where, distortion, str(model)),
                      CameraFileLayout.ROS, '' if name is None else str(name))


def _read_opencv(document: Mapping[str, Any], where: str) -> CameraFile:
    shapes = tuple((r, c) for n in (4, 5, 8, 12, 14) for r, c in ((1, n), (n, 1)))
    distortion = _matrix(document, 'distortion_coefficients', where, shapes)
    name = document.get('camera_name', '')
    return CameraFile(_intrinsics(document, where, distortion, 'OpenCV'),
                      CameraFileLayout.OPENCV, '' if name is None else str(name))


def read_camera_file_details(path: str | Path) -> CameraFile:
    """Read a camera file in either layout: the intrinsics, the layout and the name.

    The layout is OpenCV's when the file has OpenCV's ``%YAML:1.0`` header or
    ``!!opencv-matrix`` tags or its ``camera_matrix`` has ``dt``; ROS's otherwise.

    Raises
    ------
    SlungVisionError
        One line naming the file and the key that is missing or wrong: a missing key,
        a matrix of the wrong shape, a distortion model other than plumb_bob (or
        rational_polynomial with non-zero k4..k6), a non-positive focal length.
    """
    file_path = Path(path)
    if not file_path.is_file():
        raise SlungVisionError(f'camera file {str(file_path)!r} does not exist')
    document, opencv_marks = _load(file_path)
    where = f'camera file {str(file_path)!r}'
    matrix = document.get('camera_matrix')
    if opencv_marks or (isinstance(matrix, dict) and 'dt' in matrix):
        return _read_opencv(document, where)
    return _read_ros(document, where)


def read_camera_file(path: str | Path) -> CameraIntrinsics:
    """The intrinsics in a camera file of either layout (see :func:`read_camera_file_details`)."""
    return read_camera_file_details(path).intrinsics


def _ros_matrix(rows: int, cols: int, values: np.ndarray) -> dict[str, Any]:
    return {'rows': rows, 'cols': cols,
            'data': [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]}


def ros_camera_info(intrinsics: CameraIntrinsics, camera_name: str) -> dict[str, Any]:
    """The ROS camera_info YAML document of a monocular camera.

    The rectification is the identity and the projection matrix is ``[K | 0]`` (the
    rectified image keeps the camera's focal lengths and principal point).
    """
    k = intrinsics.camera_matrix
    return {
        'image_width': intrinsics.width_px,
        'image_height': intrinsics.height_px,
        'camera_name': camera_name,
        'camera_matrix': _ros_matrix(3, 3, k),
        'distortion_model': 'plumb_bob',
        'distortion_coefficients': _ros_matrix(1, 5, intrinsics.distortion_vector),
        'rectification_matrix': _ros_matrix(3, 3, np.eye(3)),
        'projection_matrix': _ros_matrix(3, 4, np.hstack([k, np.zeros((3, 1))])),
    }


def write_camera_file(path: str | Path, intrinsics: CameraIntrinsics,
                      layout: CameraFileLayout | str = CameraFileLayout.ROS,
                      camera_name: str = 'camera') -> Path:
    """Write the intrinsics as YAML in ROS's (default) or OpenCV's layout.

    The OpenCV layout is written by ``cv2.FileStorage`` itself, so OpenCV reads it back;
    the path must then end in ``.yaml`` or ``.yml``. Returns the path written.
    """
    try:
        chosen = CameraFileLayout(layout)
    except ValueError:
        raise SlungVisionError(f'camera file layout {layout!r} must be ros or opencv') from None
    if not re.fullmatch(r'[A-Za-z0-9_.\-]*', camera_name):
        raise SlungVisionError(f'camera_name {camera_name!r} must be letters, digits, _ . -')
    out = Path(path)
    if chosen is CameraFileLayout.ROS:
        out.write_text(yaml.safe_dump(ros_camera_info(intrinsics, camera_name),
                                      sort_keys=False, default_flow_style=None),
                       encoding='utf-8')
        return out
    if out.suffix.lower() not in ('.yaml', '.yml'):
        raise SlungVisionError(f'camera file {str(out)!r} must end in .yaml or .yml')
    storage = cv2.FileStorage(str(out), cv2.FILE_STORAGE_WRITE)
    try:
        storage.write('image_width', intrinsics.width_px)
        storage.write('image_height', intrinsics.height_px)
        if camera_name:
            storage.write('camera_name', camera_name)
        storage.write('camera_matrix', intrinsics.camera_matrix)
        storage.write('distortion_coefficients',
                      intrinsics.distortion_vector.reshape(1, 5).copy())
    finally:
        storage.release()
    return out


def describe_intrinsics(intrinsics: CameraIntrinsics) -> str:
    """One line: fx, fy, cx, cy [px] and the distortion."""
    names = ('k1', 'k2', 'p1', 'p2', 'k3')
    distortion = ' '.join(f'{n}={v:+.5f}' for n, v in zip(names, intrinsics.distortion))
    return (f'fx={intrinsics.fx_px:.3f} fy={intrinsics.fy_px:.3f} '
            f'cx={intrinsics.cx_px:.3f} cy={intrinsics.cy_px:.3f} px, {distortion}')


__all__ = ['DISTORTION_MODELS', 'CameraFile', 'CameraFileLayout', 'describe_intrinsics',
           'read_camera_file', 'read_camera_file_details', 'ros_camera_info',
           'write_camera_file']
