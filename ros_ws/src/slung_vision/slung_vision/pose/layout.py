"""The fiducial markers on the box: which ids, how big, on which face and where.

Pure numpy/OpenCV; no rclpy. The renderer textures the markers of a
:class:`MarkerLayout` onto the box, and the pose estimator matches what it detects to
the same corners, so both read one file. The file (YAML)::

    dictionary: DICT_4X4_50        # any cv2.aruco predefined dictionary (ArUco, AprilTag)
    box_length_m: 0.2217           # the box, body x (along the stream at yaw 0)
    box_width_m: 0.1663            # body y
    box_height_m: 0.1663           # body z
    markers:
      - {id: 0, face: upstream, size_m: 0.08, offset_m: [0.0, 0.0]}
      - {id: 1, face: starboard, size_m: 0.08}

A face is named by where it looks at zero yaw: ``downstream`` (+x), ``upstream`` (-x),
``port`` (+y), ``starboard`` (-y), ``top`` (+z), ``bottom`` (-z). ``offset_m`` moves the
marker's centre on its face, in the face's own (right, up) axes as seen from outside
the box; ``size_m`` is the marker's black square, edge to edge. Corners are in ArUco's
order, seen from outside: top-left, top-right, bottom-right, bottom-left.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from slung_vision.errors import SlungVisionError

#: Each face's outward normal and its (right, up) axes seen from outside, body frame.
FACE_AXES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float],
                           tuple[float, float, float]]] = {
    'downstream': ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    'upstream': ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    'port': ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    'starboard': ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    'top': ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0)),
    'bottom': ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
}

_LAYOUT_KEYS = {'dictionary', 'box_length_m', 'box_width_m', 'box_height_m', 'markers'}
_MARKER_KEYS = {'id', 'face', 'size_m', 'offset_m'}


@dataclass(frozen=True)
class MarkerSpec:
    """One marker on the box.

    Attributes
    ----------
    marker_id : int
        Its id in the layout's dictionary.
    face : str
        One of :data:`FACE_AXES`.
    size_m : float
        Edge of the black square [m].
    offset_m : tuple of float
        Centre on the face, (right, up) seen from outside [m].
    """

    marker_id: int
    face: str
    size_m: float
    offset_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class MarkerLayout:
    """The box and the markers on it (see the module docstring for the file)."""

    dictionary: str
    box_length_m: float
    box_width_m: float
    box_height_m: float
    markers: tuple[MarkerSpec, ...]

    def __post_init__(self) -> None:
        if not hasattr(cv2.aruco, self.dictionary) or not self.dictionary.startswith('DICT_'):
            raise SlungVisionError(f'marker dictionary {self.dictionary!r} is not one of '
                                   "cv2.aruco's predefined dictionaries (DICT_4X4_50, "
                                   'DICT_APRILTAG_36h11, ...)')
        for name in ('box_length_m', 'box_width_m', 'box_height_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SlungVisionError(f'marker layout {name}={value!r} must be positive')
        if not self.markers:
            raise SlungVisionError('marker layout has no markers')
        ids = [m.marker_id for m in self.markers]
        if len(set(ids)) != len(ids):
            raise SlungVisionError(f'marker layout repeats an id: {sorted(ids)}')
        capacity = self.aruco_dictionary().bytesList.shape[0]
        for marker in self.markers:
            self._check_marker(marker, capacity)

    def _check_marker(self, marker: MarkerSpec, capacity: int) -> None:
        if not 0 <= marker.marker_id < capacity:
            raise SlungVisionError(f'marker id {marker.marker_id} is not in {self.dictionary} '
                                   f'(ids 0 to {capacity - 1})')
        if marker.face not in FACE_AXES:
            raise SlungVisionError(f'marker {marker.marker_id}: face {marker.face!r} is not '
                                   f'one of {sorted(FACE_AXES)}')
        if not (math.isfinite(marker.size_m) and marker.size_m > 0.0):
            raise SlungVisionError(f'marker {marker.marker_id}: size_m={marker.size_m!r} '
                                   'must be positive')
        half_right, half_up = self.face_half_extents_m(marker.face)
        right, up = marker.offset_m
        half = 0.5 * marker.size_m
        if abs(right) + half > half_right + 1e-12 or abs(up) + half > half_up + 1e-12:
            raise SlungVisionError(
                f'marker {marker.marker_id} ({marker.size_m} m at {marker.offset_m} m) does '
                f'not fit on the {marker.face} face ({2 * half_right:.4g} x '
                f'{2 * half_up:.4g} m)')

    def aruco_dictionary(self) -> Any:
        """The cv2.aruco dictionary the markers are drawn from."""
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    @property
    def half_size_m(self) -> np.ndarray:
        """Half the box's (length, width, height) [m], shape (3,)."""
        return 0.5 * np.array([self.box_length_m, self.box_width_m, self.box_height_m])

    def face_half_extents_m(self, face: str) -> tuple[float, float]:
        """Half the face's extent along its (right, up) axes [m]."""
        _, right, up = FACE_AXES[face]
        half = self.half_size_m
        return (float(np.abs(np.asarray(right)) @ half), float(np.abs(np.asarray(up)) @ half))

    def marker(self, marker_id: int) -> MarkerSpec:
        """The marker with ``marker_id``; KeyError if the layout has none."""
        for marker in self.markers:
            if marker.marker_id == marker_id:
                return marker
        raise KeyError(marker_id)

    def corners_body_m(self, marker: MarkerSpec) -> np.ndarray:
        """The marker's four corners in the body frame [m], shape (4, 3), in ArUco's order
        (top-left, top-right, bottom-right, bottom-left seen from outside)."""
        normal, right, up = (np.asarray(v) for v in FACE_AXES[marker.face])
        centre = (normal * (np.abs(normal) @ self.half_size_m) + right * marker.offset_m[0]
                  + up * marker.offset_m[1])
        half = 0.5 * marker.size_m
        signs = ((-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))
        return np.array([centre + half * (sr * right + su * up) for sr, su in signs])

    def face_normal_body(self, face: str) -> np.ndarray:
        """The face's outward normal in the body frame, shape (3,)."""
        return np.asarray(FACE_AXES[face][0], dtype=float)


