"""The encoder node as a process: a real serial path through a pseudo-terminal, CSV logs.

The device (``pty_device.py``, a separate process) sends ``<time_us>,<counts>`` at
1 kHz for a known motion on a drifting clock, with garbage, count spikes and times
going backwards mixed in, and a gap. Tolerances follow from the encoder and the
differentiator, per sample:

- angle: the counts are the truth rounded, so ``|error| <= q / 2`` (q = one count);
- rate: the node's rate is ``w . counts`` with the local-polynomial weights ``w`` of
  that sample's window (recomputed here from the window: ``np.linalg.pinv`` of the
  Vandermonde matrix on the device times). So ``|error| <= |w . truth - truth'|``
  (the fit's own bias on the true motion) ``+ (q / 2) sum |w|`` (worst-case rounding)
  ``+ |truth'| 1e-4`` (a clock-rate estimate off by up to 100 ppm);
- stamp: the sampling instant plus at most the minimum transport delay of a clock
  block; one sample period (1 ms) bounds it once the fit has its first block (the
  first 0.5 s are excluded: until then the stamp rests on the first arrivals alone).
"""
from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('slung_interfaces.msg', reason='ROS workspace not sourced (source env.sh)')

from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import Trigger

from slung_interfaces.msg import LoadState
from slung_sim.encoder.csv_log import write_encoder_log
from slung_sim.encoder.emulator import device_samples
from slung_sim.encoder.geometry import EncoderGeometry
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import diagnostic_values, seconds_from_stamp

HERE = Path(__file__).resolve().parent
DEVICE = HERE / 'pty_device.py'
TOPIC = '/encoder/load_state'
HALF_WIDTH = 5            # the node's default 11-sample rate window
STAMP_TOLERANCE_S = 1e-3  # one sample period at 1 kHz
CLOCK_SETTLE_S = 0.5      # one clock block


def _weights(offsets: np.ndarray) -> np.ndarray:
    degree = min(2, offsets.size - 1)
    scale = np.max(np.abs(offsets))
    return np.linalg.pinv(np.vander(offsets / scale, degree + 1, increasing=True))[1] / scale


def rate_tolerances(device_time_s: np.ndarray, true_angle: np.ndarray,
                    true_rate: np.ndarray, resolution: float, max_gap_s: float = 0.05
                    ) -> np.ndarray:
    """Per-sample bound on the rate error (module docstring), from each window."""
    segment = np.concatenate([[0], np.cumsum(np.diff(device_time_s) > max_gap_s)])
    bounds = np.empty(device_time_s.size)
    for i in range(device_time_s.size):
        low, high = max(i - HALF_WIDTH, 0), min(i + HALF_WIDTH, device_time_s.size - 1)
        window = np.arange(low, high + 1)
        window = window[segment[window] == segment[i]]
        w = _weights(device_time_s[window] - device_time_s[i])
        bias = abs(w @ true_angle[window] - true_rate[i])
        bounds[i] = bias + 0.5 * resolution * np.sum(np.abs(w)) + abs(true_rate[i]) * 1e-4
    return bounds


def _start_device(ros_graph, tmp_path: Path, *options: str):
    link, truth, go = tmp_path / 'ttyENC0', tmp_path / 'truth.npz', tmp_path / 'go'
    device = ros_graph.start_argv([sys.executable, str(DEVICE), str(link), str(truth),
                                   str(go), *options], 'device')
    device.wait_for_output('ready')
    return device, link, truth, go


def _start_node(ros_graph, link: Path, **parameters):
    probe = ros_graph.probe
    states = probe.subscribe(TOPIC, LoadState, qos.STATE_QOS)
    diagnostics = probe.subscribe('/diagnostics', DiagnosticArray, qos.STATUS_QOS)
    node = ros_graph.start('slung_sim', 'encoder', parameters={
        'port': str(link), **parameters})
    probe.wait_for_topic(TOPIC)
    # The first status means discovery is done both ways (the state topic's too).
    probe.wait_for_messages('/diagnostics', 1)
    return node, states, diagnostics


