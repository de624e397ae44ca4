"""The live view's pure parts: schemas from the installed .msg files, the stamp read from
CDR bytes, the topic selection, and the Foxglove layout file."""
from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import pytest
from rosbags.typesys import get_types_from_msg

# qos.py (the graph's topic names) imports rclpy's QoS types: skip in a pure run.
pytest.importorskip('rclpy', reason='needs the ROS wheels: source env.sh')
from slung_sim import topics
from slung_sim.bag.typestore import PROJECT_MESSAGE_NAMES, project_typestore
from slung_sim.errors import SlungSimError
from slung_sim.liveview import layout as live_layout
from slung_sim.liveview.schemas import (
    SEPARATOR,
    field_types,
    leading_stamp_ns,
    ros2msg_schema,
)
from slung_sim.liveview.selection import DEFAULT_TOPICS, TopicSelection
from slung_sim.ros_common import qos

#: The graph's topics, from topics.py's (and qos.py's re-exported) names (every ``*_TOPIC``).
GRAPH_TOPICS = {value for module in (topics, qos) for name, value in vars(module).items()
                if name.endswith('_TOPIC') and isinstance(value, str)}

#: Types of the graph's topics that Foxglove must decode.
SERVED_TYPES = [*(f'slung_interfaces/msg/{name}' for name in PROJECT_MESSAGE_NAMES),
                'diagnostic_msgs/msg/DiagnosticArray', 'sensor_msgs/msg/Image',
                'rosgraph_msgs/msg/Clock']


def installed_available() -> bool:
    try:
        ros2msg_schema('std_msgs/msg/Header')
    except (SlungSimError, ImportError):
        return False
    return True


needs_install = pytest.mark.skipif(not installed_available(),
                                   reason='needs the installed packages: source env.sh')


# -- schemas -------------------------------------------------------------------------
@needs_install
@pytest.mark.parametrize('msgtype', SERVED_TYPES)
def test_schema_parses_to_the_typestore_definitions(msgtype: str) -> None:
    """The schema, parsed by rosbags on its own, defines every type exactly as the
    project's typestore (which reads the same files) does."""
    schema = ros2msg_schema(msgtype)
    assert schema.name == msgtype
    parsed = get_types_from_msg(schema.text, msgtype)
    store = project_typestore()
    assert msgtype in parsed
    for name, definition in parsed.items():
        assert definition == store.fielddefs[name], name


@needs_install
def test_schema_is_the_installed_text_then_each_dependency_once() -> None:
    from ament_index_python.packages import get_package_share_directory
    schema = ros2msg_schema('diagnostic_msgs/msg/DiagnosticArray')
    sections = schema.text.split(SEPARATOR + '\n')
    own = Path(get_package_share_directory('diagnostic_msgs')) / 'msg' / 'DiagnosticArray.msg'
    assert sections[0].rstrip('\n') == own.read_text(encoding='utf-8').rstrip('\n')
    names = [section.splitlines()[0] for section in sections[1:]]
    assert sorted(names) == sorted({'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                                    'MSG: diagnostic_msgs/DiagnosticStatus',
                                    'MSG: diagnostic_msgs/KeyValue'})
    assert len(names) == len(set(names))


def test_field_types_resolve_bare_names_and_skip_constants_and_primitives() -> None:
    text = ('# comment std_msgs/Bad x\n'
            'uint8 OK=0\nstring NAME="a # b"\n'
            'std_msgs/Header header\nDiagnosticStatus[] status  # bare: same package\n'
            'geometry_msgs/msg/Point[3] corners\nstring<=8 short\nfloat64[<=4] values\n')
    assert field_types(text, 'diagnostic_msgs') == [
        'std_msgs/Header', 'diagnostic_msgs/DiagnosticStatus', 'geometry_msgs/Point']


def test_a_missing_definition_is_named() -> None:
    def read(name: str) -> str:
        if name == 'pkg/Outer':
            return 'pkg/Inner inner\n'
        raise SlungSimError(f'message type {name!r}: no definition')

    with pytest.raises(SlungSimError, match="'pkg/Inner'"):
        ros2msg_schema('pkg/msg/Outer', read)


