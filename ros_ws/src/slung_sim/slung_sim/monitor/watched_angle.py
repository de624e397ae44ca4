"""Which angle a monitor watches: the swing (roll) angle, the yaw of the box or the pitch.

One :class:`DivergenceDetector` judges one angle. :class:`WatchedAngle` names it
(DivergenceStatus' WATCHED_* values) and carries what differs between the two: the
LoadState field read, the verdict topic, the detector's default thresholds and how a
sample is reduced before the detector sees it (the yaw modulo half a turn: the box
looks the same turned by 180 deg; the pitch about its running mean, the trailing
angle: ``monitor.conical.RunningMean``, kept by the monitor). :class:`MeasurementWatch`
tells once that a source has measured none of the watched angle for a while (a camera
or an encoder sends NaN yaw), or that the angle does not move at all (a simulator with
yaw locked sends 0), rather than leaving a silent INSUFFICIENT_DATA. Nothing here imports rclpy.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from slung_sim import topics
from slung_sim.errors import SlungSimError
from slung_sim.monitor.divergence import DetectorConfig, DivergenceTrace, detect_over_trace

#: Past this yaw the long side of the box faces the stream more than its narrow side
#: does: the turn from narrow side windward toward broadside (90 deg) has happened [rad].
YAW_TURN_THRESHOLD_RAD: float = math.pi / 4.0

#: The yaw monitor's detector defaults. The amplitude threshold is the turn toward
#: broadside; the window is longer because the paper's yaw oscillation runs at about
#: half the roll frequency (about 1.85 rad/s in the 42-inch tunnel: 40 s hold about 12
#: cycles, so ``min_cycles`` 5 is reached as for the swing in 20 s), and 100 samples/s
#: are plenty for it. The growth thresholds are the swing's.
YAW_DETECTOR_DEFAULTS: DetectorConfig = DetectorConfig(
    window_s=40.0, min_sample_interval_s=0.01,
    amplitude_threshold_rad=YAW_TURN_THRESHOLD_RAD)

#: The pitch monitor's detector defaults: the swing's window and growth thresholds; the
#: amplitude threshold (about the trailing angle) is a quarter of the swing's, 10 deg:
#: the pitch the paper saw grows out of a swing's drag difference and is smaller.
PITCH_DETECTOR_DEFAULTS: DetectorConfig = DetectorConfig(
    amplitude_threshold_rad=math.radians(10.0), min_amplitude_rad=0.01)


class WatchedAngle(enum.IntEnum):
    """The angle a monitor judges; the values are DivergenceStatus' WATCHED_* constants."""

    SWING = 0
    YAW = 1
    PITCH = 2

    @classmethod
    def from_name(cls, name: str) -> WatchedAngle:
        """``'swing'``, ``'yaw'`` or ``'pitch'`` (the ``watched_angle`` parameter's values).

        Raises
        ------
        SlungSimError
            For any other name, naming the choices.
        """
        for angle in cls:
            if angle.parameter_name == name:
                return angle
        raise SlungSimError(f'watched_angle={name!r} must be one of '
                            f'{", ".join(WATCHED_ANGLE_NAMES)}')

    @property
    def parameter_name(self) -> str:
        """``swing`` or ``yaw``."""
        return self.name.lower()

    @property
    def message_field(self) -> str:
        """The LoadState field holding this angle."""
        return {WatchedAngle.SWING: 'swing_angle_rad',
                WatchedAngle.YAW: 'yaw_angle_rad',
                WatchedAngle.PITCH: 'pitch_angle_rad'}[self]

    @property
    def status_topic(self) -> str:
        """The default topic of this angle's verdicts (``/slung/divergence[/yaw|/pitch]``)."""
        return {WatchedAngle.SWING: topics.DIVERGENCE_TOPIC,
                WatchedAngle.YAW: topics.YAW_DIVERGENCE_TOPIC,
                WatchedAngle.PITCH: topics.PITCH_DIVERGENCE_TOPIC}[self]

    @property
    def detector_defaults(self) -> DetectorConfig:
        """The detector's default thresholds and window for this angle."""
        return {WatchedAngle.SWING: DetectorConfig(), WatchedAngle.YAW: YAW_DETECTOR_DEFAULTS,
                WatchedAngle.PITCH: PITCH_DETECTOR_DEFAULTS}[self]

    def reduce(self, angle_rad: float) -> float:
        """The sample the detector sees: the swing as it is; the yaw modulo half a turn,
        in [-pi/2, pi/2) (:func:`yaw_from_stream_rad`); the pitch as it is (its running
        mean is taken off by the caller, which keeps it). NaN stays NaN."""
        return yaw_from_stream_rad(angle_rad) if self is WatchedAngle.YAW else angle_rad


