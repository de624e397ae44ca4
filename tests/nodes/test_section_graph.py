"""The graph with ``wall_model: section``: lockstep equals offline bit for bit.

simulator and wall_aero as processes read the section table from the cache the
``section_cache`` fixture provides (XDG_CACHE_HOME), locked yaw (Case 4 with the
derivative stand-in, which uses the table's stiffness) and free yaw.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_interfaces.msg import LoadState, WallForce
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.presets import format_parameter_file
from slung_sim.physics.walls.base import MODEL_SECTION
from slung_sim.physics.yaw.dynamics import Scheme, simulate_coupled
from slung_sim.physics.yaw.parameters import yaw_parameters
from slung_sim.ros_common import qos

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_graph import (
    PROBE_STATE_QOS,
    case_file,
    start_when_listening,
    unique_states,
    wait_for_output,
)
from test_yaw_graph import YAW, start_pair, yaw_case_file

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope='module')
def preset_table(section_cache):
    """The 42-inch preset's table in the session cache before any node starts (a node
    would otherwise build it while the test waits)."""
    from slung_sim.physics.presets import load_preset
    from slung_sim.physics.walls.section.table import box_table_spec, cached_table

    config = load_preset('conex_42in')
    return cached_table(box_table_spec(config.box_length_m, config.box_width_m,
                                       config.tunnel_width_m))


def test_lockstep_case4_with_section_walls_equals_offline(preset_table, ros_graph,
                                                          tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 4, duration_s=2.0, wall_model='section')
    assert config.wall_model == 'section'
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, PROBE_STATE_QOS)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False})
    start_when_listening(probe, listeners=2)
    wait_for_output(probe, simulator, rf'run_state finished at step {config.step_count}', 180)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    # Every state the probe got is the offline one at its step, bit for bit (a starved
    # probe may lose a few: the writer's history is finite), and it got nearly all.
    unique = unique_states(states)
    offline = simulate(config)
    assert offline.ok, offline.message
    steps = [m.step_index for m in unique]
    assert len(steps) > 0.9 * (config.step_count + 1), len(steps)
    np.testing.assert_array_equal([m.swing_angle_rad for m in unique],
                                  offline.swing_angle_rad[steps])
    np.testing.assert_array_equal([m.swing_rate_rad_s for m in unique],
                                  offline.swing_rate_rad_s[steps])
    answered = list(forces)
    assert answered and all(f.model == MODEL_SECTION and f.model_name == 'section'
                            for f in answered)
    assert all(math.isnan(f.positive_wall_force_n) for f in answered)
    assert all(0.0 < f.blockage_velocity_ratio < 0.2 for f in answered)


def test_lockstep_free_yaw_with_section_walls_equals_offline(preset_table, ros_graph,
                                                             tmp_path: Path) -> None:
    params, config = yaw_case_file(tmp_path, duration_s=1.0)
    config = config.replace(wall_model='section')
    params.write_text(format_parameter_file({**config.to_parameters(),
                                             **yaw_parameters(YAW)}))
    offline = simulate_coupled(config, YAW, Scheme.HELD)
    assert offline.status.name == 'OK', offline.message
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, PROBE_STATE_QOS)
    simulator = start_pair(ros_graph, params, params, listeners=2)
    wait_for_output(probe, simulator, rf'run_state finished at step {config.step_count}', 180)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    unique = unique_states(states)
    got = [m.step_index for m in unique]
    assert len(got) > 0.9 * (config.step_count + 1), len(got)
    for field, column in (('swing_angle_rad', offline.swing_angle_rad),
                          ('yaw_angle_rad', offline.yaw_angle_rad),
                          ('yaw_rate_rad_s', offline.yaw_rate_rad_s)):
        np.testing.assert_array_equal(np.array([getattr(m, field) for m in unique]),
                                      column[got], err_msg=field)
    answered = {m.step_index: m for m in forces}
    steps = sorted(answered)
    assert len(steps) > config.step_count // 2
    np.testing.assert_array_equal([answered[k].yaw_moment_n_m for k in steps],
                                  offline.yaw_moment_n_m[steps])
    assert answered[steps[0]].model == MODEL_SECTION
