"""The encoder node: a gimbal encoder (serial device or CSV log) as an angle source.

It publishes ``LoadState`` with ``SOURCE_ENCODER`` on ``topic`` (default
``/encoder/load_state``; remap or set it to ``/slung/load_state`` to put the real load
in the graph in place of the simulator). All the logic (parsing, geometry, the
device-clock fit, the rate fit and its delay, input checks) is
``slung_sim.encoder.stream``; this node holds the parameters, reads the input on a
thread (the serial port, or the log at its pace), publishes from the executor, offers
``~/zero`` (std_srvs/Trigger: the current angle becomes zero, if the load is at rest)
and reports its counters on ``/diagnostics``.

- ``input:=serial``: ``port``, ``baud_rate``, ``line_format``; a port that cannot be
  opened at start is one error line and exit status 2; one lost later is reopened
  every ``reconnect_period_s``.
- ``input:=csv``: ``csv_path`` with ``csv_time_column`` / ``csv_value_column`` and
  their units; played at ``rate`` times its own timing, or ``as_fast_as_possible``;
  the node exits when it ends (``exit_when_done``).

See docs/nodes.md (encoder) for the parameters, the stamps and the stated delay.
"""
from __future__ import annotations

import math
import threading
import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from slung_interfaces.msg import LoadState
from slung_sim.encoder.csv_log import read_encoder_log
from slung_sim.encoder.lines import DEFAULT_LINE_FORMAT, LineFormat, RawSample
from slung_sim.encoder.serial_reader import SerialLineReader, open_port
from slung_sim.encoder.stream import (
    EncoderState,
    EncoderStream,
    EncoderStreamConfig,
    FixedOffsetClock,
)
from slung_sim.errors import SlungSimError
from slung_sim.physics.presets import ExperimentConfig
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import (
    diagnostic_status,
    load_state_message,
    stamp_from_seconds,
)
from slung_sim.ros_common.executors import CrossThreadCall
from slung_sim.ros_common.parameters import (
    ParameterSpec,
    dataclass_parameter_specs,
    declare_parameters,
    install_validation,
    refuse_undeclared,
)
from slung_sim.ros_common.runner import (
    node_main,
    request_stop,
    side_publisher,
    stop_requested,
)

#: Default topic of the encoder's states.
ENCODER_TOPIC: str = '/encoder/load_state'

ENCODER_SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec('input', 'serial', read_only=True, choices=('serial', 'csv'),
                  description='serial: a device on port; csv: an encoder log at csv_path.'),
    ParameterSpec('topic', ENCODER_TOPIC, read_only=True,
                  description='LoadState topic (/slung/load_state puts the encoder in '
                              'the graph in place of the simulator).'),
    ParameterSpec('frame_id', 'tunnel', read_only=True, description='LoadState frame.'),
    ParameterSpec('centre_distance_m', ExperimentConfig().centre_distance_m,
                  read_only=True, minimum=0.0, maximum=100.0,
                  description='Pivot to load centre, for the centre position and '
                              'velocity fields [m].'),
    ParameterSpec('port', '/dev/ttyUSB0', read_only=True,
                  description='serial: the device path (a symlink works).'),
    ParameterSpec('baud_rate', 921600, read_only=True, minimum=50, maximum=12_000_000,
                  description='serial: line speed [bit/s]; 1 kHz of "<time_us>,<counts>" '
                              'lines (~18 bytes) needs over 180000.'),
    ParameterSpec('line_format', DEFAULT_LINE_FORMAT, read_only=True,
                  description='serial: "time_us,counts", or a regular expression with '
                              'named groups counts, one of time_us/time_ms/time_s, and '
                              'optionally yaw_counts.'),
    ParameterSpec('reconnect_period_s', 0.5, read_only=True, minimum=0.01, maximum=60.0,
                  description='serial: wait between attempts to reopen a lost port [s].'),
    ParameterSpec('idle_flush_s', 0.5, read_only=True, minimum=0.01, maximum=60.0,
                  description='serial: a device silent this long has its last samples '
                              'given out with cut rate windows (longer than a host stall, '
                              'which would otherwise cut windows mid-stream) [s].'),
    ParameterSpec('csv_path', '', read_only=True, description='csv: the encoder log.'),
    ParameterSpec('csv_time_column', 'auto', read_only=True,
                  description='csv: time column, or auto (time_s, time_us, time_ms, '
                              'time_ns, time).'),
    ParameterSpec('csv_time_unit', 'auto', read_only=True,
                  choices=('auto', 's', 'ms', 'us', 'ns'),
                  description='csv: unit of the time column; auto = from its name.'),
    ParameterSpec('csv_value_column', 'auto', read_only=True,
                  description='csv: angle or counts column, or auto (swing_angle_rad, '
                              'angle_rad, angle_deg, swing_angle_deg, counts).'),
    ParameterSpec('csv_value_unit', 'auto', read_only=True,
                  choices=('auto', 'rad', 'deg', 'counts'),
                  description='csv: unit of the value column; auto = from its name.'),
    ParameterSpec('csv_stamps', 'start', read_only=True, choices=('start', 'log'),
                  description='csv: start = stamps count from the moment playback '
                              'starts; log = the log\'s own times as they are.'),
    ParameterSpec('rate', 1.0, read_only=True, minimum=1e-3, maximum=1e3,
                  description='csv: speed factor on the log\'s timing; 2 = twice as '
                              'fast [-].'),
    ParameterSpec('as_fast_as_possible', False, read_only=True,
                  description='csv: publish back to back, ignoring the timing.'),
    ParameterSpec('wait_for_subscribers', 0, read_only=True, minimum=0, maximum=100,
                  description='csv: start playing once this many subscribers listen.'),
    ParameterSpec('exit_when_done', True, read_only=True,
                  description='csv: stop the node when the log has been played.'),
    ParameterSpec('zero_window_s', 0.5, read_only=True, minimum=0.001, maximum=1.0,
                  description='~/zero: the zero is the mean of this much of the latest '
                              'samples [s].'),
    ParameterSpec('zero_rest_tolerance_rad', 0.005, read_only=True, minimum=0.0,
                  maximum=1.0,
                  description='~/zero refuses when the angle spanned more than this '
                              'over zero_window_s (not at rest) [rad].'),
    ParameterSpec('status_period_s', 1.0, minimum=0.01, maximum=3600.0, read_only=True,
                  description='Period of the /diagnostics status, on the steady clock [s].'),
)

