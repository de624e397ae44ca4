"""A bag recorded with WallForce contract version 1 (before yaw) is read and played today.

The version-1 definition is the installed WallForce.msg without its version-2 block
(the three fields after ``# -- contract version 2``): the fields are what a decoder
compares, so the comments that changed with it do not matter.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from slung_sim.bag.reader import BagReader, read_topic_arrays
from slung_sim.bag.typestore import find_message_dir, project_typestore
from slung_sim.bag.upgrade import MessageUpgrade, outdated_definitions, typestore_for_bag
from slung_sim.bag.writer import BagWriter

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from test_recorder_player import _workspace_sourced  # noqa: E402

WALL_FORCE = 'slung_interfaces/msg/WallForce'
TOPIC = '/slung/wall_force'
COUNT = 5


def version_1_definition() -> str:
    text = (find_message_dir() / 'WallForce.msg').read_text()
    marker = '# -- contract version 2'
    assert marker in text
    return text[:text.index(marker)]


def write_version_1_bag(path: Path) -> list[float]:
    """COUNT version-1 WallForces with known floats; their lateral forces."""
    store = typestore_for_bag({WALL_FORCE: version_1_definition()})
    cls = store.types[WALL_FORCE]
    header_cls = store.types['std_msgs/msg/Header']
    time_cls = store.types['builtin_interfaces/msg/Time']
    forces = [0.01 * (k + 1) for k in range(COUNT)]
    with BagWriter(path, typestore=store) as bag:
        bag.add_topic(TOPIC, WALL_FORCE)
        for k, force in enumerate(forces):
            message = cls(header=header_cls(stamp=time_cls(sec=1, nanosec=k * 1000),
                                            frame_id='tunnel'),
                          step_index=k, model=1, model_name='paper', image_count=0,
                          lateral_force_n=force, pivot_moment_n_m=0.5 * force,
                          positive_wall_force_n=force, negative_wall_force_n=0.0,
                          image_positions_m=np.array([-1.0, 1.0]),
                          blockage_velocity_ratio=0.01, stiffness_n_per_m=2.0)
            bag.write(TOPIC, 10**9 + k * 10**6, store.serialize_cdr(message, WALL_FORCE))
    return forces


def test_the_version_1_definition_differs_from_the_installed_one():
    outdated = outdated_definitions({WALL_FORCE: version_1_definition()})
    assert list(outdated) == [WALL_FORCE]
    installed = (find_message_dir() / 'WallForce.msg').read_text()
    assert outdated_definitions({WALL_FORCE: installed}) == {}


def test_the_reader_decodes_a_version_1_bag_with_its_own_definition(tmp_path):
    path = tmp_path / 'v1'
    forces = write_version_1_bag(path)
    with BagReader(path) as bag:
        assert list(bag.outdated_types) == [WALL_FORCE]
    arrays = read_topic_arrays(path, TOPIC)
    np.testing.assert_array_equal(arrays['lateral_force_n'], forces)
    assert 'yaw_moment_n_m' not in arrays
    # And an independent reader agrees on the same bytes.
    mcap = next(path.glob('*.mcap'))
    decoded = [m.ros_msg.lateral_force_n for m in read_ros2_messages(str(mcap))]
    assert decoded == forces


def test_an_upgraded_message_is_the_old_one_with_the_new_fields_not_given(tmp_path):
    path = tmp_path / 'v1'
    forces = write_version_1_bag(path)
    installed = project_typestore()
    with BagReader(path) as bag:
        upgrade = MessageUpgrade(WALL_FORCE, bag.typestore, installed)
        assert upgrade.added == ['contract_version', 'yaw_moment_n_m', 'airload_side_force_n',
                                 'vertical_force_n', 'drag_force_n', 'pitch_moment_n_m']
        assert upgrade.dropped == []
        for raw, force in zip(bag.messages([TOPIC]), forces):
            old = bag.deserialize(raw)
            new = installed.deserialize_cdr(upgrade(raw.data), WALL_FORCE)
            assert new.lateral_force_n == force
            for name in ('step_index', 'model_name', 'pivot_moment_n_m',
                         'stiffness_n_per_m', 'blockage_velocity_ratio'):
                assert getattr(new, name) == getattr(old, name)
            assert new.header.stamp.nanosec == old.header.stamp.nanosec
            assert list(new.image_positions_m) == [-1.0, 1.0]
            assert new.contract_version == 0
            assert math.isnan(new.yaw_moment_n_m) and math.isnan(new.airload_side_force_n)
            assert all(math.isnan(getattr(new, name))
                       for name in ('vertical_force_n', 'drag_force_n', 'pitch_moment_n_m'))


@pytest.mark.ros
@pytest.mark.skipif(not _workspace_sourced(), reason='needs the built workspace: '
                                                     'source env.sh')
def test_the_player_plays_a_version_1_bag_to_todays_subscribers(ros_graph, tmp_path):
    from slung_interfaces.msg import WallForce

    path = tmp_path / 'v1'
    forces = write_version_1_bag(path)
    probe = ros_graph.probe
    received = probe.subscribe(TOPIC, WallForce, 100)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(path), 'wait_for_subscribers': [TOPIC]})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    probe.wait_for_messages(TOPIC, COUNT, timeout_s=20)
    assert [m.lateral_force_n for m in received] == forces
    assert all(math.isnan(m.yaw_moment_n_m) for m in received)
    assert 'recorded slung_interfaces/msg/WallForce with an older definition' in \
        player.output()


# -- DivergenceStatus before the margin trend -------------------------------------------
DIVERGENCE = 'slung_interfaces/msg/DivergenceStatus'
MARGIN_FIELDS = ['tunnel_speed_m_s', 'predicted_divergence_speed_m_s',
                 'predicted_divergence_speed_low_m_s', 'predicted_divergence_speed_high_m_s',
                 'margin_at_tunnel_speed', 'margin_warning', 'speeds_identified',
                 'trend_speeds_m_s', 'trend_values']
#: DivergenceStatus' contract version 2 (issue 22: the pitch monitor, the conical
#: amplitude), after the margin trend: a bag from before the margin trend lacks them too.
CONICAL_FIELDS = ['contract_version', 'conical_state', 'mean_angle_rad',
                  'conical_amplitude_rad', 'conical_growth_rate_per_s']


def pre_margin_definition() -> str:
    """DivergenceStatus.msg without its margin-trend block (the fields after its marker)."""
    text = (find_message_dir() / 'DivergenceStatus.msg').read_text()
    marker = '# -- the margin trend'
    assert marker in text
    return text[:text.index(marker)]


def write_pre_margin_bag(path: Path) -> None:
    """COUNT verdicts of the definition before the margin trend, amplitude 0.1 k."""
    store = typestore_for_bag({DIVERGENCE: pre_margin_definition()})
    types = store.types
    with BagWriter(path, typestore=store) as bag:
        bag.add_topic('/slung/divergence', DIVERGENCE)
        for k in range(COUNT):
            message = types[DIVERGENCE](
                header=types['std_msgs/msg/Header'](
                    stamp=types['builtin_interfaces/msg/Time'](sec=k, nanosec=0),
                    frame_id='tunnel'),
                state=1, trigger=0, amplitude_rad=0.1 * k, growth_rate_per_s=0.0,
                growth_factor_per_cycle=1.0, damping_ratio=0.0, frequency_rad_s=4.5,
                time_to_threshold_s=math.inf, amplitude_threshold_rad=0.7,
                growth_rate_threshold_per_s=0.004, growth_rate_clear_per_s=0.002,
                min_cycles=5.0, source_topic='/slung/load_state', window_sample_count=k,
                nan_sample_count=0, loop_health=1, watched_angle=0)
            bag.write('/slung/divergence', 10**9 + k, store.serialize_cdr(message, DIVERGENCE))


def test_a_verdict_from_before_the_margin_trend_is_read_and_upgraded(tmp_path):
    """An older bag's verdicts: read with their own definition (no margin fields), and
    converted for today's subscribers with every margin field "not given"."""
    path = tmp_path / 'pre_margin'
    write_pre_margin_bag(path)
    arrays = read_topic_arrays(path, '/slung/divergence')
    assert not set(MARGIN_FIELDS) & set(arrays)
    np.testing.assert_array_equal(arrays['amplitude_rad'], [0.1 * k for k in range(COUNT)])
    installed = project_typestore()
    with BagReader(path) as bag:
        assert list(bag.outdated_types) == [DIVERGENCE]
        upgrade = MessageUpgrade(DIVERGENCE, bag.typestore, installed)
        assert upgrade.added == MARGIN_FIELDS + CONICAL_FIELDS and upgrade.dropped == []
        for k, raw in enumerate(bag.messages(['/slung/divergence'])):
            new = installed.deserialize_cdr(upgrade(raw.data), DIVERGENCE)
            assert new.amplitude_rad == 0.1 * k and new.loop_health == 1
            assert all(math.isnan(getattr(new, name)) for name in MARGIN_FIELDS[:6])
            assert new.speeds_identified == 0
            assert len(new.trend_speeds_m_s) == 0 and len(new.trend_values) == 0
            assert new.contract_version == 0 and new.conical_state == 0
            assert all(math.isnan(getattr(new, name)) for name in CONICAL_FIELDS[2:])