def layout_from_mapping(data: Mapping[str, Any], where: str = 'marker layout') -> MarkerLayout:
    """A layout from a parsed YAML mapping; unknown keys are refused with their names."""
    if not isinstance(data, Mapping):
        raise SlungVisionError(f'{where}: expected a mapping with {sorted(_LAYOUT_KEYS)}')
    unknown = set(data) - _LAYOUT_KEYS
    missing = _LAYOUT_KEYS - set(data)
    if unknown or missing:
        raise SlungVisionError(f'{where}: unknown keys {sorted(unknown)}, missing keys '
                               f'{sorted(missing)} (expected {sorted(_LAYOUT_KEYS)})')
    markers = []
    if not isinstance(data['markers'], list):
        raise SlungVisionError(f'{where}: markers must be a list')
    for index, entry in enumerate(data['markers']):
        if not isinstance(entry, Mapping):
            raise SlungVisionError(f'{where}: markers[{index}] must be a mapping')
        bad = set(entry) - _MARKER_KEYS
        if bad or not {'id', 'face', 'size_m'} <= set(entry):
            raise SlungVisionError(
                f'{where}: markers[{index}] must have id, face, size_m and optionally '
                f'offset_m; unknown keys {sorted(bad)}')
        offset = entry.get('offset_m', (0.0, 0.0))
        try:
            offset_pair = (float(offset[0]), float(offset[1]))
            if len(offset) != 2:
                raise ValueError
            markers.append(MarkerSpec(int(entry['id']), str(entry['face']),
                                      float(entry['size_m']), offset_pair))
        except (TypeError, ValueError, IndexError) as error:
            raise SlungVisionError(f'{where}: markers[{index}] has a value of the wrong kind '
                                   f'({error or "offset_m must be two numbers"})') from None
    try:
        return MarkerLayout(str(data['dictionary']), float(data['box_length_m']),
                            float(data['box_width_m']), float(data['box_height_m']),
                            tuple(markers))
    except (TypeError, ValueError) as error:
        raise SlungVisionError(f'{where}: {error}') from None


def read_layout(path: str | Path) -> MarkerLayout:
    """Read a marker layout YAML file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise SlungVisionError(f'cannot read marker layout {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise SlungVisionError(f'marker layout {path} is not valid YAML: {error}') from None
    return layout_from_mapping(data, where=f'marker layout {path}')


def write_layout(path: str | Path, layout: MarkerLayout) -> None:
    """Write ``layout`` as the YAML file :func:`read_layout` reads."""
    data = {
        'dictionary': layout.dictionary, 'box_length_m': layout.box_length_m,
        'box_width_m': layout.box_width_m, 'box_height_m': layout.box_height_m,
        'markers': [{'id': m.marker_id, 'face': m.face, 'size_m': m.size_m,
                     'offset_m': list(m.offset_m)} for m in layout.markers],
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))