#: The chain's settings, declared from EncoderStreamConfig's own documented fields;
#: only the zero may change while running (``~/zero`` sets it).
STREAM_SPECS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(spec.name, spec.default, spec.description,
                  read_only=spec.name != 'zero_offset_counts', minimum=spec.minimum,
                  exclusive_minimum=spec.exclusive_minimum,
                  maximum=1 if spec.name in ('sign', 'yaw_sign') else None)
    for spec in dataclass_parameter_specs(
        EncoderStreamConfig, EncoderStreamConfig(), read_only=True,
        minimums={'counts_per_revolution': 0.0, 'sign': -1, 'yaw_sign': -1,
                  'counts_wrap': 0, 'yaw_counts_per_revolution': 0.0,
                  'time_wrap_ticks': 0, 'max_step_rad': 0.0, 'max_gap_s': 0.0,
                  'restart_after_samples': 1, 'rate_window_samples': 3,
                  'rate_polynomial_order': 1, 'clock_block_s': 0.0,
                  'clock_window_s': 0.0, 'transport_latency_s': 0.0},
        # What EncoderStreamConfig requires to be > 0 (not >= 0).
        exclusive_minimums=('counts_per_revolution', 'max_gap_s', 'clock_block_s')))


class EncoderNode(Node):
    """encoder; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('encoder')
        # In one call, so that every bad value is named in one refusal.
        values = declare_parameters(self, (*ENCODER_SPECS, *STREAM_SPECS))
        self._options = {spec.name: values[spec.name] for spec in ENCODER_SPECS}
        stream_values = {spec.name: values[spec.name] for spec in STREAM_SPECS}
        # Before the port or the log is opened with a misspelt name's default.
        refuse_undeclared(self)
        try:
            config = EncoderStreamConfig(**stream_values)
        except SlungSimError as exc:   # the consistency checks, under the usual prefix
            raise SlungSimError(f'{self.get_name()}: rejected parameters: {exc}') from None
        self._input = self._options['input']
        self._lock = threading.Lock()
        self._queue: deque[EncoderState | None] = deque()
        self._reader: SerialLineReader | None = None
        self._player: threading.Thread | None = None
        self._stop_input = threading.Event()
        self._events: deque[tuple[str, str]] = deque()
        self._connected = False
        self._log_rows = 0
        self._period_estimate_s = math.nan
        self._last_device_time_s = math.nan
        self._last_line_monotonic = time.monotonic()
        if self._input == 'serial':
            line_format = LineFormat(self._options['line_format'])
            self._stream = EncoderStream(config, line_format=line_format)
            first = open_port(self._options['port'], self._options['baud_rate'])
            self._connected = True
        else:
            if not self._options['csv_path']:
                raise SlungSimError('encoder: input=csv needs csv_path (the encoder log)')
            self._log = read_encoder_log(
                self._options['csv_path'], self._options['csv_time_column'],
                self._options['csv_time_unit'], self._options['csv_value_column'],
                self._options['csv_value_unit'])
            self._stream = EncoderStream(config, clock=FixedOffsetClock(0.0))
        install_validation(
            self, STREAM_SPECS,
            current=lambda: {'zero_offset_counts': self._stream.geometry.zero_offset_counts},
            check_consistency=lambda values: None,
            apply=self._apply_zero)
        self._publisher = self.create_publisher(LoadState, self._options['topic'],
                                                qos.STATE_QOS)
        self._diagnostics = side_publisher(self, DiagnosticArray, '/diagnostics',
                                           qos.STATUS_QOS)
        self._wake = CrossThreadCall(self, self._publish_queued)
        self.create_service(Trigger, '~/zero', self._on_zero)
        if self._input == 'serial':
            # A device that stops sending: its last samples still get their (cut) rate
            # windows once it has been silent for idle_flush_s.
            self.create_timer(self._options['idle_flush_s'] / 2.0, self._flush_if_idle,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(self._options['status_period_s'], self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self._input == 'serial':
            self._reader = SerialLineReader(
                self._options['port'], self._options['baud_rate'], self._on_line,
                self._on_event, self._options['reconnect_period_s'], first=first)
            self._reader.start()
            source = f'{self._options["port"]} at {self._options["baud_rate"]} baud'
        else:
            self._player = threading.Thread(target=self._play_log, name='encoder-csv',
                                            daemon=True)
            self._player.start()
            source = (f'{self._log.path} ({self._log.time_s.size} rows, '
                      f'{self._log.time_column}/{self._log.value_column})')
        self.get_logger().info(
            f'encoder ready: {source} -> {self._options["topic"]}; '
            f'{config.counts_per_revolution:g} counts/rev, rate window '
            f'{config.rate_window_samples} samples (delay {config.rate_delay_samples} '
            'samples)')

    # -- input threads -------------------------------------------------------------
    def _on_line(self, text: str, arrival_s: float) -> None:
        self._last_line_monotonic = time.monotonic()
        with self._lock:
            states = self._stream.push_line(text, arrival_s)
        if states:
            self._queue.extend(states)
            self._wake.request()

    def _on_event(self, kind: str, text: str) -> None:
        self._connected = kind == 'connected'
        self._events.append((kind, text))
        self._wake.request()

    def _play_log(self) -> None:
        log = self._log
        options = self._options
        count = options['wait_for_subscribers']
        while count and self._publisher.get_subscription_count() < count:
            if self._stop_input.wait(0.05):
                return
        geometry = self._stream.config.geometry()
        if log.value_unit == 'counts':
            counts = log.value
        else:
            counts = np.array([geometry.counts_for_angle(a) for a in log.angle_rad()])
        start_wall = time.time()
        start_monotonic = time.monotonic()
        first = float(log.time_s[0])
        self._stream.clock = FixedOffsetClock(
            start_wall - first if options['csv_stamps'] == 'start' else 0.0)
        fast = options['as_fast_as_possible']
        rate = options['rate']
        for time_s, value in zip(log.time_s, counts):
            if self._stop_input.is_set() or stop_requested():
                return
            if not fast:
                due = start_monotonic + (time_s - first) / rate
                delay = due - time.monotonic()
                if delay > 0.0 and self._stop_input.wait(delay):
                    return
            sample = RawSample(float(time_s), None, value, None)
            with self._lock:
                states = self._stream.push_sample(sample, float(time_s))
            if states:
                self._queue.extend(states)
                self._wake.request()
        with self._lock:
            self._queue.extend(self._stream.flush())
        self._queue.append(None)   # the end of the log
        self._wake.request()

    # -- executor side --------------------------------------------------------------
    def _publish_queued(self) -> None:
        while self._events:
            kind, text = self._events.popleft()
            if kind == 'disconnected':
                self.get_logger().error(f'encoder lost: {text}; reopening every '
                                        f'{self._options["reconnect_period_s"]} s')
            else:
                self.get_logger().info(f'encoder back: {text}')
        centre = self._options['centre_distance_m']
        frame_id = self._options['frame_id']
        while self._queue:
            state = self._queue.popleft()
            if state is None:
                self.get_logger().info(f'{self._log.path}: played '
                                       f'{self._stream.counters.published} states')
                if self._options['exit_when_done']:
                    request_stop()
                continue
            if math.isfinite(self._last_device_time_s):
                step = state.device_time_s - self._last_device_time_s
                if step > 0.0:
                    self._period_estimate_s = step if not math.isfinite(
                        self._period_estimate_s) else (0.99 * self._period_estimate_s
                                                       + 0.01 * step)
            self._last_device_time_s = state.device_time_s
            self._publisher.publish(load_state_message(
                state.sample_index, state.stamp_s, state.swing_angle_rad, state.swing_rate_rad_s,
                centre, source=LoadState.SOURCE_ENCODER, frame_id=frame_id,
                yaw_angle_rad=state.yaw_angle_rad, yaw_rate_rad_s=state.yaw_rate_rad_s,
                stamp=stamp_from_seconds(max(state.stamp_s, 0.0))))
        counters = self._stream.counters
        if counters.problems:
            self.get_logger().warning(
                f'bad input so far: {counters.garbage} garbage line(s), '
                f'{counters.time_backwards} backward time(s), {counters.count_jumps} count '
                f'jump(s); last: {counters.last_problem}', throttle_duration_sec=5.0)

    def _flush_if_idle(self) -> None:
        if time.monotonic() - self._last_line_monotonic < self._options['idle_flush_s']:
            return
        with self._lock:
            states = self._stream.flush()
        if states:
            self._queue.extend(states)
            self._publish_queued()

    def _on_zero(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        with self._lock:
            done, message = self._stream.zero_here(
                self._options['zero_window_s'], self._options['zero_rest_tolerance_rad'])
            zero = self._stream.geometry.zero_offset_counts
        if done:
            self.set_parameters([Parameter('zero_offset_counts', value=float(zero))])
            self.get_logger().info(f'~/zero: {message}')
        else:
            self.get_logger().warning(f'~/zero refused: {message}')
        response.success = done
        response.message = message
        return response

    def _apply_zero(self, values: dict[str, Any]) -> None:
        with self._lock:
            self._stream.set_zero_offset_counts(values['zero_offset_counts'])

    def _publish_diagnostics(self) -> None:
        counters = self._stream.counters
        config = self._stream.config
        period = self._period_estimate_s
        values: dict[str, Any] = {
            'input': self._input, **counters.as_dict(),
            'sample_rate_hz': 1.0 / period if math.isfinite(period) else math.nan,
            'rate_delay_samples': config.rate_delay_samples,
            'rate_delay_s': config.rate_delay_samples * period,
            'resolution_deg': math.degrees(self._stream.geometry.resolution_rad),
            'zero_offset_counts': self._stream.geometry.zero_offset_counts,
            'device_drift_ppm': getattr(self._stream.clock, 'device_drift_ppm', 0.0)}
        if self._reader is not None:
            values.update({'port': self._options['port'], 'connected': self._connected,
                           'disconnects': self._reader.disconnects,
                           'reconnects': self._reader.reconnects})
            level = DiagnosticStatus.ERROR if not self._connected else (
                DiagnosticStatus.WARN if counters.problems or self._reader.disconnects
                else DiagnosticStatus.OK)
            message = ('disconnected' if not self._connected else
                       f'{counters.problems} bad sample(s)' if counters.problems else 'ok')
        else:
            values.update({'csv_path': self._log.path,
                           'skipped_rows': self._log.skipped_rows})
            level = DiagnosticStatus.WARN if counters.problems or self._log.skipped_rows \
                else DiagnosticStatus.OK
            message = (f'{counters.problems + self._log.skipped_rows} bad row(s)'
                       if level != DiagnosticStatus.OK else 'ok')
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [diagnostic_status(f'{self.get_name()}: input', level, message,
                                          values)]
        self._diagnostics.publish(array)

    def destroy_node(self) -> None:
        """End the input thread first: it hands work over to the executor."""
        self._wake.close()
        self._stop_input.set()
        if self._reader is not None:
            self._reader.stop()
        if self._player is not None and self._player.is_alive():
            self._player.join(timeout=2.0)
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated


main = node_main(EncoderNode)
