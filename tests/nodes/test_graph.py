"""The node graph as separate processes: simulator, wall_aero and monitor.

Every test starts real executables (found as ``ros2 run`` finds them) on a private
domain through tests/ros_harness.py; the harness stops them all afterwards and the
session fails if any is left running.
"""
from __future__ import annotations

import math
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from slung_interfaces.msg import DivergenceStatus, LoadState, WallForce
from slung_sim.physics.cases import case_config
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.physics.presets import format_parameter_file, load_preset
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    diagnostic_values,
    load_state_message,
    seconds_from_stamp,
    stamp_from_seconds,
    stamp_nanoseconds,
)

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent

#: The probe's LoadState history: deep, so that a test process stalled by a busy machine
#: never loses a state of a 1 kHz stream (DDS keeps receiving while Python is busy).
PROBE_STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST, depth=100_000)


def case_file(tmp_path: Path, case: int, **changes) -> tuple[Path, object]:
    """A parameter file for one of the paper's cases on the 42-inch preset."""
    base = load_preset('conex_42in')
    if changes:
        base = base.replace(**changes)
    config = case_config(case, base, gain_s=base.forcing_gain_s if case == 4 else None)
    path = tmp_path / f'case{case}.yaml'
    path.write_text(format_parameter_file(config.to_parameters()))
    return path, config


def simulator_diagnostics(probe) -> list[dict[str, str]]:
    box = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    return [diagnostic_values(s) for array in box for s in array.status
            if s.name.startswith('simulator')]


def latest_simulator(probe) -> dict[str, str]:
    found = simulator_diagnostics(probe)
    return found[-1] if found else {}


def start_when_listening(probe, listeners: int, timeout_s: float = 30.0) -> None:
    """Wait until the (autostart:=false) simulator's LoadState publisher has matched
    ``listeners`` subscriptions, and the probe's own WallForce subscription (if any) has
    matched wall_aero, then start the simulator through ~/pause."""
    if qos.WALL_FORCE_TOPIC in probe._subscriptions:
        probe.wait_for_match(qos.WALL_FORCE_TOPIC, timeout_s)
    probe.spin_until(lambda: latest_simulator(probe).get('run_state') == 'ready'
                     and int(latest_simulator(probe).get('load_state_subscribers', 0))
                     >= listeners, timeout_s, f'the simulator to match {listeners} listeners')
    response = probe.call_service(SetBool, '/simulator/pause', SetBool.Request(data=False))
    assert response.success, response.message


def wait_for_output(probe, process, pattern: str, timeout_s: float) -> None:
    """Wait for a process to print ``pattern`` while the probe keeps spinning (so its
    subscriptions never fall a history depth behind)."""
    regex = re.compile(pattern)
    probe.spin_until(lambda: regex.search(process.output()) is not None
                     or not process.is_running(), timeout_s,
                     f'{process.name} to print {pattern!r}')
    assert regex.search(process.output()), process.output()


def unique_states(messages: list[LoadState]) -> list[LoadState]:
    """One message per step (a paused lockstep simulator re-sends the state it waits on)."""
    seen: dict[int, LoadState] = {}
    for message in messages:
        previous = seen.setdefault(message.step_index, message)
        assert previous.swing_angle_rad == message.swing_angle_rad
        assert previous.header.stamp == message.header.stamp
    return [seen[k] for k in sorted(seen)]


def assert_equals_offline(states: list[LoadState], config) -> None:
    """The graph's states are the offline run's, bit for bit (float64 through the
    messages, the same stepper); the stamps are its times to the nanosecond, the
    resolution of a stamp."""
    offline = simulate(config)
    assert offline.ok, offline.message
    assert [m.step_index for m in states] == list(range(offline.time_s.size))
    angles = np.array([m.swing_angle_rad for m in states])
    rates = np.array([m.swing_rate_rad_s for m in states])
    np.testing.assert_array_equal(angles, offline.swing_angle_rad)
    np.testing.assert_array_equal(rates, offline.swing_rate_rad_s)
    assert [stamp_nanoseconds(m.header.stamp) for m in states] == [
        stamp_nanoseconds(stamp_from_seconds(float(t))) for t in offline.time_s]