def _encoder_status(diagnostics) -> dict[str, str]:
    for array in reversed(diagnostics):
        for status in array.status:
            if status.name.startswith('encoder'):
                return diagnostic_values(status)
    raise AssertionError('no encoder status on /diagnostics')


@pytest.mark.both_executors
@pytest.mark.ros
def test_serial_angles_rates_and_stamps_match_the_truth(ros_graph, tmp_path):
    device, link, truth_path, go = _start_device(
        ros_graph, tmp_path, '--duration-s', '4', '--garbage-every', '97',
        '--spike-every', '251', '--backwards-every', '307', '--gap', '2.0', '2.2',
        '--drift-ppm', '150', '--clock-offset-s', '12.345')
    node, states, diagnostics = _start_node(ros_graph, link)
    go.touch()
    device.wait_for_output('done', timeout_s=60.0)
    truth = np.load(truth_path)
    count = truth['angle_rad'].size
    ros_graph.probe.wait_for_messages(TOPIC, count, timeout_s=20.0)
    ros_graph.probe.spin_for(1.5)     # one more status, and nothing extra arrives
    assert len(states) == count
    assert [m.step_index for m in states] == list(range(count))
    assert {m.source for m in states} == {LoadState.SOURCE_ENCODER}

    q = float(truth['resolution_rad'])
    angle = np.array([m.swing_angle_rad for m in states])
    assert np.max(np.abs(angle - truth['angle_rad'])) <= q / 2 + 1e-12

    rate = np.array([m.swing_rate_rad_s for m in states])
    bound = rate_tolerances(truth['device_time_s'], truth['angle_rad'], truth['rate_rad_s'], q)
    excess = np.abs(rate - truth['rate_rad_s']) - bound
    assert np.all(excess <= 0.0), (f'{np.count_nonzero(excess > 0)} rates out of bounds, '
                                   f'worst by {excess.max():.3g} rad/s')
    assert np.all(np.isnan([m.yaw_angle_rad for m in states]))

    stamp = np.array([seconds_from_stamp(m.header.stamp) for m in states])
    error = stamp - truth['true_stamp_s']
    settled = truth['true_stamp_s'] >= truth['true_stamp_s'][0] + CLOCK_SETTLE_S
    assert np.all(np.diff(stamp) > 0.0)
    assert np.max(np.abs(error[settled])) <= STAMP_TOLERANCE_S, (
        f'stamp error {error[settled].min() * 1e3:.3f} .. {error[settled].max() * 1e3:.3f} ms')

    status = _encoder_status(diagnostics)
    assert int(status['garbage']) == int(truth['garbage'])
    assert int(status['count_jumps']) == int(truth['spikes'])
    assert int(status['time_backwards']) == int(truth['backwards'])
    assert int(status['gaps']) == 1 and int(status['device_restarts']) == 0
    assert status['connected'] == 'True'
    print(f'stamp error after {CLOCK_SETTLE_S} s: mean {error[settled].mean() * 1e3:.3f} ms, '
          f'max {np.abs(error[settled]).max() * 1e3:.3f} ms (lines were sent up to '
          f'{(truth["sent_at_s"] - truth["true_stamp_s"]).max() * 1e3:.2f} ms late); '
          'device drift '
          f'{float(status["device_drift_ppm"]):.1f} ppm (150 sent); rate error RMS '
          f'{np.sqrt(np.mean((rate - truth["rate_rad_s"]) ** 2)):.4f} rad/s')
    assert node.stop(signal.SIGTERM) == 0


