"""The monitor node: divergence alerts from any angle source, on the swing, yaw or pitch.

It subscribes to ``source_topic`` (default /slung/load_state), of type LoadState or
TrackedAngle (``source_type``; ``auto`` waits for the topic to appear in the graph and
takes its type), and feeds every sample's (stamp, watched angle) to the pure
``monitor.divergence.DivergenceDetector``. ``watched_angle`` (``monitor.watched_angle``)
chooses the angle: ``swing`` (swing_angle_rad) or ``yaw`` (LoadState's yaw_angle_rad,
modulo half a turn), and with it the detector's defaults and the verdict topic; a yaw
monitor is a second instance beside the swing one:
``ros2 run slung_sim monitor --ros-args -r __node:=yaw_monitor -p watched_angle:=yaw``.
``pitch`` (LoadState's pitch_angle_rad, about its running mean over the window: the
trailing angle, in ``mean_angle_rad``) is a third, on /slung/divergence/pitch
(``-r __node:=pitch_monitor -p watched_angle:=pitch``).

Every monitor of a LoadState also watches the conical amplitude
(``monitor.conical.ConicalWatch``): the minor semi-axis of the (swing, pitch - mean)
orbit over the last two swing periods, 0 for a planar swing, with its growth rate and
its own verdict (``conical_state``, judged with this monitor's thresholds) in
DivergenceStatus' contract-version-2 fields; a change of that verdict is logged as the
angle's is.
It publishes

- DivergenceStatus on ``status_topic`` (default /slung/divergence for the swing,
  /slung/divergence/yaw for the yaw; transient local): at each change of state and
  every ``status_period_s`` of source time;
- diagnostic_msgs/DiagnosticArray on /diagnostics: at each change of state and every
  ``diagnostics_period_s`` of source time;

and logs one line at each change of state (a warning for GROWING, an error for
DIVERGED). Times are the messages' stamps, never the node's clock, so it works on
wall time, on sim time (a lockstep simulator's /clock) and on bag time alike; a source
whose time goes back (a simulator reset, a looping bag) clears the window. NaN
samples (vision lost the load) are skipped and counted; a yaw monitor whose source has
sent only NaN yaw for ``no_yaw_notice_s`` (a camera, an encoder: they do not measure
yaw), or one exact yaw repeated (a simulator with yaw locked sends 0), says so in one
line, and its diagnostics warn.

Samples arrive raw (serialized CDR) and only the stamp, frame and angle are read
(``monitor.cdr``): a full Python deserialization per sample cost more than the
detector itself at 1 kHz. They are taken in batches, every ``sample_batch_period_s``
(steady clock), through a reader node no executor spins: one wake-up per batch
instead of one per sample. The subscription is lossless (``qos.STREAM_QOS``). The
monitor also listens to /diagnostics for a simulator's ``loop_health`` and copies it
onto every DivergenceStatus (``loop_health``), so a verdict from a loop that overran
says so; each change of loop health is logged, and an overrun published at once.

The detector's settings (window, thresholds, hysteresis, minimum cycles; see
``DetectorConfig``) are runtime parameters, checked by ``DetectorConfig`` itself; a
rejected change says why.

The margin trend: once a tunnel speed is heard on /tunnel/freestream_speed, every
sample (swing and, from a LoadState, yaw) also goes to ``modal.live.LiveMargin``, tagged
with the speed in force at its stamp; each speed's dwell is identified when the speed
changes (or the simulator's run ends) and the trend of all of them gives the predicted
divergence speed, its band and the margin at the tunnel speed, in DivergenceStatus'
last fields. Below ``margin_warning`` the monitor warns (one line, trigger
TRIGGER_MARGIN, its diagnostics WARN) before the amplitude threshold. Without the
topic nothing of this runs and the monitor is what it was.
"""
from __future__ import annotations

import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus as DiagnosticStatusMsg
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from std_msgs.msg import Header