# -- lockstep ----------------------------------------------------------------------------
@pytest.mark.both_executors
def test_lockstep_case4_equals_the_offline_computation(ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 4, duration_s=5.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    clock_box = probe.subscribe('/clock', Clock, qos.CLOCK_QOS)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False})
    start_when_listening(probe, listeners=2)
    wait_for_output(probe, simulator, r'run_state finished at step 5000', 120)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, config.step_count + 1, timeout_s=30)
    unique = unique_states(states)
    assert_equals_offline(unique, config)
    # A state is only sent twice when its force was late: at most the first one, while
    # discovery settles, and then the simulator counts it.
    probe.spin_until(lambda: latest_simulator(probe).get('run_state') == 'finished', 10,
                     'the final diagnostics')
    assert len(states) - len(unique) == int(latest_simulator(probe)['resends'])
    # /clock carries the simulation time of the steps, up to the last one.
    probe.wait_for_messages('/clock', 1, timeout_s=10, predicate=lambda c: abs(
        seconds_from_stamp(c.clock) - config.duration_s) <= 1e-9)
    clock_times = np.array([seconds_from_stamp(c.clock) for c in clock_box])
    assert clock_times.size > 100 and np.all(np.diff(clock_times) > 0)


def test_wall_aero_restart_mid_run_times_out_then_carries_on_exactly(
        ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 4, duration_s=4.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    first = ros_graph.start('slung_sim', 'wall_aero', params_file=params, name='wall_aero_1')
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params, parameters={
        'autostart': False, 'real_time_factor': 1.0, 'timeout_s': 0.3,
        'timeout_policy': 'pause'})
    start_when_listening(probe, listeners=2)
    probe.spin_until(lambda: len(states) > 1000, 30, '1 s of the run')
    assert first.stop(signal.SIGINT) == 0, first.output()
    wait_for_output(probe, simulator, r'timeout: no wall force for step \d+', 20)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params, name='wall_aero_2')
    wait_for_output(probe, simulator, r'wall force back at step \d+ after [0-9.]+ s', 30)
    wait_for_output(probe, simulator, r'run_state finished at step 4000', 60)
    # The probe reads the log between messages, so on a loaded machine it trails the
    # simulator by thousands of states (2214 of 4000 at load 12): a watchdog, not a bound.
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, 1, timeout_s=120,
                            predicate=lambda m: m.step_index == config.step_count)
    probe.spin_for(0.5)
    # Paused, not held: the run is still the offline one, step for step.
    assert_equals_offline(unique_states(states), config)
    final = latest_simulator(probe)
    assert int(final['timeouts']) >= 1 and int(final['held_steps']) == 0


def test_hold_policy_steps_on_with_the_last_force(ros_graph, tmp_path: Path) -> None:
    params, _config = case_file(tmp_path, 4, duration_s=30.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params, parameters={
        'autostart': False, 'timeout_s': 0.05, 'timeout_policy': 'hold',
        'real_time_factor': 1.0})
    start_when_listening(probe, listeners=2)
    probe.spin_until(lambda: len(states) > 300, 30, 'the run to go')
    wall_aero.stop(signal.SIGINT)
    wait_for_output(probe, simulator, r'timeout: .*holding the last force', 20)
    # Index by step, not by message count: the simulator re-sends the state it waits on.
    last_before = max(m.step_index for m in states)
    probe.spin_until(lambda: max(m.step_index for m in states) >= last_before + 5, 10,
                     'held steps')
    held = [m for m in unique_states(states) if m.step_index > last_before]
    assert [m.step_index for m in held] == list(range(last_before + 1,
                                                      last_before + 1 + len(held)))
    probe.spin_until(lambda: int(latest_simulator(probe).get('held_steps', 0)) >= 5, 10,
                     'the held steps to be reported')