@pytest.mark.ros
def test_serial_reconnects_after_unplug(ros_graph, tmp_path):
    device, link, truth_path, go = _start_device(
        ros_graph, tmp_path, '--duration-s', '4', '--replug-at-s', '1.5',
        '--replug-pause-s', '1.0')
    node, states, diagnostics = _start_node(ros_graph, link, reconnect_period_s=0.2)
    go.touch()
    device.wait_for_output('replugged', timeout_s=30.0)
    replugged_at = time.time()
    device.wait_for_output('done', timeout_s=60.0)
    truth = np.load(truth_path)
    last_true_s = float(truth['true_stamp_s'][-1])
    # The last line sent has come through (its stamp is within the tolerance of its
    # instant): the probe may take a while to take in the whole stream.
    ros_graph.probe.spin_until(lambda: bool(states) and seconds_from_stamp(
        states[-1].header.stamp) >= last_true_s - STAMP_TOLERANCE_S, 30.0,
        'the state of the last line sent')
    ros_graph.probe.spin_for(1.5)
    node.wait_for_output('encoder lost')
    node.wait_for_output('encoder back')
    assert node.is_running()
    stamp = np.array([seconds_from_stamp(m.header.stamp) for m in states])
    after = stamp > replugged_at
    assert np.count_nonzero(after) > 1000     # about 1.5 s of the second plug-in
    # The port is flushed at each open, so the second plug-in's states are the last
    # lines sent, all of them, in order.
    angle = np.array([m.swing_angle_rad for m in states])[after]
    q = float(truth['resolution_rad'])
    tail = truth['angle_rad'][-angle.size:]
    assert np.max(np.abs(angle - tail)) <= q / 2 + 1e-12
    true_stamp_s = truth['true_stamp_s'][-angle.size:]
    settled = true_stamp_s >= true_stamp_s[0] + CLOCK_SETTLE_S
    error = stamp[after] - truth['true_stamp_s'][-angle.size:]
    assert np.max(np.abs(error[settled])) <= STAMP_TOLERANCE_S
    status = _encoder_status(diagnostics)
    assert (status['connected'], status['disconnects'], status['reconnects']) == \
        ('True', '1', '1')
    assert node.stop(signal.SIGINT) == 0


@pytest.mark.ros
def test_zero_at_rest_and_refused_in_motion(ros_graph, tmp_path):
    rest_angle = 0.2
    device, link, truth_path, go = _start_device(
        ros_graph, tmp_path, '--duration-s', '3.5', '--hold-s', '2.0', '--rest-angle-rad',
        str(rest_angle), '--drift-ppm', '0')
    node, states, _ = _start_node(ros_graph, link)
    probe = ros_graph.probe
    go.touch()
    started = time.time()
    # On the device's timeline (the probe may lag the node): at rest from 0 to 2 s.
    probe.spin_until(lambda: time.time() >= started + 0.8, 5.0, '0.8 s of rest')
    response = probe.call_service(Trigger, '/encoder/zero', Trigger.Request())
    zeroed_at = time.time()
    assert response.success, response.message
    assert zeroed_at < started + 2.0 - 0.5   # the zero's window was all at rest
    probe.spin_until(lambda: time.time() >= started + 2.6, 10.0, 'the swing')
    refused = probe.call_service(Trigger, '/encoder/zero', Trigger.Request())
    assert not refused.success and 'not at rest' in refused.message
    device.wait_for_output('done', timeout_s=60.0)
    truth = np.load(truth_path)
    probe.wait_for_messages(TOPIC, truth['angle_rad'].size, timeout_s=20.0)
    q = float(truth['resolution_rad'])
    stamp = np.array([seconds_from_stamp(m.header.stamp) for m in states])
    angle = np.array([m.swing_angle_rad for m in states])
    before, after = stamp < zeroed_at - 0.1, stamp > zeroed_at
    assert np.max(np.abs(angle[before] - truth['angle_rad'][before])) <= q / 2 + 1e-12
    # The zero is the rest angle's counts (itself rounded), so each angle is off by
    # at most one rounding of the sample and one of the zero.
    zeroed_truth = truth['angle_rad'][after] - rest_angle
    assert np.max(np.abs(angle[after] - zeroed_truth)) <= q + 1e-12
    assert node.stop(signal.SIGINT) == 0


@pytest.mark.ros
def test_missing_port_is_one_error_line_and_status_2(ros_graph, tmp_path):
    node = ros_graph.start('slung_sim', 'encoder',
                           parameters={'port': str(tmp_path / 'no_such_tty')})
    assert node.wait_for_exit(timeout_s=30.0) == 2
    lines = [line for line in node.output().splitlines() if line.strip()]
    assert len(lines) == 1 and 'no_such_tty' in lines[0] and 'Traceback' not in lines[0]