from slung_interfaces.msg import DivergenceStatus, FreestreamSpeed
from slung_sim.errors import SlungSimError
from slung_sim.loop.throttle import LogThrottle
from slung_sim.modal.live import LiveMargin
from slung_sim.monitor.cdr import AngleSample, angle_sample_from_cdr, index_from_cdr
from slung_sim.monitor.conical import ConicalVerdict, ConicalWatch, RunningMean
from slung_sim.monitor.continuity import IndexContinuity
from slung_sim.monitor.divergence import (
    STATE_DIVERGED,
    STATE_GROWING,
    STATE_NAMES,
    DetectorConfig,
    DivergenceDetector,
    DivergenceVerdict,
)
from slung_sim.monitor.watched_angle import (
    MeasurementNotice,
    MeasurementWatch,
    Stretch,
    WatchedAngle,
)
from slung_sim.nodes.monitor_parameters import (
    _DETECTOR_EXCLUSIVE_MINIMUMS,
    _DETECTOR_MINIMUMS,
    _GRAPH_TYPE_NAMES,
    _KNOWN_SOURCE_TOPICS,
    _LOOP_HEALTH,
    _LOOP_HEALTH_NAMES,
    _RUN_ENDS,
    MONITOR_SPECS,
    SOURCE_TYPES,
)
from slung_sim.ros_common import qos
from slung_sim.ros_common.conversions import diagnostic_status
from slung_sim.ros_common.executors import take_waiting
from slung_sim.ros_common.parameters import (
    dataclass_parameter_specs,
    declare_parameters,
    install_validation,
    parameter_values,
    refuse_undeclared,
    rejection_reason,
)
from slung_sim.ros_common.runner import node_main
from slung_sim.ros_common.tunnel_speed import (
    fill_margin_fields,
    freestream_speed_fields,
    margin_text,
)
from slung_sim.topics import FREESTREAM_SPEED_TOPIC


