"""The Foxglove layout for watching a run: built here, installed as a JSON file.

The layout is the Foxglove app's own import format (``configById``, ``layout`` as a
mosaic tree of panel ids, ``globalVariables``, ``userNodes``, ``playbackConfig``), the
one "Import from file..." in the app's layout menu reads. (The SDK's
``foxglove.layouts`` classes serialize a different document, for the SDK's notebook
viewer, which the app does not import.) The panels:

- swing angle with the monitor's envelope (+/- amplitude) and the amplitude threshold;
- yaw (when the source measures it) with the yaw monitor's envelope and its turn
  threshold (+/-), from /slung/divergence/yaw (a second monitor, watched_angle yaw;
  the yaw panels stay empty without one);
- the pitch (issue 22; 0 with pitch locked) with the pitch monitor's trailing angle
  (``mean_angle_rad``, from /slung/divergence/pitch: a third monitor, watched_angle
  pitch) and the amplitude about it, and the conical amplitude (the minor semi-axis of
  the (swing, pitch) orbit, ``conical_amplitude_rad``) that the swing monitor reports;
- the wall force (and each wall's share), and the wall stiffness;
- the swing, yaw and pitch monitors' states (an indicator each, and their transitions,
  with the swing monitor's conical verdict), growth rates with the swing thresholds,
  and times to threshold;
- the margin trend of a stepped run (``slung-closed-loop --speed-schedule``): the
  per-speed points the monitor fits (the latest verdict's ``trend_values`` against
  ``trend_speeds_m_s``), the tunnel speed with the predicted divergence speed and its
  band over time, and the margin at the tunnel speed with ``margin_warning``;
- the annotated camera image, when vision runs;
- the diagnostics (summary and detail) and the latest DivergenceStatus in full.

Every plot uses the messages' header stamps, so a live run, its replay through the
player and its bag opened in Foxglove look the same. Write the file with
``python -m slung_sim.liveview.layout [path]`` (default: the package's config file);
a test checks that the installed file is what this module builds.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from slung_sim import topics as qos
from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_INSUFFICIENT_DATA,
    STATE_NAMES,
    STATE_STABLE,
)

#: The layout file in the package's config directory (installed to share/slung_sim/config).
LAYOUT_FILE_NAME: str = 'slung_live_view.json'
SOURCE_LAYOUT_FILE: Path = Path(__file__).resolve().parents[2] / 'config' / LAYOUT_FILE_NAME

#: Colours of the monitor's states (grey, green, amber, red).
STATE_COLOURS: dict[int, str] = {STATE_INSUFFICIENT_DATA: '#9e9e9e', STATE_STABLE: '#43a047',
                                 STATE_GROWING: '#fb8c00', STATE_DIVERGED: '#e53935'}

Node = str | dict[str, Any]


def series(path: str, label: str, colour: str | None = None) -> dict[str, Any]:
    """One Plot series on ``path`` (a Foxglove message path), against its header stamp."""
    entry: dict[str, Any] = {'value': path, 'enabled': True,
                             'timestampMethod': 'headerStamp', 'label': label}
    if colour is not None:
        entry['color'] = colour
    return entry


def plot(title: str, paths: list[dict[str, Any]], y_label: str) -> dict[str, Any]:
    """A Plot panel's configuration."""
    return {'foxglovePanelTitle': title, 'paths': paths, 'xAxisVal': 'timestamp',
            'showXAxisLabels': True, 'showYAxisLabels': True, 'showLegend': True,
            'legendDisplay': 'floating', 'isSynced': True, 'followingViewWidth': 30,
            'yAxisLabel': y_label}


def points_plot(title: str, x_path: str, y_path: str, label: str, x_label: str,
                y_label: str) -> dict[str, Any]:
    """A Plot panel of the latest message's array ``y_path`` against its ``x_path``
    (one point per element: Foxglove's "currentCustom" x axis)."""
    return {**plot(title, [{'value': y_path, 'enabled': True, 'label': label,
                            'color': '#6d4c41', 'showLine': True}], y_label),
            'xAxisVal': 'currentCustom', 'xAxisPath': {'value': x_path, 'enabled': True},
            'xAxisLabel': x_label, 'isSynced': False}


def split(direction: str, first: Node, second: Node, percentage: float) -> dict[str, Any]:
    """A mosaic split: ``first`` takes ``percentage`` % of a row or column."""
    return {'direction': direction, 'first': first, 'second': second,
            'splitPercentage': percentage}


def stack(direction: str, nodes: list[Node]) -> Node:
    """``nodes`` in a row or column, in equal shares."""
    if len(nodes) == 1:
        return nodes[0]
    return split(direction, nodes[0], stack(direction, nodes[1:]), 100.0 / len(nodes))