#: The ``watched_angle`` parameter's values, in WATCHED_* order.
WATCHED_ANGLE_NAMES: tuple[str, ...] = tuple(angle.parameter_name for angle in WatchedAngle)


def yaw_from_stream_rad(yaw_rad: float) -> float:
    """The yaw of the box from the nearest narrow-side-windward orientation [rad].

    ``psi = 0`` is the box's length along the stream; the box has the same shape turned
    by pi, so ``psi`` and ``psi + pi`` are the same orientation, and what divergence means
    (a turn toward broadside, ``|psi| -> pi/2``, or a yaw oscillation growing) is read from
    ``psi`` modulo pi, in [-pi/2, pi/2). A source reporting yaw in [0, 2 pi) (an encoder
    convention), or a box that has spun round, is judged like one in that range; a value
    already in it is returned unchanged (bit for bit). NaN (not measured) stays NaN.
    """
    if -0.5 * math.pi <= yaw_rad < 0.5 * math.pi or not math.isfinite(yaw_rad):
        return yaw_rad
    reduced = (yaw_rad + 0.5 * math.pi) % math.pi - 0.5 * math.pi
    # The modulo can round up to pi itself; that is the orientation -pi/2.
    return reduced if reduced < 0.5 * math.pi else -0.5 * math.pi


def detect_angle_over_trace(time_s: npt.ArrayLike, angle_rad: npt.ArrayLike,
                            watched: WatchedAngle,
                            config: DetectorConfig | None = None) -> DivergenceTrace:
    """:func:`detect_over_trace` as a monitor watching ``watched`` runs it.

    Each sample is reduced (:meth:`WatchedAngle.reduce`) and the default configuration
    is that angle's (:attr:`WatchedAngle.detector_defaults`).

    Parameters
    ----------
    time_s, angle_rad : array_like, shape (n,)
        Sample times [s] and the watched angle (LoadState's swing_angle_rad,
        yaw_angle_rad or pitch_angle_rad: the pitch is judged about its running mean)
        [rad]; NaN samples are skipped and counted.
    watched : WatchedAngle
    config : DetectorConfig, optional
    """
    angles = np.asarray(angle_rad, dtype=float)
    reduced = np.fromiter((watched.reduce(a) for a in angles.ravel().tolist()), dtype=float,
                          count=angles.size).reshape(angles.shape)
    config = config if config is not None else watched.detector_defaults
    if watched is WatchedAngle.PITCH:   # about its running mean, as the monitor judges it
        from slung_sim.monitor.conical import RunningMean
        mean = RunningMean(config.window_s, config.min_sample_interval_s, config.time_jump_s)
        times = np.asarray(time_s, dtype=float).ravel().tolist()
        reduced = np.array([a - mean.update(t, a) for t, a in zip(times, reduced.tolist())])
    return detect_over_trace(time_s, reduced, config)


class Stretch(enum.Enum):
    """What a stretch of samples says about the watched angle (:class:`MeasurementWatch`)."""

    #: Only NaN: the source does not measure the angle (a camera, an encoder: no yaw).
    NOT_MEASURED = 'not measured'
    #: One exact value, repeated: the angle does not move (a simulator with yaw locked
    #: publishes 0; a free yaw resting exactly at its equilibrium too).
    HELD = 'held'
    #: Measured and moving again after one of those.
    RESUMED = 'resumed'