# -- realtime ----------------------------------------------------------------------------
@pytest.mark.both_executors
def test_realtime_keeps_its_rate_and_reports_the_force_age(ros_graph, tmp_path: Path) -> None:
    dt_s = 0.005
    params, _config = case_file(tmp_path, 4, dt_s=dt_s, duration_s=20.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'mode': 'realtime', 'status_period_s': 0.5})
    probe.spin_until(lambda: len(states) > 50, 30, 'the realtime loop to run')
    first_step, first_time = states[-1].step_index, time.monotonic()
    probe.spin_for(5.0)
    last_step, last_time = states[-1].step_index, time.monotonic()
    steps_per_s = (last_step - first_step) / (last_time - first_time)
    probe.spin_until(lambda: 'tick_rate_hz' in latest_simulator(probe)
                     and math.isfinite(float(latest_simulator(probe)['tick_rate_hz'])), 10,
                     'realtime statistics')
    # The loop keeps the preset's rate, or says loudly that it could not: a stall of the
    # machine (a 2-core CI runner) is an OVERRUN line and an unhealthy run, after which
    # the catch-up steps make any short window's rate meaningless. The line comes from
    # the loop's rate check, up to a second after a stall: give it two.
    probe.spin_for(2.0)
    report = latest_simulator(probe)
    if 'OVERRUN' in simulator.output():
        # The status that says so is the next one after the line (status_period_s 0.5).
        probe.spin_until(lambda: latest_simulator(probe).get('loop_health') == 'overrun', 10,
                         'a status reporting the overrun the simulator printed')
        report = latest_simulator(probe)
    else:
        assert steps_per_s == pytest.approx(1.0 / dt_s, rel=0.05)
    # Each step holds the latest force: the one for its own state (age 0) when wall_aero
    # answered within the tick, one step older for a step taken to catch up a late tick.
    assert 0.0 <= float(report['force_age_steps_p50']) <= float(report['force_age_steps_p99']) \
        <= float(report['force_age_steps_max'])
    assert 0.0 <= float(report['force_age_steps_mean']) <= float(report['force_age_steps_max'])
    assert 0.0 <= float(report['time_since_arrival_s_max']) < 1.0
    assert float(report['tick_rate_hz']) > 0.0
    assert report['mode'] == 'realtime'


# -- the monitor ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize('case, start_deg, noise_deg, source_type, expected', [
    (1, 30.0, 0.5, 'LoadState', 'STABLE'),
    (2, 30.0, 0.5, 'TrackedAngle', 'STABLE'),
    (3, 5.0, 0.0, 'LoadState', 'ALERT'),
    (4, 30.0, 0.0, 'TrackedAngle', 'ALERT'),
])
def test_monitor_verdict_on_the_cases(ros_graph, tmp_path: Path, case: int, start_deg: float,
                                      noise_deg: float, source_type: str, expected: str
                                      ) -> None:
    params, config = case_file(tmp_path, case, initial_angle_rad=math.radians(start_deg),
                               duration_s=40.0)
    topic = '/test/angle_source'
    probe = ros_graph.probe
    statuses = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    # The monitor finds the source's type in the graph (source_type auto), and the
    # source topic is set by remapping, as a user would. It runs on sim time with no
    # /clock at all: it judges the samples by their stamps, never by its own clock.
    monitor = ros_graph.start('slung_sim', 'monitor', parameters={'use_sim_time': True},
                              ros_args=['-r', f'{qos.LOAD_STATE_TOPIC}:={topic}'])
    source = ros_graph.start_argv(
        [sys.executable, str(HERE / 'trace_publisher.py'), str(params), source_type, topic,
         '0.005', repr(math.radians(noise_deg)), '3'], 'trace_publisher')
    wait_for_output(probe, monitor, rf'monitoring {source_type} on {topic}', 30)
    wait_for_output(probe, source, r'published \d+ samples', 120)
    end_s = config.duration_s
    probe.wait_for_messages(qos.DIVERGENCE_TOPIC, 1, timeout_s=30,
                            predicate=lambda m: seconds_from_stamp(m.header.stamp)
                            >= end_s - 0.2)
    states = {m.state for m in statuses}
    alerts = {DivergenceStatus.STATE_GROWING, DivergenceStatus.STATE_DIVERGED}
    assert all(m.source_topic == topic for m in statuses)
    if expected == 'ALERT':
        assert states & alerts, monitor.output()
        assert statuses[-1].state in alerts
        assert statuses[-1].growth_rate_per_s > statuses[-1].growth_rate_threshold_per_s \
            or statuses[-1].state == DivergenceStatus.STATE_DIVERGED
        assert 'GROWING' in monitor.output() or 'DIVERGED' in monitor.output()
    else:
        assert not states & alerts, monitor.output()
        assert statuses[-1].state == DivergenceStatus.STATE_STABLE
        assert abs(statuses[-1].growth_rate_per_s) < statuses[-1].growth_rate_threshold_per_s
    last = statuses[-1]
    assert last.frequency_rad_s == pytest.approx(config.small_angle_frequency_rad_s, rel=0.05)
    assert last.window_sample_count > 0 and last.nan_sample_count == 0


