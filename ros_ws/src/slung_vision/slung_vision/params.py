"""The vision parameters, named once: for the node, for ``slung-track``/``slung-drag``
and for the YAML files in ``slung_vision/config/``.

Pure Python; no rclpy. The node declares each :class:`ParamSpec` as a ROS parameter
(with its description, unit and range), the tools turn each into a command-line
option (``threshold_method`` -> ``--threshold-method``), and both build the same
:class:`~slung_vision.tracking.TrackerConfig` with :func:`tracker_config`, so a
parameter file means the same thing to the node and to the offline tool.
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slung_sim.parameter_files import read_parameter_file
from slung_vision.errors import SlungVisionError
from slung_vision.tracking import (
    BackgroundDetection,
    Detection,
    HsvDetection,
    TemplateDetection,
    ThresholdDetection,
    TrackerConfig,
)

#: Scopes: 'track' parameters are shared by the node and slung-track (and slung-drag);
#: 'drag' ones by the node and slung-drag; 'node' ones are the node's alone.
SCOPES = ('track', 'drag', 'node')


@dataclass(frozen=True)
class ParamSpec:
    """One parameter.

    Attributes
    ----------
    name : str
        ROS parameter name (also the YAML key; the CLI option is ``--name-with-dashes``).
    default : bool, int, float, str or tuple of int
        Default value; its type is the parameter's type.
    description : str
        What it is, with its unit.
    scope : str
        One of :data:`SCOPES`.
    low, high : float or None
        Inclusive range of a number (None: unbounded).
    choices : tuple of str
        Allowed values of a string parameter (empty: any).
    read_only : bool
        False for the few a running node may change (thresholds and gates).
    """

    name: str
    default: Any
    description: str
    scope: str = 'track'
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True


NAN = math.nan

PARAMETERS: tuple[ParamSpec, ...] = (
    # -- detection --
    ParamSpec('detector', 'auto', "How the load is told from the background; 'auto' finds "
              'the blob that swings about the pivot and picks the detector that finds it best.',
              choices=('auto', 'threshold', 'hsv', 'background', 'template')),
    ParamSpec('threshold_method', 'otsu', "Threshold: 'otsu' (per frame) or 'fixed'.",
              choices=('otsu', 'fixed')),
    ParamSpec('threshold_polarity', 'dark', 'Load darker or brighter than the background.',
              choices=('dark', 'bright')),
    ParamSpec('threshold_level', 100.0, 'Fixed threshold grey level [0..255 grey levels].',
              low=0.0, high=255.0, read_only=False),
    ParamSpec('min_contrast', 25.0, 'Least load-to-surroundings contrast [grey levels].',
              low=0.0, high=255.0, read_only=False),
    ParamSpec('hsv_lower', (5, 120, 80), 'HSV range lower bound (H 0..179, S, V 0..255) [-].'),
    ParamSpec('hsv_upper', (25, 255, 255), 'HSV range upper bound (H 0..179, S, V 0..255) [-].'),
    ParamSpec('background_path', '', 'Image of the empty view; empty = learn it as the median '
              'of background_frames frames spread over the video.'),
    ParamSpec('background_difference', 30.0, 'Difference from the background that is the load '
              '[grey levels].', low=1.0, high=255.0),
    ParamSpec('background_frames', 60, 'Frames sampled to learn the background [-].',
              low=3, high=100000),
    ParamSpec('template_path', '', 'Image of the load, centred on it (template detector).'),
    ParamSpec('template_min_score', 0.6, 'Least normalised correlation accepted [-].',
              low=1e-6, high=1.0, read_only=False),
    # -- geometry --
    ParamSpec('roi', (0, 0, 0, 0), 'Region of interest x, y, width, height; all 0 = whole '
              'frame [px].'),
    ParamSpec('pivot_u_px', NAN, 'Pivot pixel column; NaN = not given (calibrate) [px].'),
    ParamSpec('pivot_v_px', NAN, 'Pivot pixel row; NaN = not given (calibrate) [px].'),
    ParamSpec('calibrate_pivot', False, 'Find the pivot from the arc of the centroids over '
              'the first calibration_frames frames (overrides the pivot pixel).'),
    ParamSpec('calibration_frames', 300, 'Frames used to calibrate the pivot, 0 = all [-].',
              low=0, high=10 ** 7),
    ParamSpec('camera_view', 'axial', "'axial' (along the tunnel axis: swing angle) or 'side' "
              '(across it: trailing angle).', choices=('axial', 'side')),
    ParamSpec('angle_sign', 1, '+1 when image-right is tunnel +y (axial, camera looking '
              'upstream) or downstream (side view); else -1 [-].', low=-1, high=1),
    ParamSpec('pose_file', '', 'Pose configuration (YAML: method markers, planform or '
              'axial_width; the camera file and its pose in the tunnel; the marker layout): '
              'measure the yaw (and pitch) too; empty = the swing only. See docs/vision.md.'),
    ParamSpec('stabilise', True, "Follow the camera's motion against the first frame "
              '(background features, RANSAC similarity) and measure in its coordinates; '
              'a plain background leaves it off, said in the report.'),
    # -- blob gates --
    ParamSpec('opening_px', 5, 'Opening diameter that removes the sling and thin clutter [px].',
              low=0, high=101),
    ParamSpec('edge_margin_px', 3, 'Dilation of the blob for the edge-aware centroid [px].',
              low=0, high=50),
    ParamSpec('min_area_px', 30.0, 'Smallest load area [px^2].', low=1.0, high=1e8,
              read_only=False),
    ParamSpec('max_area_px', 0.0, 'Largest load area, 0 = no limit [px^2].', low=0.0, high=1e8,
              read_only=False),
    ParamSpec('expected_area_px', 0.0, 'Load area when known, 0 = learn it [px^2].',
              low=0.0, high=1e8),
    ParamSpec('expected_radius_px', 0.0, 'Pivot-to-centroid distance when known, 0 = learn '
              'it (auto: from the motion) [px].', low=0.0, high=1e8),
    ParamSpec('static_window_s', 5.0, 'A centroid that stays within 1 px this long while '
              'something moves elsewhere is a static lock (several swing periods) [s].',
              low=0.1, high=1e6),
    ParamSpec('area_tolerance', 0.25, 'Relative area change accepted [-].', low=1e-3, high=10.0,
              read_only=False),
    ParamSpec('shape_tolerance', 0.15, 'Rectangularity change accepted [-].', low=1e-3, high=1.0,
              read_only=False),
    ParamSpec('radius_tolerance', 0.1, 'Relative pivot-distance change accepted, 0 = off '
              '(flexible tether) [-].', low=0.0, high=10.0, read_only=False),
    ParamSpec('max_jump_px', 0.0, 'Largest distance from the predicted position, 0 = auto [px].',
              low=0.0, high=1e6, read_only=False),
    ParamSpec('min_confidence', 0.3, 'Frames below this confidence are lost [-].',
              low=0.0, high=1.0, read_only=False),
    # -- time --
    ParamSpec('start_time_s', 0.0, 'Added to every frame time (stamps are >= 0) [s].', low=0.0,
              high=1e12),
    ParamSpec('fps_fallback', 0.0, 'Frame rate when the video declares none, 0 = none [1/s].',
              low=0.0, high=1e5),
    ParamSpec('annotate_path', '', 'Write an annotated copy of the video here '
              '(.avi/.mp4/.mov/.mkv); empty = off.'),
    # -- drag from the trailing angle --
    ParamSpec('mass_kg', 0.0, 'Load mass m, 0 = no drag estimate [kg].', scope='drag',
              low=0.0, high=1e6),
    ParamSpec('air_density_kg_m3', 1.225, 'Air density rho [kg/m^3].', scope='drag',
              low=1e-6, high=1e4),
    ParamSpec('freestream_speed_m_s', 0.0, 'Freestream speed U [m/s].', scope='drag',
              low=0.0, high=1e4),
    ParamSpec('reference_area_m2', 0.0, 'Reference area S_ref of C_D [m^2].', scope='drag',
              low=0.0, high=1e6),
    ParamSpec('gravity_m_s2', 9.80665, 'Gravitational acceleration g [m/s^2].', scope='drag',
              low=1e-3, high=1e3),
    ParamSpec('drag_window_s', 2.0, 'Averaging window of the drag estimate [s].', scope='drag',
              low=1e-3, high=1e6),
    # -- node only --
    ParamSpec('video_path', '', 'The recorded video to track (any container FFmpeg '
              'decodes: .avi, .mp4, .mkv, .mov, .webm).', scope='node'),
    ParamSpec('realtime', True, 'Play at the video frame rate (true) or as fast as possible.',
              scope='node'),
    ParamSpec('publish_image', False, 'Also publish each frame as sensor_msgs/Image.',
              scope='node'),
    ParamSpec('camera_frame_id', 'camera_optical', 'frame_id of TrackedAngle and Image.',
              scope='node'),
    ParamSpec('tunnel_frame_id', 'tunnel', 'frame_id of LoadState.', scope='node'),
    ParamSpec('centre_distance_m', 0.0, 'Pivot to load centre l, for LoadState positions; '
              '0 = positions NaN [m].', scope='node', low=0.0, high=1e3),
    ParamSpec('exit_when_done', True, 'Shut the node down after the last frame.', scope='node'),
    ParamSpec('playback_speed', 1.0, 'Playback speed with realtime: true, times real time [-].',
              scope='node', low=1e-3, high=1e3),
    ParamSpec('discovery_wait_s', 5.0, 'With wait_for_subscribers 0: longest wait before '
              'the first frame for running subscribers to be discovered (typically 0.1 s; '
              'a missed Fast DDS announcement costs its 3 s period); the node starts as '
              'soon as the matched count settles [s].', scope='node', low=0.0, high=60.0),
    ParamSpec('wait_for_subscribers', 0, 'Matched subscriptions on TrackedAngle and LoadState '
              'together to wait for before the first frame [-].', scope='node',
              low=0, high=1000),
)

SPECS: dict[str, ParamSpec] = {spec.name: spec for spec in PARAMETERS}


def defaults(scopes: tuple[str, ...] = SCOPES) -> dict[str, Any]:
    """The default value of every parameter in ``scopes``."""
    return {spec.name: spec.default for spec in PARAMETERS if spec.scope in scopes}


def check_value(name: str, value: Any) -> Any:
    """Check one parameter value against its spec and return it with the spec's type.

    Raises
    ------
    SlungVisionError
        Unknown name, wrong type, value outside its range or choices.
    """
    if name not in SPECS:
        raise SlungVisionError(f'unknown vision parameter {name!r}')
    spec = SPECS[name]
    default = spec.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise SlungVisionError(f'{name}={value!r} must be true or false')
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(default) \
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise SlungVisionError(f'{name}={value!r} must be {len(default)} integers')
        return tuple(int(v) for v in value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise SlungVisionError(f'{name}={value!r} must be a string')
        if spec.choices and value not in spec.choices:
            raise SlungVisionError(f'{name}={value!r} must be one of {", ".join(spec.choices)}')
        return value
    if isinstance(default, int):
        if not isinstance(value, int) or isinstance(value, bool):
            raise SlungVisionError(f'{name}={value!r} must be an integer')
        number: float = int(value)
    else:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise SlungVisionError(f'{name}={value!r} must be a number')
        number = float(value)
        if math.isnan(number) and math.isnan(default):
            return number   # NaN is the "not given" of the pivot
        if not math.isfinite(number):
            raise SlungVisionError(f'{name}={value!r} must be finite')
    if ((spec.low is not None and number < spec.low)
            or (spec.high is not None and number > spec.high)):
        raise SlungVisionError(f'{name}={value!r} must be in [{spec.low}, {spec.high}]')
    if name == 'angle_sign' and number == 0:
        raise SlungVisionError('angle_sign=0 must be +1 or -1')
    return number


def load_parameter_file(path: str | Path, scopes: tuple[str, ...] = SCOPES) -> dict[str, Any]:
    """Read a ROS 2 parameter file (``<node or /**>: ros__parameters: ...``).

    Sections are merged in file order; only names of ``scopes`` are accepted, and every
    value is checked.

    Raises
    ------
    SlungVisionError
        Missing file, not YAML, no ``ros__parameters``, unknown name or bad value.
    """
    file_path = Path(path)
    allowed = {spec.name for spec in PARAMETERS if spec.scope in scopes}
    values = read_parameter_file(file_path, allowed, SlungVisionError)
    try:
        return {name: check_value(name, value) for name, value in values.items()}
    except SlungVisionError as error:
        raise SlungVisionError(f'parameter file {str(file_path)!r}: {error}') from None


def tracker_config(values: Mapping[str, Any]) -> TrackerConfig:
    """Build the tracker's configuration from parameter values (missing ones: defaults).

    The pivot is taken as given and a background detector without ``background_path``
    has no image yet: :class:`~slung_vision.session.TrackingSession` calibrates the
    pivot and learns the background from the video when asked.
    """
    merged = defaults(('track',))
    merged.update({k: v for k, v in values.items() if k in merged})
    p = {name: check_value(name, value) for name, value in merged.items()}
    detector = p['detector']
    detection: Detection
    if detector in ('threshold', 'auto'):
        # auto: a placeholder that the session replaces with the detector it chooses.
        detection = ThresholdDetection(method=p['threshold_method'],
                                       polarity=p['threshold_polarity'],
                                       level=p['threshold_level'], min_contrast=p['min_contrast'])
    elif detector == 'hsv':
        detection = HsvDetection(lower=p['hsv_lower'], upper=p['hsv_upper'])
    elif detector == 'background':
        detection = BackgroundDetection(background_path=p['background_path'],
                                        difference_threshold=p['background_difference'])
    else:
        detection = TemplateDetection(template_path=p['template_path'],
                                      min_score=p['template_min_score'])
    roi = None if tuple(p['roi']) == (0, 0, 0, 0) else tuple(p['roi'])
    return TrackerConfig(
        detection=detection, pivot_u_px=p['pivot_u_px'], pivot_v_px=p['pivot_v_px'], roi=roi,
        camera_view=p['camera_view'], angle_sign=int(p['angle_sign']),
        opening_px=int(p['opening_px']), edge_margin_px=int(p['edge_margin_px']),
        min_area_px=p['min_area_px'], max_area_px=p['max_area_px'],
        expected_area_px=p['expected_area_px'], expected_radius_px=p['expected_radius_px'],
        area_tolerance=p['area_tolerance'],
        shape_tolerance=p['shape_tolerance'], radius_tolerance=p['radius_tolerance'],
        max_jump_px=p['max_jump_px'], min_confidence=p['min_confidence'])


def require_pivot(values: Mapping[str, Any]) -> None:
    """Raise unless the pivot pixel is given or is to be calibrated."""
    given = [math.isfinite(values.get(name, NAN)) for name in ('pivot_u_px', 'pivot_v_px')]
    if given[0] != given[1]:
        raise SlungVisionError('give both pivot_u_px and pivot_v_px, or neither')
    if not given[0] and not values.get('calibrate_pivot', False):
        raise SlungVisionError(
            'the pivot pixel is not given: set pivot_u_px and pivot_v_px, or calibrate_pivot')


# -- command line -----------------------------------------------------------------------

def _option(name: str) -> str:
    return '--' + name.replace('_', '-')


def _int_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a comma-separated list of integers') from None


def add_arguments(parser: argparse.ArgumentParser, scopes: tuple[str, ...]) -> None:
    """Add one option per parameter of ``scopes`` (default None: "not given"), and
    ``--params FILE`` for a ROS 2 parameter file."""
    parser.add_argument('--params', metavar='FILE.yaml',
                        help='ROS 2 parameter file (the node\'s); options given here override it')
    for spec in PARAMETERS:
        if spec.scope not in scopes or spec.scope == 'node':
            continue
        help_text = spec.description + f' (default: {_default_text(spec.default)})'
        if isinstance(spec.default, bool):
            parser.add_argument(_option(spec.name), dest=spec.name, default=None,
                                action=argparse.BooleanOptionalAction, help=help_text)
        elif isinstance(spec.default, tuple):
            parser.add_argument(_option(spec.name), dest=spec.name, default=None, type=_int_list,
                                metavar=','.join(['N'] * len(spec.default)), help=help_text)
        else:
            kind = type(spec.default)
            parser.add_argument(_option(spec.name), dest=spec.name, default=None, type=kind,
                                choices=spec.choices or None, help=help_text)


def _default_text(value: Any) -> str:
    if isinstance(value, tuple):
        return ','.join(str(v) for v in value)
    return repr(value) if isinstance(value, str) else str(value)


def values_from_arguments(arguments: argparse.Namespace, scopes: tuple[str, ...]) -> dict[str, Any]:
    """Defaults, then the ``--params`` file, then the options given, all checked."""
    values = defaults(scopes)
    if getattr(arguments, 'params', None):
        values.update(load_parameter_file(arguments.params, SCOPES))
    for name in list(values):
        given = getattr(arguments, name, None)
        if given is not None:
            values[name] = check_value(name, given)
    return values