def test_stamped_follows_the_first_field_down_to_a_time() -> None:
    definitions = {'pkg/Stamped': 'std_msgs/Header header\nfloat64 x\n',
                   'std_msgs/Header': 'builtin_interfaces/Time stamp\nstring frame_id\n',
                   'builtin_interfaces/Time': 'int32 sec\nuint32 nanosec\n',
                   'pkg/Late': 'float64 x\nstd_msgs/Header header\n',
                   'pkg/Array': 'std_msgs/Header[] headers\n'}
    assert ros2msg_schema('pkg/Stamped', definitions.__getitem__).stamped
    assert ros2msg_schema('builtin_interfaces/Time', definitions.__getitem__).stamped
    assert not ros2msg_schema('pkg/Late', definitions.__getitem__).stamped
    assert not ros2msg_schema('pkg/Array', definitions.__getitem__).stamped


@needs_install
def test_leading_stamp_is_the_header_stamp_of_the_cdr_bytes() -> None:
    from rclpy.serialization import serialize_message

    from slung_interfaces.msg import LoadState
    message = LoadState()
    message.header.stamp.sec, message.header.stamp.nanosec = 1234, 567_890_123
    message.header.frame_id = 'tunnel'
    data = serialize_message(message)
    assert leading_stamp_ns(data) == 1234 * 10**9 + 567_890_123
    big_endian = b'\x00\x00\x00\x00' + struct.pack('>iI', 7, 8)
    assert leading_stamp_ns(big_endian) == 7 * 10**9 + 8
    assert leading_stamp_ns(data[:11]) is None                       # too short
    assert leading_stamp_ns(b'\x00\x01\x00\x00' + bytes(8)) is None  # zero: not set
    assert leading_stamp_ns(b'\x07\x07\x00\x00' + bytes(8)) is None  # not CDR


# -- selection -----------------------------------------------------------------------
def test_default_selection_is_every_graph_topic_but_the_clock() -> None:
    selection = TopicSelection.parse(DEFAULT_TOPICS)
    # /clock is left out (a reader makes the simulator publish it at every step); the
    # thinned live copies match, and the bridge serves them under the full-rate names.
    assert all(selection.matches(topic) for topic in GRAPH_TOPICS - {qos.CLOCK_TOPIC})
    assert not selection.matches(qos.CLOCK_TOPIC)
    assert not selection.matches('/rosout') and not selection.matches('/parameter_events')


@pytest.mark.parametrize('text, reason', [
    ('', 'names no topic'), (' , ', 'names no topic'),
    ('slung/load_state', 'not an absolute topic name'),
    ('/slung/load state!', 'not an absolute topic name')])
def test_bad_selection_is_refused_with_its_reason(text: str, reason: str) -> None:
    with pytest.raises(SlungSimError, match=reason):
        TopicSelection.parse(text)


# -- layout --------------------------------------------------------------------------
def committed_layout() -> dict:
    return json.loads(live_layout.SOURCE_LAYOUT_FILE.read_text(encoding='utf-8'))


def test_layout_file_is_what_the_module_builds() -> None:
    assert committed_layout() == live_layout.build_layout(), (
        'regenerate it: python -m slung_sim.liveview.layout')
    assert live_layout.render(live_layout.build_layout()) == \
        live_layout.SOURCE_LAYOUT_FILE.read_text(encoding='utf-8')


def test_layout_places_every_configured_panel_once() -> None:
    layout = committed_layout()
    leaves = live_layout.layout_leaves(layout['layout'])
    assert sorted(leaves) == sorted(layout['configById'])
    assert len(leaves) == len(set(leaves))
    for panel_id in leaves:
        assert re.fullmatch(r'[A-Za-z0-9]+![A-Za-z0-9_]+', panel_id), panel_id


def message_paths(layout: dict) -> list[str]:
    """Every topic or message path a panel names."""
    paths: list[str] = []
    for config in layout['configById'].values():
        paths += [entry['value'] for entry in config.get('paths', [])]
        if 'xAxisPath' in config:
            paths.append(config['xAxisPath']['value'])
        paths += [config[key] for key in ('path', 'topicPath', 'topicToRender') if key in config]
        if 'imageMode' in config:
            paths.append(config['imageMode']['imageTopic'])
    return paths