def test_monitor_skips_and_counts_nan_samples(ros_graph) -> None:
    probe = ros_graph.probe
    # Subscribed before the monitor starts; wait_for_messages reads what it got.
    probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    ros_graph.start('slung_sim', 'monitor', parameters={'source_type': 'LoadState',
                                                        'status_period_s': 0.0})
    publisher = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, 20, 'the monitor')
    angles = [0.1, math.nan, 0.2, math.nan, math.nan, 0.3]
    for k, angle in enumerate(angles):
        publisher.publish(load_state_message(k, 0.01 * k, angle, math.nan, 0.47))
    probe.wait_for_messages(qos.DIVERGENCE_TOPIC, 1, timeout_s=20,
                            predicate=lambda m: m.nan_sample_count == 3
                            and m.window_sample_count == 3)


# -- wall_aero -------------------------------------------------------------------------------
def test_wall_aero_answers_any_source_with_the_same_stamp_and_survives_nan(
        ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 2)
    probe = ros_graph.probe
    remapped = '/remapped/wall_force'
    forces = probe.subscribe(remapped, WallForce, qos.STATE_QOS)
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params,
                                ros_args=['-r', f'{qos.WALL_FORCE_TOPIC}:={remapped}'])
    publisher = probe.node.create_publisher(LoadState, qos.LOAD_STATE_TOPIC, qos.STATE_QOS)
    probe.spin_until(lambda: publisher.get_subscription_count() > 0, 20, 'wall_aero')
    probe.wait_for_topic(remapped)
    from slung_sim.physics.walls.models import make_wall_model
    model = make_wall_model(config.wall_model, config)
    angles = [0.3, math.nan, -0.2, math.inf]
    # One at a time: wall_aero answers the newest state it has (qos.CONTROL_QOS).
    for k, angle in enumerate(angles):
        message = load_state_message(40 + k, 1.25 + k, angle, 0.0, config.centre_distance_m,
                                     source=LoadState.SOURCE_VISION)
        publisher.publish(message)
        probe.wait_for_messages(remapped, k + 1, timeout_s=20)
    for k, (angle, force) in enumerate(zip(angles, forces)):
        assert force.step_index == 40 + k
        assert seconds_from_stamp(force.header.stamp) == pytest.approx(1.25 + k, abs=1e-9)
        if math.isfinite(angle):
            expected = model.evaluate(angle)
            assert force.lateral_force_n == expected.lateral_force_n
            assert force.stiffness_n_per_m == expected.stiffness_n_per_m
            assert list(force.image_positions_m) == list(expected.image_positions_m)
            assert force.model_name == config.wall_model
            # Yaw locked (the default): contract version 2's yaw fields are NaN.
            assert force.contract_version == WallForce.CONTRACT_VERSION
            assert math.isnan(force.yaw_moment_n_m)
            assert math.isnan(force.airload_side_force_n)
        else:
            assert math.isnan(force.lateral_force_n) and math.isnan(force.stiffness_n_per_m)
            assert list(force.image_positions_m) == []
    assert wall_aero.is_running()
    assert 'has no wall force' in wall_aero.output()


def test_simulator_rejects_a_nan_wall_force(ros_graph, tmp_path: Path) -> None:
    params, _config = case_file(tmp_path, 4, duration_s=0.01)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    publisher = probe.node.create_publisher(WallForce, qos.WALL_FORCE_TOPIC, qos.STATE_QOS)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'timeout_s': 5.0})
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, 1, timeout_s=30)
    state = states[0]
    nan_force = WallForce(header=state.header, step_index=state.step_index,
                          lateral_force_n=math.nan, stiffness_n_per_m=math.nan)
    publisher.publish(nan_force)
    wait_for_output(probe, simulator, r'rejected a non-finite wall force for step 0', 20)
    # The step was not integrated; a good force for it then advances the run.
    publisher.publish(WallForce(header=state.header, step_index=0, lateral_force_n=0.0,
                                stiffness_n_per_m=0.0))
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, 1, timeout_s=20,
                            predicate=lambda m: m.step_index == 1)
    assert all(math.isfinite(m.swing_angle_rad) for m in states)


# -- services and parameters -----------------------------------------------------------
def set_parameter(probe, node: str, name: str, value) -> object:
    kinds = {bool: (ParameterType.PARAMETER_BOOL, 'bool_value'),
             float: (ParameterType.PARAMETER_DOUBLE, 'double_value'),
             str: (ParameterType.PARAMETER_STRING, 'string_value')}
    kind, field = kinds[type(value)]
    request = SetParameters.Request(parameters=[ParameterMsg(
        name=name, value=ParameterValue(type=kind, **{field: value}))])
    return probe.call_service(SetParameters, f'/{node}/set_parameters', request).results[0]