@dataclass(frozen=True)
class MeasurementNotice:
    """What :class:`MeasurementWatch` has to say, once per stretch.

    Attributes
    ----------
    stretch : Stretch
        NOT_MEASURED or HELD when such a stretch reached the notice time; RESUMED at the
        first sample after it (``ended`` says which it was).
    ended : Stretch or None
        For RESUMED, the stretch that ended; else None.
    ever_measured : bool
        Whether the source measured the angle (a finite sample) before this stretch.
    since_s : float
        Time of the first sample of the stretch [s].
    time_s : float
        Time of the sample that gave the notice [s].
    samples : int
        Samples in the stretch so far [-].
    held_value : float
        The repeated value of a HELD stretch [rad]; NaN otherwise.
    """

    stretch: Stretch
    ended: Stretch | None
    ever_measured: bool
    since_s: float
    time_s: float
    samples: int
    held_value: float = math.nan

    def describe(self, source_topic: str, field: str, angle: str) -> str:
        """One line for a log (``angle`` is the watched angle's name, ``yaw``)."""
        span = f'{self.samples} samples over {self.time_s - self.since_s:.3g} s'
        if self.stretch is Stretch.RESUMED:
            again = 'measured' if self.ended is Stretch.NOT_MEASURED else 'moving'
            return (f'{source_topic}: {field} {again} again at t={self.time_s:.6g} s, after '
                    f'{self.samples} samples since t={self.since_s:.6g} s')
        if self.stretch is Stretch.HELD:
            return (f'{source_topic}: every {field} is exactly {self.held_value!r} ({span}): '
                    f'the {angle} does not move (locked, as a simulator with yaw_mode locked '
                    f'publishes it, or resting exactly at its equilibrium); the {angle} '
                    f'verdict stays INSUFFICIENT_DATA while it does not')
        if not self.ever_measured:
            return (f'{source_topic}: every {field} is NaN ({span}): this source does not '
                    f'measure {angle} (a camera or an encoder measures the swing only); the '
                    f'{angle} verdict stays INSUFFICIENT_DATA until one that does is watched')
        return (f'{source_topic}: {field} not measured since t={self.since_s:.6g} s ({span}'
                f' NaN): the {angle} verdict holds what the window had until it is again')


class MeasurementWatch:
    """Notices, once, a stretch of samples that give the detector nothing to judge.

    ``update(t_s, angle_rad)`` takes every sample. A stretch of NaN samples
    (NOT_MEASURED), or of one exact value repeated (HELD), spanning at least
    ``notice_after_s`` of source time gives one notice; the first sample that ends it
    gives one more (RESUMED). A shorter stretch (vision losing the load for a few
    frames) says nothing. A source whose time goes back starts a new stretch.

    Parameters
    ----------
    notice_after_s : float
        Source time of the stretch before the notice [s] (> 0).
    """

    def __init__(self, notice_after_s: float) -> None:
        if not (math.isfinite(notice_after_s) and notice_after_s > 0.0):
            raise SlungSimError(f'notice_after_s={notice_after_s!r} must be a finite time > 0')
        self.notice_after_s = float(notice_after_s)
        self.ever_measured = False
        self.noticed: Stretch | None = None
        self._stretch: Stretch | None = None
        self._value = math.nan
        self._since_s = math.nan
        self._samples = 0
        self._measured_before = False

    def update(self, t_s: float, angle_rad: float) -> MeasurementNotice | None:
        """Take one sample; return a notice when there is one to give, else None."""
        stretch = Stretch.HELD if math.isfinite(angle_rad) else Stretch.NOT_MEASURED
        continues = (stretch is self._stretch and t_s >= self._since_s
                     and (stretch is Stretch.NOT_MEASURED or angle_rad == self._value))
        notice = None
        if continues:
            self._samples += 1
        else:
            if self.noticed is not None:
                notice = MeasurementNotice(Stretch.RESUMED, self.noticed,
                                           self._measured_before, self._since_s, t_s,
                                           self._samples)
            self.noticed = None
            self._stretch, self._value = stretch, angle_rad
            self._since_s, self._samples = t_s, 1
            self._measured_before = self.ever_measured
        if stretch is Stretch.HELD:
            self.ever_measured = True
        if notice is None and self.noticed is None \
                and t_s - self._since_s >= self.notice_after_s:
            self.noticed = stretch
            notice = MeasurementNotice(stretch, None, self._measured_before, self._since_s,
                                       t_s, self._samples, self._value)
        return notice