def state_indicator(title: str, topic: str, fallback_label: str) -> dict[str, Any]:
    """An Indicator panel on a monitor's ``state``, coloured by STATE_COLOURS."""
    return {'foxglovePanelTitle': title, 'path': f'{topic}.state',
            'style': 'background', 'fallbackColor': '#616161', 'fallbackLabel': fallback_label,
            'rules': [{'operator': '=', 'rawValue': str(code), 'color': STATE_COLOURS[code],
                       'label': STATE_NAMES[code]}
                      for code in (STATE_DIVERGED, STATE_GROWING, STATE_STABLE,
                                   STATE_INSUFFICIENT_DATA)]}


def envelope_series(topic: str, label: str, field: str = 'amplitude_rad',
                    colour: str = '#fb8c00') -> list[dict[str, Any]]:
    """A monitor's ``field`` (its envelope amplitude) as a +/- pair of series."""
    return [series(f'{topic}.{field}', f'{label} +', colour),
            series(f'{topic}.{field}.@negative', f'{label} -', colour)]


def build_layout() -> dict[str, Any]:
    """The live-view layout, as the JSON document the Foxglove app imports."""
    state, force, divergence, yaw = (qos.LOAD_STATE_TOPIC, qos.WALL_FORCE_TOPIC,
                                     qos.DIVERGENCE_TOPIC, qos.YAW_DIVERGENCE_TOPIC)
    pitch = qos.PITCH_DIVERGENCE_TOPIC
    panels: dict[str, dict[str, Any]] = {
        'Plot!swing': plot('Swing angle and envelope [rad]', [
            series(f'{state}.swing_angle_rad', 'swing (state)', '#1e88e5'),
            series(f'{qos.TRACKED_ANGLE_TOPIC}.swing_angle_rad', 'swing (vision)', '#8e24aa'),
            *envelope_series(divergence, 'envelope'),
            series(f'{divergence}.amplitude_threshold_rad', 'threshold', '#e53935'),
        ], 'angle [rad]'),
        'Plot!yaw': plot('Yaw angle and envelope [rad]', [
            series(f'{state}.yaw_angle_rad', 'yaw (state)', '#00897b'),
            *envelope_series(yaw, 'yaw envelope'),
            *envelope_series(yaw, 'turn threshold', 'amplitude_threshold_rad', '#e53935'),
        ], 'yaw [rad]'),
        'Plot!pitch': plot('Pitch, trailing angle and conical amplitude [rad]', [
            series(f'{state}.pitch_angle_rad', 'pitch (state)', '#5e35b1'),
            series(f'{pitch}.mean_angle_rad', 'trailing angle (pitch monitor)', '#6d4c41'),
            series(f'{pitch}.amplitude_rad', 'pitch amplitude about it', '#fb8c00'),
            series(f'{divergence}.conical_amplitude_rad', 'conical amplitude', '#d81b60'),
        ], 'angle [rad]'),
        'Plot!wall_force': plot('Wall force [N]', [
            series(f'{force}.lateral_force_n', 'lateral force', '#1e88e5'),
            series(f'{force}.positive_wall_force_n', 'port (+W/2) wall', '#43a047'),
            series(f'{force}.negative_wall_force_n', 'starboard (-W/2) wall', '#e53935'),
        ], 'force [N]'),
        'Plot!stiffness': plot('Wall stiffness dF/dy [N/m]', [
            series(f'{force}.stiffness_n_per_m', 'stiffness', '#6d4c41'),
        ], 'stiffness [N/m]'),
        'Plot!growth': plot('Envelope growth rate [1/s]', [
            series(f'{divergence}.growth_rate_per_s', 'swing growth rate', '#1e88e5'),
            series(f'{yaw}.growth_rate_per_s', 'yaw growth rate', '#00897b'),
            series(f'{pitch}.growth_rate_per_s', 'pitch growth rate', '#5e35b1'),
            series(f'{divergence}.conical_growth_rate_per_s', 'conical growth rate',
                   '#d81b60'),
            series(f'{divergence}.growth_rate_threshold_per_s', 'swing GROWING above',
                   '#fb8c00'),
            series(f'{divergence}.growth_rate_clear_per_s', 'swing STABLE below', '#43a047'),
        ], 'growth rate [1/s]'),
        'Plot!time_to_threshold': plot('Time to the amplitude threshold [s]', [
            series(f'{divergence}.time_to_threshold_s', 'swing', '#e53935'),
            series(f'{yaw}.time_to_threshold_s', 'yaw', '#00897b'),
            series(f'{pitch}.time_to_threshold_s', 'pitch', '#5e35b1'),
        ], 'time [s]'),
        'Plot!margin_points': points_plot(
            'Margin trend: per-speed points (latest verdict)',
            f'{divergence}.trend_speeds_m_s[:]', f'{divergence}.trend_values[:]',
            'fitted per speed', 'tunnel speed [m/s]',
            'omega^2 [rad^2/s^2] (static) / damping ratio / flutter margin'),
        'Plot!divergence_speed': plot('Predicted divergence speed and band [m/s]', [
            series(f'{divergence}.tunnel_speed_m_s', 'tunnel speed', '#1e88e5'),
            series(f'{divergence}.predicted_divergence_speed_m_s', 'predicted', '#e53935'),
            series(f'{divergence}.predicted_divergence_speed_low_m_s', 'band low', '#fb8c00'),
            series(f'{divergence}.predicted_divergence_speed_high_m_s', 'band high',
                   '#fb8c00'),
        ], 'speed [m/s]'),
        'Plot!margin': plot('Margin at the tunnel speed [-]', [
            series(f'{divergence}.margin_at_tunnel_speed', 'margin 1 - U/U_div', '#6d4c41'),
            series(f'{divergence}.margin_warning', 'warning below', '#e53935'),
        ], 'margin [-]'),
        'Indicator!state': state_indicator('Swing monitor state', divergence, 'no verdict'),
        'Indicator!yaw_state': state_indicator('Yaw monitor state', yaw,
                                               'no yaw verdict (no yaw monitor)'),
        'Indicator!pitch_state': state_indicator('Pitch monitor state', pitch,
                                                 'no pitch verdict (no pitch monitor)'),
        'StateTransitions!state': {
            'foxglovePanelTitle': 'Monitor states over time', 'isSynced': True,
            'paths': [{'value': f'{divergence}.state', 'timestampMethod': 'headerStamp',
                       'label': 'swing'},
                      {'value': f'{yaw}.state', 'timestampMethod': 'headerStamp',
                       'label': 'yaw'},
                      {'value': f'{pitch}.state', 'timestampMethod': 'headerStamp',
                       'label': 'pitch'},
                      {'value': f'{divergence}.conical_state',
                       'timestampMethod': 'headerStamp', 'label': 'conical'}]},
        'RawMessages!divergence': {
            'foxglovePanelTitle': 'Latest verdict', 'topicPath': divergence,
            'diffEnabled': False, 'diffMethod': 'custom', 'diffTopicPath': '',
            'showFullMessageForDiff': False, 'expansion': 'all'},
        'Image!camera': {
            'foxglovePanelTitle': 'Camera (annotated)',
            'imageMode': {'imageTopic': qos.IMAGE_TOPIC},
            'cameraState': {}, 'followMode': 'follow-pose', 'scene': {}, 'transforms': {},
            'topics': {}, 'layers': {}, 'publish': {'type': 'point'}},
        'DiagnosticSummary!diagnostics': {
            'foxglovePanelTitle': 'Diagnostics', 'topicToRender': qos.DIAGNOSTICS_TOPIC,
            'minLevel': 0, 'pinnedIds': [], 'hardwareIdFilter': '', 'sortByLevel': True},
        'DiagnosticStatusPanel!diagnostics': {
            'foxglovePanelTitle': 'Diagnostic detail', 'topicToRender': qos.DIAGNOSTICS_TOPIC,
            'collapsedSections': [], 'selectedHardwareId': ''},
    }
    angles = split('column', 'Plot!swing', split('column', 'Plot!yaw', 'Plot!pitch', 50.0),
                   40.0)
    trend = split('row', 'Plot!margin_points',
                  split('column', 'Plot!divergence_speed', 'Plot!margin', 55.0), 45.0)
    left = split('column', split('column', angles, 'Plot!growth', 72.0),
                 split('column', trend,
                       split('row', 'Plot!wall_force', 'Plot!stiffness', 60.0), 55.0), 62.0)
    indicators = stack('column', ['Indicator!state', 'Indicator!yaw_state',
                                  'Indicator!pitch_state'])
    monitor = split('column', split('row', indicators, 'Plot!time_to_threshold', 35.0),
                    'StateTransitions!state', 65.0)
    right = split('column', monitor,
                  split('column', 'Image!camera',
                        split('row', 'DiagnosticSummary!diagnostics',
                              stack('column', ['DiagnosticStatusPanel!diagnostics',
                                               'RawMessages!divergence']), 50.0),
                        45.0), 30.0)
    return {'configById': panels, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1.0}, 'layout': split('row', left, right, 58.0)}


def layout_leaves(node: Node) -> list[str]:
    """The panel ids of a mosaic tree, left to right."""
    if isinstance(node, str):
        return [node]
    return layout_leaves(node['first']) + layout_leaves(node['second'])


def render(layout: dict[str, Any]) -> str:
    """The file's text: indented JSON with a final newline."""
    return json.dumps(layout, indent=2, allow_nan=False) + '\n'


def main(argv: list[str] | None = None) -> None:
    """``python -m slung_sim.liveview.layout [path]``: write the layout file."""
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0]) if args else SOURCE_LAYOUT_FILE
    path.write_text(render(build_layout()), encoding='utf-8')
    print(f'wrote {path}')


if __name__ == '__main__':
    main()