@pytest.mark.ros
@pytest.mark.parametrize('kind', ['counts_at_rate_4', 'degrees_as_fast_as_possible'])
def test_csv_log_played_at_a_rate_factor(ros_graph, tmp_path, kind):
    geometry = EncoderGeometry(8192.0)
    t = np.linspace(0.0, 6.0, 60001)
    # 50 Hz at 4 times its pace: 200 states/s, well within what a loaded shared core
    # publishes (800/s fell behind while other work ran).
    samples = device_samples(t, 0.3 * np.sin(4.0 * t), geometry, 50.0, 3.0)
    log = tmp_path / 'encoder.csv'
    if kind.startswith('counts'):
        write_encoder_log(log, samples.device_time_us, samples.counts)
        parameters = {'counts_per_revolution': 8192.0, 'rate': 4.0}
        expected_angle = geometry.sign * samples.counts * geometry.resolution_rad
    else:
        degrees = np.degrees(samples.counts * geometry.resolution_rad)
        lines = ['t_ms,pos_deg'] + [f'{float(tu) / 1000.0!r},{float(d)!r}' for tu, d in
                                    zip(samples.device_time_us, degrees)]
        log.write_text('\n'.join(lines) + '\n')
        parameters = {'csv_time_column': 't_ms', 'csv_time_unit': 'ms',
                      'csv_value_column': 'pos_deg', 'csv_value_unit': 'deg',
                      'as_fast_as_possible': True}
        expected_angle = np.radians(degrees)
    probe = ros_graph.probe
    states = probe.subscribe(TOPIC, LoadState, qos.STATE_QOS)
    # When the node published each state (the writer's source timestamp: the probe
    # itself may take the stream in more slowly than it is sent).
    published_ns: list[int] = []
    probe.node.create_subscription(LoadState, TOPIC, lambda m, info: published_ns.append(
        info['source_timestamp']), qos.STATE_QOS)
    node = ros_graph.start('slung_sim', 'encoder', parameters={
        'input': 'csv', 'csv_path': str(log), 'wait_for_subscribers': 2, **parameters})
    probe.wait_for_messages(TOPIC, samples.counts.size, timeout_s=30.0)
    assert node.wait_for_exit(timeout_s=20.0) == 0       # exit_when_done
    assert len(states) == samples.counts.size
    angle = np.array([m.swing_angle_rad for m in states])
    np.testing.assert_allclose(angle, expected_angle, rtol=0, atol=1e-12)
    stamp = np.array([seconds_from_stamp(m.header.stamp) for m in states])
    # csv_stamps=start: the log's own spacing from the start of playback, to the
    # precision of float64 seconds since the epoch (0.24 us).
    log_time = samples.device_time_us * 1e-6
    np.testing.assert_allclose(stamp - stamp[0], log_time - log_time[0],
                               atol=2 * np.spacing(stamp[-1]))
    rate = np.array([m.swing_rate_rad_s for m in states])
    true_rate = 0.3 * 4.0 * np.cos(4.0 * samples.true_time_s)
    bound = rate_tolerances(log_time, samples.true_angle_rad, true_rate,
                            geometry.resolution_rad, max_gap_s=0.05)
    assert np.all(np.abs(rate - true_rate) <= bound)
    probe.spin_until(lambda: len(published_ns) >= samples.counts.size, 10.0,
                     'every state on the second subscription')
    published_s = (np.asarray(published_ns) - published_ns[0]) * 1e-9
    span = published_s[-1]
    duration = log_time[-1] - log_time[0]
    if kind.startswith('counts'):
        # Paced at 4 times the log's timing. A state can be published late (the
        # executor was busy) but never early: state i goes out when sample i + 5 is
        # due. So against that schedule, shifted by the least lateness seen, most
        # states are on time (a wrong pace, 1x or as fast as possible, makes the
        # median lateness a good fraction of the 1.5 s run).
        due = np.minimum(np.arange(published_s.size) + HALF_WIDTH, published_s.size - 1)
        lateness = published_s - (log_time[due] - log_time[0]) / 4.0
        lateness -= lateness.min()
        assert np.median(lateness) < 0.05, f'median lateness {np.median(lateness):.3f} s'
    else:
        # Not paced: faster than the log's own timing.
        assert span < duration
