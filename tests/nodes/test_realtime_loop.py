"""The real-time loop as separate processes: a starved loop overruns loudly and its
policy is honoured, a backlog is dropped instead of worked through, and lockstep stays
exact with the whole graph (monitor and recorder) attached."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from slung_interfaces.msg import DivergenceStatus, LoadState, WallForce
from slung_sim.physics.pendulum.integrate import simulate
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import stamp_from_seconds, stamp_nanoseconds

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_graph import (
    PROBE_STATE_QOS,
    case_file,
    latest_simulator,
    simulator_diagnostics,
    start_when_listening,
    unique_states,
    wait_for_output,
)

pytestmark = pytest.mark.ros

#: A 500 Hz loop (kind to a busy test machine) whose wall_aero takes 20 ms a state: a
#: force is then at least 10 steps old, well past max_force_age_steps = 2.
DT_S = 0.002
STARVED_DELAY_S = 0.02
STATUS_PERIOD_S = 0.5


def start_starved_loop(ros_graph, tmp_path: Path, policy: str, duration_s: float = 20.0,
                       **simulator_parameters):
    params, config = case_file(tmp_path, 4, dt_s=DT_S, duration_s=duration_s)
    ros_graph.start('slung_sim', 'wall_aero', params_file=params,
                    parameters={'test_delay_per_state_s': STARVED_DELAY_S})
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params, parameters={
        'mode': 'realtime', 'autostart': False, 'overrun_policy': policy,
        'status_period_s': STATUS_PERIOD_S, **simulator_parameters})
    return simulator, config


def overrun_step(simulator) -> int:
    match = re.search(r'OVERRUN: .* at step (\d+)', simulator.output())
    assert match, simulator.output()
    return int(match.group(1))


@pytest.mark.parametrize('policy', ['warn', 'pause', 'stop'])
def test_a_starved_loop_overruns_within_one_status_period_and_honours_the_policy(
        ros_graph, tmp_path: Path, policy: str) -> None:
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    verdicts = probe.subscribe(qos.DIVERGENCE_TOPIC, DivergenceStatus, qos.STATUS_QOS)
    ros_graph.start('slung_sim', 'monitor')
    simulator, _config = start_starved_loop(ros_graph, tmp_path, policy)
    start_when_listening(probe, listeners=3)
    wait_for_output(probe, simulator, r'OVERRUN: ', 30)
    # Seen within one status period of the run's (simulated) start, and said at once
    # in /diagnostics as an ERROR with loop_health overrun.
    assert overrun_step(simulator) * DT_S <= STATUS_PERIOD_S
    probe.spin_until(lambda: latest_simulator(probe).get('loop_health') == 'overrun', 10,
                     'loop_health overrun in /diagnostics')
    # The monitor marks its verdicts from then on.
    probe.spin_until(lambda: any(v.loop_health == DivergenceStatus.LOOP_HEALTH_OVERRUN
                                 for v in verdicts), 10, 'a verdict marked OVERRUN')
    if policy == 'stop':
        probe.spin_until(lambda: latest_simulator(probe).get('run_state') == 'overrun', 10,
                         'run_state overrun')
        final = latest_simulator(probe)
        assert 'force age' in final['stop_reason']
        last = max(m.step_index for m in states)
        probe.spin_for(1.0)
        assert max(m.step_index for m in states) == last, 'stepped after the stop'
        # Nothing older than the limit was integrated: the run ended first.
        assert float(final['force_age_steps_max']) <= 2
        return
    first = max(m.step_index for m in states)
    probe.spin_until(lambda: max(m.step_index for m in states) > first + 20, 20,
                     'the run to go on after the overrun')
    counter = 'overrun_steps' if policy == 'warn' else 'overrun_pauses'
    probe.spin_until(lambda: int(latest_simulator(probe).get(counter, 0)) > 0
                     and float(latest_simulator(probe).get('step_index', 0)) > first, 10,
                     f'a status with {counter}')
    final = latest_simulator(probe)
    assert final['run_state'] == 'running' and int(final['overruns']) >= 1
    if policy == 'warn':
        # It went on with old forces, and says how many steps it integrated past the limit.
        assert float(final['force_age_steps_max']) > 2
    else:
        # Paused until the force answered the current state again: never an old force.
        assert float(final['force_age_steps_max']) <= 2
        assert 'loop healthy again: resuming at step' in simulator.output()


def test_the_realtime_loop_drops_a_backlog_instead_of_working_through_it(
        ros_graph, tmp_path: Path) -> None:
    probe = ros_graph.probe
    forces = probe.subscribe(qos.WALL_FORCE_TOPIC, WallForce, PROBE_STATE_QOS)
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    run_s = 6.0
    simulator, config = start_starved_loop(ros_graph, tmp_path, 'warn', duration_s=run_s,
                                           max_catch_up_steps=0)
    start_when_listening(probe, listeners=2)
    wait_for_output(probe, simulator, r'run_state finished', 60)
    probe.spin_for(1.0)
    final = latest_simulator(probe)
    # Working through a backlog, wall_aero (one state per 20 ms against one per 2 ms)
    # would end answering states about (1 - 2/20) * 3000 = 2700 steps old; newest-only,
    # a force is a few of wall_aero's turns old at most.
    backlog_age = (1.0 - DT_S / STARVED_DELAY_S) * config.step_count
    assert float(final['force_age_steps_max']) < 0.1 * backlog_age
    assert int(final['forces_superseded']) > 0.5 * config.step_count
    answered = sorted({f.step_index for f in forces})
    assert len(answered) < 0.5 * len(unique_states(states))
    # The last state was answered soon after it was sent, not seconds later.
    assert answered[-1] >= config.step_count - 0.5 / DT_S
    assert 'Traceback' not in simulator.output()


def test_lockstep_is_exact_with_the_whole_graph_attached(ros_graph, tmp_path: Path) -> None:
    from mcap_ros2.reader import read_ros2_messages
    params, config = case_file(tmp_path, 4, duration_s=3.0)
    probe = ros_graph.probe
    states = probe.subscribe(qos.LOAD_STATE_TOPIC, LoadState, PROBE_STATE_QOS)
    bag = tmp_path / 'bag'
    ros_graph.start('slung_sim', 'wall_aero', params_file=params)
    ros_graph.start('slung_sim', 'monitor')
    recorder = ros_graph.start('slung_sim', 'recorder', parameters={'output': str(bag)})
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params,
                                parameters={'autostart': False})
    start_when_listening(probe, listeners=4)
    wait_for_output(probe, simulator, rf'run_state finished at step {config.step_count}', 120)
    probe.wait_for_messages(qos.LOAD_STATE_TOPIC, 1, timeout_s=30,
                            predicate=lambda m: m.step_index == config.step_count)
    offline = simulate(config)
    unique = unique_states(states)
    # Bit for bit: exact equality, no tolerance.
    assert [m.step_index for m in unique] == list(range(config.step_count + 1))
    assert np.array_equal([m.swing_angle_rad for m in unique], offline.swing_angle_rad)
    assert np.array_equal([m.swing_rate_rad_s for m in unique], offline.swing_rate_rad_s)
    # Stamps are the offline times, as the simulator converts them (integer ns).
    assert [stamp_nanoseconds(m.header.stamp) for m in unique] == [
        stamp_nanoseconds(stamp_from_seconds(t)) for t in offline.time_s]
    assert latest_simulator(probe)['loop_health'] == 'ok'
    assert any(d.get('force_age_steps_max') == '0' for d in simulator_diagnostics(probe))
    probe.spin_for(1.0)
    assert recorder.stop() == 0, recorder.output()
    recorded = {}
    for item in read_ros2_messages(str(next(bag.glob('*.mcap'))),
                                   topics=[qos.LOAD_STATE_TOPIC]):
        recorded.setdefault(item.ros_msg.step_index, item.ros_msg.swing_angle_rad)
    assert sorted(recorded) == list(range(config.step_count + 1))
    assert np.array_equal([recorded[k] for k in sorted(recorded)], offline.swing_angle_rad)


def _scheduler_policies(pid: int) -> set[int]:
    """The scheduling policy of every thread of ``pid``."""
    import os
    policies = set()
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            policies.add(os.sched_getscheduler(int(task)))
        except ProcessLookupError:
            continue
    return policies


@pytest.mark.skipif(not hasattr(__import__('os'), 'sched_setscheduler'),
                    reason='no SCHED_FIFO on this operating system')
def test_realtime_priority_puts_every_thread_of_the_loop_on_sched_fifo(ros_graph,
                                                                      tmp_path: Path) -> None:
    import os
    params, _ = case_file(tmp_path, 4, dt_s=DT_S, duration_s=1.0)
    simulator = ros_graph.start('slung_sim', 'simulator', params_file=params, parameters={
        'mode': 'realtime', 'autostart': False, 'realtime_priority': 5})
    wall_aero = ros_graph.start('slung_sim', 'wall_aero', params_file=params,
                                parameters={'realtime_priority': 5})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        permitted = True
    except PermissionError:
        permitted = False
    for process, line in ((simulator, 'the loop runs on SCHED_FIFO at priority 5'),
                          (wall_aero, 'wall_aero runs on SCHED_FIFO at priority 5')):
        if permitted:
            wait_for_output(ros_graph.probe, process, line, 30.0)
            assert _scheduler_policies(process.popen.pid) == {os.SCHED_FIFO}
        else:
            # Not permitted: one warning that says why, and the loop goes on.
            wait_for_output(ros_graph.probe, process, 'realtime_priority 5: not permitted',
                            30.0)
            assert os.SCHED_FIFO not in _scheduler_policies(process.popen.pid)


@pytest.mark.parametrize('mode, health, allow, unclean, expected', [
    ('realtime', 'ok', False, {}, []),
    ('realtime', 'overrun', False, {}, ['the loop overran (its verdicts are marked)']),
    ('realtime', 'overrun', True, {}, []),
    ('lockstep', 'overrun', False, {}, ['the loop held steps (not the exact run)']),
    ('lockstep', 'ok', True, {'recorder': None},
     ["processes did not exit cleanly: {'recorder': None}"]),
])
def test_the_main_job_says_when_its_results_cannot_be_trusted(mode, health, allow, unclean,
                                                              expected) -> None:
    from slung_sim.tools.closed_loop.run import trust_problems
    from slung_sim.tools.closed_loop.summary import RunReport
    report = RunReport(simulator={'mode': mode, 'loop_health': health},
                       unclean_exits=unclean)
    assert trust_problems(report, allow) == expected
