"""Bags from before pitch are read and played today, and a run with pitch plots its orbit.

WallForce contract version 2 is the installed WallForce.msg without its version-3 block
(the fields after ``# -- contract version 3``); DivergenceStatus before its version 2 is
the installed one without the block after ``# -- contract version 2``. The fields are
what a decoder compares, so the comments that changed with them do not matter.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_sim.bag.reader import BagReader, read_topic_arrays
from slung_sim.bag.typestore import find_message_dir, project_typestore
from slung_sim.bag.upgrade import MessageUpgrade, typestore_for_bag
from slung_sim.bag.writer import BagWriter

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from test_recorder_player import _workspace_sourced  # noqa: E402

WALL_FORCE = 'slung_interfaces/msg/WallForce'
DIVERGENCE = 'slung_interfaces/msg/DivergenceStatus'
LOAD_STATE = 'slung_interfaces/msg/LoadState'
PITCH_FIELDS = ['vertical_force_n', 'drag_force_n', 'pitch_moment_n_m']
CONICAL_FIELDS = ['contract_version', 'conical_state', 'mean_angle_rad',
                  'conical_amplitude_rad', 'conical_growth_rate_per_s']
COUNT = 5


def _before(name: str, marker: str) -> str:
    text = (find_message_dir() / f'{name}.msg').read_text()
    assert marker in text
    return text[:text.index(marker)]


def _header(types, sec: int, nanosec: int):
    return types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
        frame_id='tunnel')


def write_version_2_wall_forces(path: Path) -> list[float]:
    """COUNT WallForces of contract version 2 (yaw, no pitch); their lateral forces."""
    store = typestore_for_bag({WALL_FORCE: _before('WallForce', '# -- contract version 3')})
    cls = store.types[WALL_FORCE]
    forces = [0.02 * (k + 1) for k in range(COUNT)]
    with BagWriter(path, typestore=store) as bag:
        bag.add_topic('/slung/wall_force', WALL_FORCE)
        for k, force in enumerate(forces):
            message = cls(header=_header(store.types, 1, k * 1000), step_index=k, model=2,
                          model_name='images', image_count=0, lateral_force_n=force,
                          pivot_moment_n_m=0.5 * force, positive_wall_force_n=math.nan,
                          negative_wall_force_n=math.nan,
                          image_positions_m=np.array([-1.0, 1.0]),
                          blockage_velocity_ratio=0.01, stiffness_n_per_m=2.0,
                          contract_version=2, yaw_moment_n_m=0.1 * k,
                          airload_side_force_n=0.0)
            bag.write('/slung/wall_force', 10**9 + k * 10**6,
                      store.serialize_cdr(message, WALL_FORCE))
    return forces


def test_a_version_2_wall_force_is_read_and_upgraded_with_its_pitch_loads_nan(tmp_path):
    path = tmp_path / 'v2'
    forces = write_version_2_wall_forces(path)
    arrays = read_topic_arrays(path, '/slung/wall_force')
    np.testing.assert_array_equal(arrays['lateral_force_n'], forces)
    np.testing.assert_array_equal(arrays['yaw_moment_n_m'], [0.1 * k for k in range(COUNT)])
    assert not set(PITCH_FIELDS) & set(arrays)
    installed = project_typestore()
    with BagReader(path) as bag:
        assert list(bag.outdated_types) == [WALL_FORCE]
        upgrade = MessageUpgrade(WALL_FORCE, bag.typestore, installed)
        assert upgrade.added == PITCH_FIELDS and upgrade.dropped == []
        for k, raw in enumerate(bag.messages(['/slung/wall_force'])):
            new = installed.deserialize_cdr(upgrade(raw.data), WALL_FORCE)
            assert new.lateral_force_n == forces[k] and new.yaw_moment_n_m == 0.1 * k
            assert new.contract_version == 2          # what its publisher wrote
            assert all(math.isnan(getattr(new, name)) for name in PITCH_FIELDS)


def test_a_verdict_from_before_the_conical_fields_is_read_and_upgraded(tmp_path):
    path = tmp_path / 'pre_conical'
    store = typestore_for_bag({DIVERGENCE: _before(
        'DivergenceStatus', '# -- contract version 2 (issue 22')})
    cls = store.types[DIVERGENCE]
    with BagWriter(path, typestore=store) as bag:
        bag.add_topic('/slung/divergence', DIVERGENCE)
        for k in range(COUNT):
            message = cls(
                header=_header(store.types, k, 0), state=1, trigger=0,
                amplitude_rad=0.1 * k, growth_rate_per_s=0.0, growth_factor_per_cycle=1.0,
                damping_ratio=0.0, frequency_rad_s=4.5, time_to_threshold_s=math.inf,
                amplitude_threshold_rad=0.7, growth_rate_threshold_per_s=0.004,
                growth_rate_clear_per_s=0.002, min_cycles=5.0,
                source_topic='/slung/load_state', window_sample_count=k, nan_sample_count=0,
                loop_health=1, watched_angle=0, tunnel_speed_m_s=math.nan,
                predicted_divergence_speed_m_s=math.nan,
                predicted_divergence_speed_low_m_s=math.nan,
                predicted_divergence_speed_high_m_s=math.nan,
                margin_at_tunnel_speed=math.nan, margin_warning=0.2, speeds_identified=0,
                trend_speeds_m_s=np.zeros(0), trend_values=np.zeros(0))
            bag.write('/slung/divergence', 10**9 + k, store.serialize_cdr(message, DIVERGENCE))
    arrays = read_topic_arrays(path, '/slung/divergence')
    assert not set(CONICAL_FIELDS) & set(arrays)
    installed = project_typestore()
    with BagReader(path) as bag:
        upgrade = MessageUpgrade(DIVERGENCE, bag.typestore, installed)
        assert upgrade.added == CONICAL_FIELDS and upgrade.dropped == []
        for k, raw in enumerate(bag.messages(['/slung/divergence'])):
            new = installed.deserialize_cdr(upgrade(raw.data), DIVERGENCE)
            assert new.amplitude_rad == 0.1 * k
            assert new.contract_version == 0 and new.conical_state == 0
            assert all(math.isnan(getattr(new, name)) for name in CONICAL_FIELDS[2:])


@pytest.mark.ros
@pytest.mark.skipif(not _workspace_sourced(), reason='needs the built workspace: '
                                                     'source env.sh')
def test_the_player_plays_a_version_2_wall_force_bag_to_todays_subscribers(ros_graph,
                                                                           tmp_path):
    from slung_interfaces.msg import WallForce

    path = tmp_path / 'v2'
    forces = write_version_2_wall_forces(path)
    received = ros_graph.probe.subscribe('/slung/wall_force', WallForce, 100)
    player = ros_graph.start('slung_sim', 'player', parameters={
        'bag': str(path), 'wait_for_subscribers': ['/slung/wall_force']})
    assert player.wait_for_exit(timeout_s=60) == 0, player.output()
    ros_graph.probe.wait_for_messages('/slung/wall_force', COUNT, timeout_s=20)
    assert [m.lateral_force_n for m in received] == forces
    assert all(math.isnan(m.drag_force_n) and math.isnan(m.pitch_moment_n_m)
               for m in received)
    assert f'recorded {WALL_FORCE} with an older definition' in player.output()


def test_a_run_with_pitch_plots_its_conical_orbit(tmp_path):
    from slung_sim.plots.run_plot import plot_run, run_series_from_bag
    store = project_typestore()
    types = store.types
    path = tmp_path / 'bag'
    omega = 4.5
    with BagWriter(path) as bag:
        bag.add_topic('/slung/load_state', LOAD_STATE)
        for step in range(3000):
            t = step * 0.002
            state = types[LOAD_STATE](
                header=_header(types, int(t), round((t % 1) * 1e9)), source=0,
                step_index=step, swing_angle_rad=0.3 * math.cos(omega * t),
                swing_rate_rad_s=0.0, yaw_angle_rad=0.0, yaw_rate_rad_s=0.0,
                centre_position_m=types['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=-1.0),
                centre_velocity_m_s=types['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0),
                contract_version=2, yaw_ambiguity=0,
                pitch_angle_rad=0.06 + 0.05 * math.sin(omega * t), pitch_rate_rad_s=0.0)
            bag.write('/slung/load_state', round(t * 1e9),
                      bytes(store.serialize_cdr(state, LOAD_STATE)))
    series = run_series_from_bag(path)
    assert series.has_pitch and series.pitch_angle_rad.size == 3000
    assert series.conical_amplitude_rad.size == 0           # no verdicts recorded
    png = plot_run(series, tmp_path / 'run.png', 'pitch run')
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