class MonitorNode(Node):
    """The divergence monitor; see the module docstring."""

    def __init__(self) -> None:
        super().__init__('monitor')
        options = declare_parameters(self, MONITOR_SPECS)
        self._watched = WatchedAngle.from_name(options['watched_angle'])
        # The watched angle's own defaults (a yaw monitor's threshold is the turn toward
        # broadside); a params file or -p overrides each as for the swing.
        self._detector_specs = dataclass_parameter_specs(
            DetectorConfig, self._watched.detector_defaults, minimums=_DETECTOR_MINIMUMS,
            exclusive_minimums=_DETECTOR_EXCLUSIVE_MINIMUMS)
        detector_values = declare_parameters(self, self._detector_specs)
        try:
            config = DetectorConfig.from_parameters(detector_values)
        except SlungSimError as exc:   # the consistency checks, under the usual prefix
            raise SlungSimError(f'{self.get_name()}: rejected parameters: {exc}') from None
        self._detector = DivergenceDetector(config)
        self._conical = ConicalWatch(config)
        self._pitch_mean = (RunningMean(config.window_s, config.min_sample_interval_s,
                                        config.time_jump_s)
                            if self._watched is WatchedAngle.PITCH else None)
        self._status_period_s: float = options['status_period_s']
        self._diagnostics_period_s: float = options['diagnostics_period_s']
        self._margin_warning: float = options['margin_warning']
        self._margin = LiveMargin(options['margin_settle_s'])
        self._margin_warned = False
        install_validation(self, [*self._detector_specs, *MONITOR_SPECS],
                           current=self._current_values, check_consistency=self._check,
                           apply=self._apply)
        self._source_topic = self.resolve_topic_name(options['source_topic'])
        self._source_type: str = options['source_type']
        # Everything is declared: a misspelt name is named before the checks below.
        refuse_undeclared(self)
        self._status_topic = self._checked_status_topic(options['status_topic'])
        self._refuse_a_source_without_the_angle()
        self._measurement = (MeasurementWatch(options['no_yaw_notice_s'])
                             if self._watched is not WatchedAngle.SWING else None)
        #: The standing NOT_MEASURED or HELD notice (None while the angle is judged).
        self._standing: MeasurementNotice | None = None
        if self._watched is not WatchedAngle.SWING and self.get_name() == 'monitor':
            self.get_logger().warning(
                f"watched_angle={self._watched.parameter_name} under the swing monitor's "
                f"node name 'monitor': start it with -r __node:="
                f"{self._watched.parameter_name}_monitor, so that the two do not share "
                f"parameters and services")
        self._frame_id = ''
        self._last_status_s = -math.inf
        self._last_diagnostics_s = -math.inf
        self._last_time_s = -math.inf
        self._sample_count = 0
        self._bad_sample_count = 0
        self._bad_sample_log = LogThrottle(1.0)
        self._continuity = IndexContinuity()
        self._last_sample: AngleSample | None = None
        self._loop_health = DivergenceStatus.LOOP_HEALTH_UNKNOWN
        self._subscription: Subscription | None = None
        # Not under the command line's remappings: ``-r __node:=yaw_monitor`` would name
        # it yaw_monitor too (two nodes of one name), and the source topic it is given
        # is already remapped.
        self._reader = Node(f'{self.get_name()}_sample_reader', context=self.context,
                            start_parameter_services=False, use_global_arguments=False)
        self.create_timer(options['sample_batch_period_s'], self._take_samples,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._status_publisher = self.create_publisher(
            DivergenceStatus, self._status_topic, qos.STATUS_QOS)
        self._diagnostics_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', qos.STATUS_QOS)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                 qos.STATUS_QOS)
        # On the reader node too, taken at the start of each batch of samples: a speed
        # that came before a sample is always heard before it (a player's burst, say).
        self._speed_subscription = self._reader.create_subscription(
            FreestreamSpeed, FREESTREAM_SPEED_TOPIC, self._on_tunnel_speed,
            qos.TUNNEL_SPEED_QOS)
        self._discovery_timer: Timer | None = None
        if self._source_type == 'auto' and self._source_topic in _KNOWN_SOURCE_TOPICS:
            self._subscribe(_KNOWN_SOURCE_TOPICS[self._source_topic])
        elif self._source_type == 'auto':
            self._discovery_timer = self.create_timer(
                0.1, self._discover_source, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(f'waiting for a LoadState or TrackedAngle publisher '
                                   f'on {self._source_topic}')
        else:
            self._subscribe(self._source_type)
        # The latest (initial) verdict, for a late-joining dashboard.
        self._publish(self._detector.verdict, None)

    # -- parameters ------------------------------------------------------------------
    def _checked_status_topic(self, given: str) -> str:
        """The verdict topic: ``status_topic`` or the watched angle's, remapped; never
        another angle's topic, so that swing and yaw verdicts cannot mix."""
        topic = self.resolve_topic_name(given or self._watched.status_topic)
        for other in WatchedAngle:
            if other is not self._watched and topic == other.status_topic:
                raise SlungSimError(
                    f'{self.get_name()}: rejected parameters: status_topic {topic} is the '
                    f'{other.parameter_name} verdicts\' topic, and this monitor watches '
                    f'the {self._watched.parameter_name} (watched_angle); leave '
                    f'status_topic empty for {self._watched.status_topic}')
        return topic

    def _refuse_a_source_without_the_angle(self) -> None:
        """TrackedAngle carries the swing only: a yaw monitor on it has nothing to watch."""
        if self._watched is WatchedAngle.SWING:
            return
        known = (_KNOWN_SOURCE_TOPICS.get(self._source_topic)
                 if self._source_type == 'auto' else self._source_type)
        if known == 'TrackedAngle':
            raise SlungSimError(
                f'{self.get_name()}: rejected parameters: watched_angle='
                f'{self._watched.parameter_name} needs a LoadState source, and '
                f'{self._source_topic} carries TrackedAngle, which has no '
                f'{self._watched.message_field} (the vision tracker measures the swing only)')

    def _current_values(self) -> dict[str, Any]:
        return parameter_values(self, [*(spec.name for spec in self._detector_specs),
                                       *(spec.name for spec in MONITOR_SPECS)])

    def _detector_values(self, values: dict[str, Any]) -> dict[str, Any]:
        return {spec.name: values[spec.name] for spec in self._detector_specs}

    def _check(self, values: dict[str, Any]) -> str | None:
        return rejection_reason(DetectorConfig.from_parameters, self._detector_values(values))

    def _apply(self, values: dict[str, Any]) -> None:
        self._margin_warning = values['margin_warning']
        self._status_period_s = values['status_period_s']
        self._diagnostics_period_s = values['diagnostics_period_s']
        config = DetectorConfig.from_parameters(self._detector_values(values))
        if config != self._detector.config:
            self._detector.reconfigure(config)
            self._conical.reconfigure(config)
            if self._pitch_mean is not None:
                self._pitch_mean.window_s = config.window_s
            self.get_logger().info(f'detector reconfigured: {config}')

    # -- source ----------------------------------------------------------------------
    def _discover_source(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name != self._source_topic:
                continue
            known = [_GRAPH_TYPE_NAMES[t] for t in types if t in _GRAPH_TYPE_NAMES]
            if known and known[0] == 'TrackedAngle' and self._watched is not WatchedAngle.SWING:
                if self._discovery_timer is not None:   # it is what calls this
                    self._discovery_timer.cancel()
                self._standing = MeasurementNotice(Stretch.NOT_MEASURED, None, False,
                                                   math.nan, math.nan, 0)
                self.get_logger().error(
                    f'{self._source_topic} carries TrackedAngle, which has no '
                    f'{self._watched.message_field}: this {self._watched.parameter_name} '
                    f'monitor has nothing to watch (the vision tracker measures the swing '
                    f'only); watch a LoadState source')
                self._publish_diagnostics(self._detector.verdict, None)
                return
            if known:
                if self._discovery_timer is not None:   # it is what calls this
                    self._discovery_timer.cancel()
                self._subscribe(known[0])
                return
            self.get_logger().error(
                f'{self._source_topic} carries {types}, not LoadState or TrackedAngle',
                throttle_duration_sec=10.0)

    def _subscribe(self, source_type: str) -> None:
        self._source_type = source_type
        self._has_source_byte = source_type == 'LoadState'
        self._subscription = self._reader.create_subscription(
            SOURCE_TYPES[source_type], self._source_topic, self._on_sample, qos.STREAM_QOS,
            raw=True)
        self._angle_field = self._watched.message_field
        self.get_logger().info(f'monitoring {source_type} on {self._source_topic}'
                               + ('' if self._watched is WatchedAngle.SWING else
                                  f' ({self._angle_field}, verdicts on {self._status_topic})'))

    def _take_samples(self) -> None:
        for speed, _ in take_waiting(self._speed_subscription, raw=False):
            self._on_tunnel_speed(speed)
        if self._subscription is not None:
            for data, _ in take_waiting(self._subscription):
                self._on_sample(data)

    def destroy_node(self) -> None:
        self._reader.destroy_node()
        super().destroy_node()  # type: ignore[no-untyped-call]  # rclpy's Node.destroy_node is unannotated

    def _on_sample(self, data: bytes) -> None:
        try:
            sample = angle_sample_from_cdr(data, self._has_source_byte, self._angle_field)
        except SlungSimError as exc:
            self._bad_sample_count += 1
            if self._bad_sample_log.due():
                self.get_logger().error(f'{self._source_topic}: unreadable sample ({exc}); '
                                        f'skipped ({self._bad_sample_count} so far)')
            return
        self._follow_index(data)
        time_s = sample.time_s
        if time_s < self._last_time_s - self._detector.config.time_jump_s:
            self.get_logger().info(
                f'source time went back from {self._last_time_s:.6g} s to {time_s:.6g} s '
                f'(a reset or a replay): window cleared')
            self._last_status_s = self._last_diagnostics_s = -math.inf
            self._margin.reset()
        self._last_time_s = time_s
        self._frame_id = sample.frame_id
        self._last_sample = sample
        self._sample_count += 1
        angle_rad = self._watched.reduce(sample.angle_rad)
        if self._pitch_mean is not None:   # the pitch about its trailing angle
            angle_rad -= self._pitch_mean.update(time_s, angle_rad)
        if self._has_source_byte:
            self._watch_conical(data, sample)
        verdict = self._detector.update(time_s, angle_rad)
        if self._margin.active and self._margin.sample(time_s, self._trend_angles(data)):
            self._on_margin_change(verdict, sample)
        if self._measurement is not None:
            notice = self._measurement.update(time_s, angle_rad)
            if notice is not None:
                self._on_measurement_notice(notice, verdict, sample)
        if verdict.changed:
            self._log_change(verdict)
            self._publish(verdict, sample)
            return
        if time_s - self._last_status_s >= self._status_period_s:
            self._publish_status(verdict, sample)
        if time_s - self._last_diagnostics_s >= self._diagnostics_period_s:
            self._publish_diagnostics(verdict, sample)

    def _watch_conical(self, data: bytes, sample: AngleSample) -> None:
        """The conical amplitude from a LoadState's swing and pitch; a change of its
        verdict logged (a warning for GROWING, an error for DIVERGED)."""
        field = self._angle_field
        try:
            swing = (sample.angle_rad if field == 'swing_angle_rad' else
                     angle_sample_from_cdr(data, True, 'swing_angle_rad').angle_rad)
            pitch = (sample.angle_rad if field == 'pitch_angle_rad' else
                     angle_sample_from_cdr(data, True, 'pitch_angle_rad').angle_rad)
        except SlungSimError:   # too short for a pitch: not measured
            swing = pitch = math.nan
        previous = self._conical.verdict.state
        # The swing monitor's detector has the swing's frequency over the same window.
        frequency = (self._detector.verdict.frequency_rad_s
                     if self._watched is WatchedAngle.SWING else math.nan)
        verdict = self._conical.update(sample.time_s, swing, pitch, frequency)
        if verdict.state == previous:
            return
        line = (f'{self._source_topic} conical amplitude: {STATE_NAMES[verdict.state]} at '
                f't={sample.time_s:.6g} s: {verdict.amplitude_rad:.4g} rad (minor semi-axis '
                f'of the swing-pitch orbit), growth {verdict.growth_rate_per_s:.4g} 1/s, '
                f'mean pitch {verdict.mean_pitch_rad:.4g} rad')
        if verdict.state == STATE_DIVERGED:
            self.get_logger().error(line)
        elif verdict.state == STATE_GROWING:
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)
        self._publish(self._detector.verdict, sample)

    def _trend_angles(self, data: bytes) -> dict[str, float]:
        """The swing and (LoadState) yaw of a sample, raw, for the margin trend."""
        angles = {'swing': angle_sample_from_cdr(data, self._has_source_byte).angle_rad}
        if self._has_source_byte:
            angles['yaw'] = angle_sample_from_cdr(data, True, 'yaw_angle_rad').angle_rad
        return angles

    def _on_tunnel_speed(self, message: FreestreamSpeed) -> None:
        stamp_s, speed_m_s = freestream_speed_fields(message)
        if not self._margin.active:
            self.get_logger().info(f'tunnel speed on {FREESTREAM_SPEED_TOPIC}: the '
                                   f'margin trend is kept from here on')
        if self._margin.speed(stamp_s, speed_m_s):
            self._on_margin_change(self._detector.verdict, self._last_sample)

    def _on_margin_change(self, verdict: DivergenceVerdict,
                          sample: AngleSample | None) -> None:
        """A dwell was identified: log the trend, warn below margin_warning, publish."""
        status = self._margin.status()
        self.get_logger().info(f'margin trend: {margin_text(status)}')
        below = status.margin < self._margin_warning   # False for NaN
        if below and not self._margin_warned:
            self.get_logger().warning(
                f'MARGIN WARNING: {margin_text(status)}, below margin_warning='
                f'{self._margin_warning:g} (the amplitude threshold not reached)')
        elif self._margin_warned and not below:
            self.get_logger().info(f'margin back above margin_warning: {margin_text(status)}')
        self._margin_warned = below
        self._publish(verdict, sample)

    def _follow_index(self, data: bytes) -> None:
        """Follow the source's step_index (frame_index): two sources taking turns on
        the topic (another run's orphan, a second simulator) are flagged once, in the
        log and as WARN on /diagnostics; a restart or a replay's loop is not."""
        try:
            index = index_from_cdr(data, self._has_source_byte)
        except SlungSimError:
            return
        continuity = self._continuity
        was_interleaved = continuity.interleaved
        continuity.observe(index)
        if continuity.interleaved and not was_interleaved:
            self.get_logger().warning(
                f'{self._source_topic}: two sources take turns on this topic (the index '
                f'went back to {index} and ahead again): another run or a second '
                'simulator on this domain; the verdicts mix them')

    def _on_diagnostics(self, array: DiagnosticArray) -> None:
        for status in array.status:
            if self._margin.active and status.name.startswith('simulator'):
                values = {pair.key: pair.value for pair in status.values}
                if values.get('run_state') in _RUN_ENDS and \
                        self._margin.end_at(float(values.get('time_s', 'nan'))):
                    self._on_margin_change(self._detector.verdict, self._last_sample)
            for pair in status.values:
                if pair.key != 'loop_health':
                    continue
                health = _LOOP_HEALTH.get(pair.value, DivergenceStatus.LOOP_HEALTH_UNKNOWN)
                if health != self._loop_health:
                    self._loop_health = health
                    line = (f'loop health of the source now {_LOOP_HEALTH_NAMES[health]} '
                            f'({status.name}: {status.message})')
                    if health == DivergenceStatus.LOOP_HEALTH_OVERRUN:
                        self.get_logger().error(line + '; verdicts from here on come from '
                                                       'a loop that overran')
                        # At once; a healthy loop rides on the next status, so that a
                        # healthy run's statuses are those its replay gives.
                        self._publish(self._detector.verdict, self._last_sample)
                    else:
                        self.get_logger().info(line)
                return

    def _on_measurement_notice(self, notice: MeasurementNotice, verdict: DivergenceVerdict,
                               sample: AngleSample) -> None:
        line = notice.describe(self._source_topic, self._angle_field,
                               self._watched.parameter_name)
        if notice.stretch is Stretch.RESUMED:
            self._standing = None
            self.get_logger().info(line)
        else:
            self._standing = notice
            self.get_logger().warning(line)
        self._publish_diagnostics(verdict, sample)

    # -- output ----------------------------------------------------------------------
    def _log_change(self, verdict: DivergenceVerdict) -> None:
        angle = '' if self._watched is WatchedAngle.SWING else f' {self._watched.parameter_name}'
        line = f'{self._source_topic}{angle}: {verdict.describe()}'
        if self._loop_health == DivergenceStatus.LOOP_HEALTH_OVERRUN:
            line += ' [from a loop that overran: not the model\'s physics]'
        if verdict.state == STATE_DIVERGED:
            self.get_logger().error(line)
        elif verdict.state == STATE_GROWING:
            self.get_logger().warning(line)
        else:
            self.get_logger().info(line)

    @staticmethod
    def _header(sample: AngleSample) -> Header:
        header = Header(frame_id=sample.frame_id)
        header.stamp.sec, header.stamp.nanosec = sample.sec, sample.nanosec
        return header

    def _publish(self, verdict: DivergenceVerdict, source: AngleSample | None) -> None:
        self._publish_status(verdict, source)
        self._publish_diagnostics(verdict, source)

    def _publish_status(self, verdict: DivergenceVerdict, source: AngleSample | None,
                        ) -> None:
        config = self._detector.config
        message = DivergenceStatus()
        if source is not None:
            message.header = self._header(source)
            self._last_status_s = self._last_time_s
        message.state = verdict.state
        message.trigger = verdict.trigger
        if self._margin_warned and verdict.trigger == DivergenceStatus.TRIGGER_NONE:
            message.trigger = DivergenceStatus.TRIGGER_MARGIN
        fill_margin_fields(message, self._margin.status(), self._margin_warning)
        message.amplitude_rad = verdict.amplitude_rad
        message.growth_rate_per_s = verdict.growth_rate_per_s
        message.growth_factor_per_cycle = verdict.growth_factor_per_cycle
        message.damping_ratio = verdict.damping_ratio
        message.frequency_rad_s = verdict.frequency_rad_s
        message.time_to_threshold_s = verdict.time_to_threshold_s
        message.amplitude_threshold_rad = config.amplitude_threshold_rad
        message.growth_rate_threshold_per_s = config.growth_rate_threshold_per_s
        message.growth_rate_clear_per_s = config.growth_rate_clear_per_s
        message.min_cycles = float(config.min_cycles)
        message.source_topic = self._source_topic
        message.window_sample_count = verdict.window_sample_count
        message.nan_sample_count = verdict.nan_sample_count
        message.loop_health = self._loop_health
        message.watched_angle = int(self._watched)
        conical: ConicalVerdict = self._conical.verdict
        message.contract_version = DivergenceStatus.CONTRACT_VERSION
        message.conical_state = conical.state
        message.mean_angle_rad = (self._pitch_mean.mean if self._pitch_mean is not None
                                  else math.nan)
        message.conical_amplitude_rad = conical.amplitude_rad
        message.conical_growth_rate_per_s = conical.growth_rate_per_s
        self._status_publisher.publish(message)

    def _publish_diagnostics(self, verdict: DivergenceVerdict,
                             source: AngleSample | None) -> None:
        level = {STATE_GROWING: DiagnosticStatusMsg.WARN,
                 STATE_DIVERGED: DiagnosticStatusMsg.ERROR}.get(verdict.state,
                                                                 DiagnosticStatusMsg.OK)
        summary = verdict.state_name
        if self._margin_warned:
            level = max(level, DiagnosticStatusMsg.WARN)
            summary += f' (margin {self._margin.status().margin:.3f} below margin_warning)'
        if self._continuity.interleaved:
            level = max(level, DiagnosticStatusMsg.WARN)
            summary += f' (two sources take turns on {self._source_topic})'
        if self._standing is not None:
            level = max(level, DiagnosticStatusMsg.WARN)
            summary += (f' (the source does not measure {self._watched.parameter_name})'
                        if self._standing.stretch is Stretch.NOT_MEASURED else
                        f' (the {self._watched.parameter_name} does not move)')
        values = {
            'state': verdict.state_name, 'trigger': verdict.trigger_name,
            'time_s': verdict.time_s, 'amplitude_rad': verdict.amplitude_rad,
            'frequency_rad_s': verdict.frequency_rad_s,
            'growth_rate_per_s': verdict.growth_rate_per_s,
            'growth_factor_per_cycle': verdict.growth_factor_per_cycle,
            'damping_ratio': verdict.damping_ratio,
            'time_to_threshold_s': verdict.time_to_threshold_s,
            'cycles_in_window': verdict.cycles_in_window,
            'window_sample_count': verdict.window_sample_count,
            'samples': self._sample_count, 'nan_samples': verdict.nan_sample_count,
            'source_topic': self._source_topic, 'source_type': self._source_type,
            'watched_angle': self._watched.parameter_name,
            'source_loop_health': _LOOP_HEALTH_NAMES[self._loop_health],
            'unreadable_samples': self._bad_sample_count,
            'source_index_reversals': self._continuity.reversals,
            'source_interleavings': self._continuity.interleavings,
            'speeds_identified': len(self._margin.tracker.points),
            'margin_failures': len(self._margin.tracker.failures),
            'late_tunnel_speeds': self._margin.late_speeds,
            'conical_state': STATE_NAMES[self._conical.verdict.state],
            'conical_amplitude_rad': self._conical.verdict.amplitude_rad,
            'conical_growth_rate_per_s': self._conical.verdict.growth_rate_per_s}
        if self._pitch_mean is not None:
            values['mean_angle_rad'] = self._pitch_mean.mean
        if self._conical.verdict.state in (STATE_GROWING, STATE_DIVERGED):
            level = max(level, DiagnosticStatusMsg.WARN if self._conical.verdict.state
                        == STATE_GROWING else DiagnosticStatusMsg.ERROR)
            summary += f' (conical amplitude {STATE_NAMES[self._conical.verdict.state]})'
        if self._measurement is not None:
            values['angle_measured'] = {None: 'yes', Stretch.NOT_MEASURED: 'no',
                                        Stretch.HELD: 'held'}[
                self._standing.stretch if self._standing is not None else None]
        array = DiagnosticArray()
        if source is not None:
            array.header.stamp = self._header(source).stamp
            self._last_diagnostics_s = self._last_time_s
        # The yaw monitor's status has its own name, so a dashboard keeps both.
        what = ('divergence' if self._watched is WatchedAngle.SWING
                else f'{self._watched.parameter_name} divergence')
        array.status = [diagnostic_status(f'{self.get_name()}: {what}', level, summary,
                                          values, hardware_id=self._frame_id)]
        self._diagnostics_publisher.publish(array)


main = node_main(MonitorNode)