def test_invalid_parameters_are_rejected_with_their_reasons(ros_graph, tmp_path: Path
                                                            ) -> None:
    params, _ = case_file(tmp_path, 4)
    bad = ros_graph.start('slung_sim', 'simulator', params_file=params,
                          parameters={'dt_s': -0.001}, name='bad_simulator')
    assert bad.wait_for_exit(30) == 2
    assert 'dt_s' in bad.output() and 'Traceback' not in bad.output()
    bad_mode = ros_graph.start('slung_sim', 'simulator', params_file=params,
                               parameters={'mode': 'warp'}, name='bad_mode')
    assert bad_mode.wait_for_exit(30) == 2
    assert "mode='warp'" in bad_mode.output()

    ros_graph.start('slung_sim', 'simulator', params_file=params,
                    parameters={'autostart': False})
    ros_graph.start('slung_sim', 'monitor')
    probe = ros_graph.probe
    rejected = set_parameter(probe, 'simulator', 'damping_n_m_s_per_rad', -1.0)
    assert not rejected.successful and 'damping_n_m_s_per_rad' in rejected.reason
    rejected = set_parameter(probe, 'simulator', 'timeout_policy', 'sometimes')
    assert not rejected.successful and 'timeout_policy' in rejected.reason
    rejected = set_parameter(probe, 'simulator', 'box_length_m', 0.3)
    assert not rejected.successful and 'read-only' in rejected.reason
    accepted = set_parameter(probe, 'simulator', 'forcing_gain_s', 0.07)
    assert accepted.successful, accepted.reason
    rejected = set_parameter(probe, 'monitor', 'growth_rate_clear_per_s', 0.5)
    assert not rejected.successful and 'growth_rate_clear_per_s' in rejected.reason
    accepted = set_parameter(probe, 'monitor', 'amplitude_threshold_rad', 0.6)
    assert accepted.successful, accepted.reason


@pytest.mark.both_executors
def test_pause_resume_and_reset(ros_graph, tmp_path: Path) -> None:
    params, config = case_file(tmp_path, 4, duration_s=2.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'real_time_factor': 1.0, 'autostart': False})
    start_when_listening(probe, listeners=2)
    probe.spin_until(lambda: len(states) > 200, 30, 'the run to go')
    paused = probe.call_service(SetBool, '/simulator/pause', SetBool.Request(data=True))
    assert paused.success, paused.message
    probe.spin_for(0.3)
    count = len(states)
    probe.spin_for(0.5)
    assert len(states) == count, 'a paused simulator publishes nothing'
    resumed = probe.call_service(SetBool, '/simulator/pause', SetBool.Request(data=False))
    assert resumed.success, resumed.message
    wait_for_output(probe, simulator, r'run_state finished at step 2000', 30)
    # real_time_factor 1: the 2 s run took at least 2 s of wall time (plus the pause).
    elapsed_s = float(re.search(r'2000 steps in ([0-9.]+) s', simulator.output()).group(1))
    assert elapsed_s >= config.duration_s
    probe.spin_for(0.3)
    assert_equals_offline(unique_states(states), config)
    states.clear()
    reset = probe.call_service(Trigger, '/simulator/reset', Trigger.Request())
    assert reset.success, reset.message
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, 1, timeout_s=20,
                            predicate=lambda m: m.step_index == 0)
    assert states[0].swing_angle_rad == config.initial_angle_rad


def test_simulator_stops_on_wall_contact_and_says_so(ros_graph, tmp_path: Path) -> None:
    # A strong wall-derivative gain drives the box into the wall.
    params, _config = case_file(tmp_path, 4, duration_s=60.0)
    probe = ros_graph.probe
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'forcing_gain_s': 2.0})
    wait_for_output(probe, simulator, r'run_state wall_contact at step \d+', 120)
    assert simulator.is_running(), 'it stays up for ~/reset'


# -- processes ---------------------------------------------------------------------------
@pytest.mark.both_executors
@pytest.mark.parametrize('executable', ['simulator', 'wall_aero', 'monitor'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_every_node_stops_cleanly_on_sigint_and_sigterm(ros_graph, executable: str,
                                                        sig: int) -> None:
    process = ros_graph.start('slung_sim', executable)
    process.wait_for_output(r'ready|waiting for|monitoring', timeout_s=30)
    assert process.stop(sig, timeout_s=10) == 0, process.output()
    assert 'Traceback' not in process.output()
