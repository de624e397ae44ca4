"""The encoder's pure modules: parsing, geometry, clock fit, rates, stream checks, logs.

Expected values are computed from the definitions (exact polynomials, the emulator's
own truth), never typed in.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from slung_sim.encoder.csv_log import read_encoder_log, write_encoder_log
from slung_sim.encoder.differentiator import (
    LocalPolynomialDifferentiator,
    derivative_weights,
)
from slung_sim.encoder.emulator import device_samples
from slung_sim.encoder.geometry import CounterUnwrap, EncoderGeometry
from slung_sim.encoder.lines import LineFormat, RawSample
from slung_sim.encoder.stream import EncoderStream, EncoderStreamConfig
from slung_sim.encoder.timebase import DeviceClockFit
from slung_sim.errors import SlungSimError


def test_default_line_format_parses_and_rejects():
    fmt = LineFormat()
    assert fmt.parse('123456,-789\r\n') == RawSample(0.123456, 123456, -789, None)
    for garbage in ('', '12a,3', '1,2,3', '\ufffd\ufffd', 'x' * 300, '1.5,2'):
        assert isinstance(fmt.parse(garbage), str), garbage


def test_regex_line_format_with_named_groups():
    fmt = LineFormat(r'T=(?P<time_ms>\d+) A=(?P<counts>-?\d+) B=(?P<yaw_counts>-?\d+)')
    assert fmt.has_yaw
    assert fmt.parse('T=250 A=-4 B=17') == RawSample(0.25, 250, -4, 17)
    with pytest.raises(SlungSimError, match='named group "counts"'):
        LineFormat(r'(?P<time_us>\d+),(\d+)')
    with pytest.raises(SlungSimError, match='not a regular expression'):
        LineFormat(r'(?P<time_us>\d+')


def test_geometry_inverse_and_counter_wrap():
    geometry = EncoderGeometry(4096.0, -1, 100.0)
    for angle in (-0.7, 0.0, 0.3):
        assert geometry.angle_rad(geometry.counts_for_angle(angle)) == pytest.approx(angle)
    unwrap = CounterUnwrap(65536)
    raw = [65530, 65535, 3, 10, 65533, 2]
    assert [unwrap(v) for v in raw] == [65530, 65535, 65539, 65546, 65533, 65538]
    with pytest.raises(SlungSimError, match='sign'):
        EncoderGeometry(4096.0, 0)


@pytest.mark.parametrize('order', [1, 2])
def test_derivative_weights_exact_on_polynomials(order):
    rng = np.random.default_rng(3)
    offsets = np.sort(rng.uniform(-0.006, 0.006, 9))
    weights = derivative_weights(offsets, order)
    coefficients = rng.normal(size=order + 1)
    values = np.polyval(coefficients[::-1], offsets)
    assert weights @ values == pytest.approx(coefficients[1], rel=1e-9)


def test_uniform_window_is_savitzky_golay():
    from scipy.signal import savgol_coeffs
    dt = 1e-3
    weights = derivative_weights(np.arange(-5, 6) * dt, 2)
    expected = savgol_coeffs(11, 2, deriv=1, delta=dt, use='dot')
    np.testing.assert_allclose(weights, expected, rtol=1e-9, atol=1e-9)


def test_differentiator_gives_every_sample_once_with_stated_delay():
    diff = LocalPolynomialDifferentiator(half_width=5, order=2)
    times = np.arange(30) * 1e-3
    out = []
    for k, t in enumerate(times):
        got = diff.push(t, 3.0 * t * t - t)
        # Sample k - 5 comes out when sample k arrives: the stated delay.
        assert [s.sample_index for s in got] == ([k - 5] if k >= 5 else [])
        out += got
    out += diff.flush()
    assert [s.sample_index for s in out] == list(range(30))
    np.testing.assert_allclose([s.rate for s in out], 6.0 * times - 1.0, atol=1e-9)


def test_clock_fit_recovers_offset_and_drift_despite_delays_and_stale_burst():
    rng = np.random.default_rng(7)
    drift_ppm = 120.0
    device = np.arange(0, 20.0, 1e-3)
    true_host = 5000.0 + (device - 3.0) / (1 + drift_ppm * 1e-6)
    min_delay = 3e-4
    host = true_host + min_delay + rng.exponential(2e-3, device.size)
    # 0.4 s of lines held back and delivered late in one burst.
    stale = (device > 8.0) & (device < 8.4)
    host[stale] = true_host[stale].max() + 0.2
    fit = DeviceClockFit(block_s=0.5, window_s=30.0)
    for d, h in zip(device, host):
        fit.add(d, h)
    assert fit.device_drift_ppm == pytest.approx(drift_ppm, abs=5.0)
    error = np.array([fit.host_time_s(d) for d in device[::500]]) - true_host[::500]
    # The lower envelope: within the minimum delay plus the spread of block minima,
    # never the mean delay (2 ms) that arrival stamps would carry.
    assert np.all(error > -1e-4) and np.all(error < min_delay + 3e-4)


def _lines(samples):
    return [f'{t},{c}' for t, c in zip(samples.device_time_us, samples.counts)]


def test_stream_counts_bad_input_and_keeps_going():
    config = EncoderStreamConfig(counts_per_revolution=4096.0)
    geometry = config.geometry()
    t = np.linspace(0.0, 2.0, 2001)
    samples = device_samples(t, 0.3 * np.sin(5.0 * t), geometry, 1000.0, 1.0, 0.0)
    lines = _lines(samples)
    stream = EncoderStream(config)
    out = []
    host = 100.0
    for k, line in enumerate(lines):
        host = 100.0 + k * 1e-3
        if 1200 <= k < 1300:
            continue                     # a gap
        out += stream.push_line(line, host)
        if k == 100:
            out += stream.push_line('garbage', host)
        if k == 200:
            out += stream.push_line(f'{samples.device_time_us[k] + 500},99999', host)
        if k == 300:
            out += stream.push_line(f'{samples.device_time_us[k] - 10_000},0', host)
    out += stream.flush()
    c = stream.counters
    assert (c.garbage, c.count_jumps, c.time_backwards, c.gaps, c.device_restarts) == \
        (1, 1, 1, 1, 0)
    assert [s.sample_index for s in out] == list(range(len(lines) - 100))
    kept = np.r_[0:1200, 1300:len(lines)]
    angle = np.array([s.swing_angle_rad for s in out])
    assert np.max(np.abs(angle - samples.true_angle_rad[kept])) <= \
        geometry.resolution_rad / 2 + 1e-12


def test_stream_takes_a_restarted_device_as_a_new_segment():
    config = EncoderStreamConfig(restart_after_samples=5)
    stream = EncoderStream(config)
    for k in range(50):
        stream.push_line(f'{1_000_000 + k * 1000},{k}', 10.0 + k * 1e-3)
    out = []
    for k in range(20):      # rebooted: its time starts again at 0
        out += stream.push_line(f'{k * 1000},{k}', 10.1 + k * 1e-3)
    assert stream.counters.device_restarts == 1
    # The five that went back are reported; the run they form starts the new segment,
    # so none of the 20 is lost.
    assert stream.counters.time_backwards == 5
    assert stream.counters.samples == 50 + 20
    assert [s.sample_index for s in out] == list(range(45, 45 + len(out)))


def test_zero_only_at_rest():
    stream = EncoderStream(EncoderStreamConfig(counts_per_revolution=4096.0))
    for k in range(300):
        stream.push_line(f'{k * 1000},{500 + (k % 2)}', k * 1e-3)
    done, message = stream.zero_here(0.2, 0.005)
    assert done, message
    assert stream.geometry.zero_offset_counts == pytest.approx(500.5, abs=0.01)
    for k in range(300, 400):
        stream.push_line(f'{k * 1000},{500 + 3 * (k - 300)}', k * 1e-3)
    done, message = stream.zero_here(0.2, 0.005)
    assert not done and 'not at rest' in message


def test_encoder_log_round_trip_and_units(tmp_path):
    path = tmp_path / 'log.csv'
    write_encoder_log(path, np.array([0, 1000, 2000]), np.array([5, 6, -7]),
                      comments=('a comment',))
    log = read_encoder_log(path)
    assert (log.time_column, log.value_column, log.value_unit) == ('time_us', 'counts',
                                                                   'counts')
    np.testing.assert_allclose(log.time_s, [0.0, 1e-3, 2e-3])
    with pytest.raises(SlungSimError, match='counts_per_revolution'):
        log.angle_rad()
    other = tmp_path / 'deg.csv'
    other.write_text('stamp,angle_deg\n1.0,10\n2.0,bad\n3.0,30\n')
    log = read_encoder_log(other, time_column='stamp', time_unit='s')
    assert log.skipped_rows == 1
    np.testing.assert_allclose(log.angle_rad(), np.radians([10.0, 30.0]))
    with pytest.raises(SlungSimError, match="no time column 'time'"):
        read_encoder_log(other, time_column='time')


def test_encoder_modules_and_tools_do_not_import_rclpy():
    import subprocess
    import sys
    from pathlib import Path

    source = Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim'
    modules = ', '.join(f'slung_sim.encoder.{name}' for name in (
        'lines', 'geometry', 'timebase', 'differentiator', 'stream', 'csv_log',
        'serial_reader', 'emulator'))
    code = (f'import sys; import {modules}, slung_sim.tools.encoder_log_cli, '
            "slung_sim.bag.compare; sys.exit('rclpy' in sys.modules)")
    result = subprocess.run([sys.executable, '-c', code], env={'PYTHONPATH': str(source)},
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def test_yaw_channel_and_wrapped_device_time():
    """A second channel fills the yaw fields; a 32-bit microsecond clock that wraps
    keeps the samples in order."""
    line_format = LineFormat(r'(?P<time_us>\d+);(?P<counts>-?\d+);(?P<yaw_counts>-?\d+)')
    wrap = 2 ** 32
    config = EncoderStreamConfig(counts_per_revolution=4096.0,
                                 yaw_counts_per_revolution=1024.0, yaw_sign=-1,
                                 time_wrap_ticks=wrap)
    stream = EncoderStream(config, line_format=line_format)
    start_us = wrap - 20_000            # wraps 20 ms in
    out = []
    for k in range(60):
        time_us = (start_us + k * 1000) % wrap
        out += stream.push_line(f'{time_us};{3 * k};{-2 * k}', 50.0 + k * 1e-3)
    out += stream.flush()
    assert len(out) == 60 and stream.counters.time_backwards == 0
    device = np.array([s.device_time_s for s in out])
    np.testing.assert_allclose(np.diff(device), 1e-3, atol=1e-9)
    yaw = np.array([s.yaw_angle_rad for s in out])
    np.testing.assert_allclose(yaw, 2.0 * np.arange(60) * 2.0 * math.pi / 1024.0, atol=1e-12)
    rates = np.array([s.yaw_rate_rad_s for s in out])
    np.testing.assert_allclose(rates, 2000.0 * 2.0 * math.pi / 1024.0, rtol=1e-6)
    without = EncoderStream(EncoderStreamConfig())
    states = without.push_line('0,1', 0.0) + without.flush()
    assert math.isnan(states[0].yaw_angle_rad) and math.isnan(states[0].yaw_rate_rad_s)
    with pytest.raises(SlungSimError, match='yaw_counts'):
        EncoderStream(EncoderStreamConfig(yaw_counts_per_revolution=1024.0))