@pytest.mark.ros
@pytest.mark.skipif(not _workspace_sourced(), reason='needs the built workspace: '
                                                     'source env.sh')
def test_the_player_plays_verdicts_from_before_the_margin_trend(ros_graph, tmp_path):
    from slung_interfaces.msg import DivergenceStatus
    from slung_sim.nodes.player_node import RECORDED_DIVERGENCE_TOPIC
    path = tmp_path / 'pre_margin'
    write_pre_margin_bag(path)
    received = ros_graph.probe.subscribe(RECORDED_DIVERGENCE_TOPIC, DivergenceStatus, 100)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(path), 'wait_for_subscribers': [RECORDED_DIVERGENCE_TOPIC]})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    ros_graph.probe.wait_for_messages(RECORDED_DIVERGENCE_TOPIC, COUNT, timeout_s=20)
    assert [m.amplitude_rad for m in received] == [0.1 * k for k in range(COUNT)]
    assert all(math.isnan(m.predicted_divergence_speed_m_s) and m.speeds_identified == 0
               and len(m.trend_values) == 0 for m in received)
    assert f'recorded {DIVERGENCE} with an older definition' in player.output()


# -- LoadState and TrackedAngle before the pose (contract version 1) ----------------------
LOAD_STATE = 'slung_interfaces/msg/LoadState'
TRACKED_ANGLE = 'slung_interfaces/msg/TrackedAngle'
POSE_MARKER = '# --- Added in contract version 2'


