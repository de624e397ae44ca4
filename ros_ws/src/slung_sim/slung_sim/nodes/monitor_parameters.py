"""The monitor node's parameters and tables: its specs (``MONITOR_SPECS``), the source
types it reads, the detector settings' ranges and the simulator's loop-health names.
"""
from __future__ import annotations

from slung_interfaces.msg import DivergenceStatus, LoadState, TrackedAngle
from slung_sim.monitor.watched_angle import WATCHED_ANGLE_NAMES, WatchedAngle
from slung_sim.ros_common.parameters import ParameterSpec
from slung_sim.topics import LOAD_STATE_TOPIC, TRACKED_ANGLE_TOPIC

__all__ = ['MONITOR_SPECS', 'SOURCE_TYPES']

#: Source message types by ``source_type`` name.
SOURCE_TYPES: dict[str, type] = {'LoadState': LoadState, 'TrackedAngle': TrackedAngle}
#: Their graph type names, for ``source_type: auto``.
_GRAPH_TYPE_NAMES: dict[str, str] = {'slung_interfaces/msg/LoadState': 'LoadState',
                                     'slung_interfaces/msg/TrackedAngle': 'TrackedAngle'}
#: The graph's own angle topics, whose type ``auto`` knows without asking the graph: a
#: subscription made at start-up matches a source during discovery, while one made
#: after the graph shows the topic misses what the source published meanwhile.
_KNOWN_SOURCE_TOPICS: dict[str, str] = {LOAD_STATE_TOPIC: 'LoadState',
                                        TRACKED_ANGLE_TOPIC: 'TrackedAngle'}

MONITOR_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('watched_angle', WatchedAngle.SWING.parameter_name, read_only=True,
                  choices=WATCHED_ANGLE_NAMES,
                  description='The angle judged: swing (swing_angle_rad), yaw '
                              "(LoadState's yaw_angle_rad modulo half a turn) or pitch "
                              "(LoadState's pitch_angle_rad about its running mean). It "
                              "sets the detector's defaults and the default status_topic; "
                              'run a yaw or pitch monitor as another node '
                              '(-r __node:=yaw_monitor).'),
    ParameterSpec('status_topic', '', read_only=True,
                  description='Topic of the DivergenceStatus verdicts; empty: the watched '
                              "angle's (/slung/divergence for the swing, "
                              '/slung/divergence/yaw for the yaw, '
                              '/slung/divergence/pitch for the pitch). Never another '
                              "angle's topic."),
    ParameterSpec('source_topic', LOAD_STATE_TOPIC, read_only=True,
                  description='Topic of the angle source (remappings apply).'),
    ParameterSpec('source_type', 'auto', read_only=True,
                  choices=('auto', *SOURCE_TYPES),
                  description='LoadState, TrackedAngle, or auto: the type of the '
                              "project's topic of that name (/slung/load_state, "
                              '/slung/tracked_angle), else the type the graph advertises '
                              'on source_topic.'),
    ParameterSpec('sample_batch_period_s', 0.02, minimum=0.001, maximum=1.0, read_only=True,
                  description='How often the samples waiting are taken and judged, on '
                              'the steady clock; the verdict is at most this late [s].'),
    ParameterSpec('status_period_s', 0.1, minimum=0.0, maximum=3600.0,
                  description='Source time between DivergenceStatus messages (also sent '
                              'at each change of state); 0 = every sample [s].'),
    ParameterSpec('diagnostics_period_s', 1.0, minimum=0.0, maximum=3600.0,
                  description='Source time between /diagnostics messages (also sent at '
                              'each change of state) [s].'),
    ParameterSpec('no_yaw_notice_s', 2.0, minimum=0.0, exclusive_minimum=True,
                  maximum=3600.0, read_only=True,
                  description='A yaw monitor whose source sends, for this long (source '
                              'time), only NaN yaw (not measured: a camera, an encoder) or '
                              'one exact yaw repeated (locked) says so once [s].'),
    ParameterSpec('margin_warning', 0.2, minimum=0.0, maximum=1.0,
                  description='Warn (trigger MARGIN) while the predicted margin at the '
                              'tunnel speed, 1 - U / U_divergence, is below this; 0 = '
                              'never [-].'),
    ParameterSpec('margin_settle_s', 2.0, minimum=0.0, maximum=3600.0, read_only=True,
                  description='Source time left out at the start of each tunnel speed '
                              '(the response to the step) before its modes are '
                              'identified [s].'),
)
#: The simulator's run states that end its run (its last dwell is then identified).
_RUN_ENDS = ('finished', 'wall_contact', 'blew_up', 'overrun')

#: ``loop_health`` values of the simulator's /diagnostics, as DivergenceStatus constants.
_LOOP_HEALTH: dict[str, int] = {'ok': DivergenceStatus.LOOP_HEALTH_OK,
                                'overrun': DivergenceStatus.LOOP_HEALTH_OVERRUN}
_LOOP_HEALTH_NAMES: dict[int, str] = {DivergenceStatus.LOOP_HEALTH_UNKNOWN: 'unknown',
                                      DivergenceStatus.LOOP_HEALTH_OK: 'ok',
                                      DivergenceStatus.LOOP_HEALTH_OVERRUN: 'overrun'}

_DETECTOR_MINIMUMS = {'window_s': 0.0, 'evaluation_period_s': 0.0,
                      'min_sample_interval_s': 0.0, 'amplitude_threshold_rad': 0.0,
                      'amplitude_confirm_samples': 1, 'min_cycles': 0.0,
                      'min_amplitude_rad': 0.0, 'growth_significance': 0.0,
                      'hysteresis_fraction': 0.0, 'smoothing_cutoff_ratio': 0.0,
                      'time_jump_s': 0.0}
#: The detector settings that must be above their minimum (DetectorConfig says > 0).
_DETECTOR_EXCLUSIVE_MINIMUMS = ('window_s', 'evaluation_period_s', 'amplitude_threshold_rad',
                                'time_jump_s')