#: The type of each graph topic a panel reads.
TOPIC_TYPES = {qos.LOAD_STATE_TOPIC: 'slung_interfaces/msg/LoadState',
               qos.WALL_FORCE_TOPIC: 'slung_interfaces/msg/WallForce',
               qos.DIVERGENCE_TOPIC: 'slung_interfaces/msg/DivergenceStatus',
               # Published by a yaw monitor (watched_angle yaw) beside the swing one.
               qos.YAW_DIVERGENCE_TOPIC: 'slung_interfaces/msg/DivergenceStatus',
               # And by a pitch monitor (watched_angle pitch).
               topics.PITCH_DIVERGENCE_TOPIC: 'slung_interfaces/msg/DivergenceStatus',
               qos.TRACKED_ANGLE_TOPIC: 'slung_interfaces/msg/TrackedAngle',
               qos.DRAG_TOPIC: 'slung_interfaces/msg/DragEstimate',
               qos.IMAGE_TOPIC: 'sensor_msgs/msg/Image',
               qos.DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray'}


def test_every_topic_and_field_the_layout_names_exists() -> None:
    """Topics are the graph's (qos.py's names); fields are those of the .msg files, as
    the project's typestore parsed them; a function (.@negative) ends a path."""
    store = project_typestore()
    paths = message_paths(committed_layout())
    assert paths
    topics_used = set()
    for path in paths:
        topic, _, fields = path.partition('.')
        assert topic in GRAPH_TOPICS, f'{path}: {topic} is not a graph topic'
        topics_used.add(topic)
        msgtype = TOPIC_TYPES[topic]
        # A slice of an array (trend_values[:]) names the array.
        for name in [f.split('[')[0] for f in fields.split('.') if f and not f.startswith('@')]:
            fields_of = dict(store.fielddefs[msgtype][1])
            assert name in fields_of, f'{path}: {msgtype} has no field {name!r}'
            kind = fields_of[name]
            if kind[0].name == 'NAME':   # a nested message: descend
                msgtype = kind[1]
    # What the issue asks the layout to show.
    assert {qos.LOAD_STATE_TOPIC, qos.WALL_FORCE_TOPIC, qos.DIVERGENCE_TOPIC,
            qos.YAW_DIVERGENCE_TOPIC, topics.PITCH_DIVERGENCE_TOPIC, qos.IMAGE_TOPIC,
            qos.DIAGNOSTICS_TOPIC} <= topics_used
    for needed in ('swing_angle_rad', 'yaw_angle_rad', 'amplitude_rad', 'lateral_force_n',
                   'stiffness_n_per_m', 'divergence.state', 'growth_rate_per_s',
                   'time_to_threshold_s', 'predicted_divergence_speed_m_s',
                   'predicted_divergence_speed_low_m_s', 'margin_at_tunnel_speed',
                   'trend_values', 'pitch_angle_rad', 'mean_angle_rad',
                   'conical_amplitude_rad', 'conical_state'):
        assert any(needed in path for path in paths), needed


@pytest.mark.parametrize('panel_id, topic', [
    ('Indicator!state', qos.DIVERGENCE_TOPIC),
    ('Indicator!yaw_state', qos.YAW_DIVERGENCE_TOPIC),
    ('Indicator!pitch_state', topics.PITCH_DIVERGENCE_TOPIC)])
def test_state_indicator_rules_are_the_message_constants(panel_id: str, topic: str) -> None:
    pytest.importorskip('slung_interfaces.msg')
    from slung_interfaces.msg import DivergenceStatus
    panel = committed_layout()['configById'][panel_id]
    assert panel['path'] == f'{topic}.state'
    by_label = {rule['label']: int(rule['rawValue']) for rule in panel['rules']}
    assert by_label == {name[len('STATE_'):]: getattr(DivergenceStatus, name)
                        for name in dir(DivergenceStatus) if name.startswith('STATE_')}


@needs_install
def test_installed_layout_is_the_committed_one() -> None:
    from ament_index_python.packages import get_package_share_directory
    installed = (Path(get_package_share_directory('slung_sim')) / 'config'
                 / live_layout.LAYOUT_FILE_NAME)
    assert json.loads(installed.read_text(encoding='utf-8')) == committed_layout()