def pre_pose_definition(name: str) -> str:
    """A message's definition without its version-2 (pose) block."""
    text = (find_message_dir() / f'{name}.msg').read_text()
    assert POSE_MARKER in text
    return text[:text.index(POSE_MARKER)]


def write_pre_pose_bag(path: Path) -> None:
    """COUNT version-1 LoadStates (swing 0.01 k, yaw NaN) and TrackedAngles."""
    store = typestore_for_bag({LOAD_STATE: pre_pose_definition('LoadState'),
                               TRACKED_ANGLE: pre_pose_definition('TrackedAngle')})
    types = store.types

    def header(k: int):
        return types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=1, nanosec=k * 1000),
            frame_id='tunnel')

    point, vector = types['geometry_msgs/msg/Point'], types['geometry_msgs/msg/Vector3']
    with BagWriter(path, typestore=store) as bag:
        bag.add_topic('/slung/load_state', LOAD_STATE)
        bag.add_topic('/slung/tracked_angle', TRACKED_ANGLE)
        for k in range(COUNT):
            state = types[LOAD_STATE](
                header=header(k), source=1, step_index=k, swing_angle_rad=0.01 * k,
                swing_rate_rad_s=0.1, yaw_angle_rad=math.nan, yaw_rate_rad_s=math.nan,
                centre_position_m=point(x=0.0, y=0.01 * k, z=-0.5),
                centre_velocity_m_s=vector(x=0.0, y=0.0, z=0.0))
            bag.write('/slung/load_state', 10**9 + k, store.serialize_cdr(state, LOAD_STATE))
            tracked = types[TRACKED_ANGLE](
                header=header(k), frame_index=k, swing_angle_rad=0.01 * k, centroid_u_px=1.0,
                centroid_v_px=2.0, confidence=1.0, trailing_angle_rad=math.nan)
            bag.write('/slung/tracked_angle', 10**9 + k,
                      store.serialize_cdr(tracked, TRACKED_ANGLE))


def test_a_load_state_from_before_the_pose_is_read_and_upgraded(tmp_path):
    """Version-1 LoadState and TrackedAngle: read with their own definition, converted
    with contract_version 0, pitch NaN (not given), yaw_ambiguity 0 and pose_status 0
    (POSE_NOT_MEASURED), which is what version 1 said."""
    from slung_interfaces.msg import LoadState, TrackedAngle

    path = tmp_path / 'pre_pose'
    write_pre_pose_bag(path)
    arrays = read_topic_arrays(path, '/slung/load_state')
    assert 'pitch_angle_rad' not in arrays
    np.testing.assert_array_equal(arrays['swing_angle_rad'], [0.01 * k for k in range(COUNT)])
    installed = project_typestore()
    with BagReader(path) as bag:
        assert sorted(bag.outdated_types) == [LOAD_STATE, TRACKED_ANGLE]
        state_upgrade = MessageUpgrade(LOAD_STATE, bag.typestore, installed)
        assert state_upgrade.added == ['contract_version', 'yaw_ambiguity',
                                       'pitch_angle_rad', 'pitch_rate_rad_s']
        tracked_upgrade = MessageUpgrade(TRACKED_ANGLE, bag.typestore, installed)
        assert tracked_upgrade.added == ['contract_version', 'yaw_ambiguity', 'pose_status',
                                         'markers_used', 'yaw_angle_rad', 'pitch_angle_rad',
                                         'reprojection_error_px']
        for raw in bag.messages(['/slung/load_state']):
            new = installed.deserialize_cdr(state_upgrade(raw.data), LOAD_STATE)
            assert new.contract_version == 0 and new.yaw_ambiguity == LoadState.YAW_UNAMBIGUOUS
            assert math.isnan(new.pitch_angle_rad) and math.isnan(new.pitch_rate_rad_s)
            assert new.swing_angle_rad == 0.01 * new.step_index
        for raw in bag.messages(['/slung/tracked_angle']):
            new = installed.deserialize_cdr(tracked_upgrade(raw.data), TRACKED_ANGLE)
            assert new.pose_status == TrackedAngle.POSE_NOT_MEASURED
            assert math.isnan(new.yaw_angle_rad) and math.isnan(new.reprojection_error_px)
            assert new.markers_used == 0
