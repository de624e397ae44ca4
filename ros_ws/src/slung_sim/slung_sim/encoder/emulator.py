"""What an encoder device would send for a known motion: for tests and demonstrations.

The device samples at a uniform rate on its own clock, which reads
``device = clock_offset_s + (1 + drift_ppm 1e-6) true`` at the true time ``true``, and
reports the counter rounded to whole counts. :func:`device_samples` gives, for a
motion ``angle(true)``, each sample's true time, device time and counts; the node's
stamps, angles and rates are checked against those truths, and
``slung-encoder-log`` writes them as a log.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from slung_sim.encoder.geometry import EncoderGeometry
from slung_sim.errors import SlungSimError


class DeviceSamples(NamedTuple):
    """Samples of an emulated device, shape (N,) each.

    Attributes
    ----------
    true_time_s : numpy.ndarray
        The instant each sample was taken, on the truth's clock [s].
    device_time_us : numpy.ndarray
        The device's time stamp, whole microseconds (int64) [us].
    counts : numpy.ndarray
        The counter, whole counts (int64) [counts].
    true_angle_rad : numpy.ndarray
        The angle at ``true_time_s`` [rad].
    """

    true_time_s: np.ndarray
    device_time_us: np.ndarray
    counts: np.ndarray
    true_angle_rad: np.ndarray


def device_samples(time_s: np.ndarray, angle_rad: np.ndarray, geometry: EncoderGeometry,
                   sample_rate_hz: float = 1000.0, clock_offset_s: float = 0.0,
                   drift_ppm: float = 0.0) -> DeviceSamples:
    """Sample the motion ``angle_rad(time_s)`` (linear interpolation) as a device would.

    Parameters
    ----------
    time_s, angle_rad : numpy.ndarray
        The motion, shape (M,), times increasing [s], [rad].
    geometry : EncoderGeometry
        Counts per revolution, sign and zero of the emulated encoder.
    sample_rate_hz : float
        Samples per device second [1/s].
    clock_offset_s : float
        Device time at true time 0 [s] (>= 0 keeps device times non-negative).
    drift_ppm : float
        The device clock's rate error [ppm]: positive runs fast.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    angle_rad = np.asarray(angle_rad, dtype=np.float64)
    if time_s.ndim != 1 or time_s.shape != angle_rad.shape or time_s.size < 2:
        raise SlungSimError('motion: time and angle must be 1-D, of one length >= 2')
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise SlungSimError(f'sample_rate_hz={sample_rate_hz!r} must be finite and > 0')
    scale = 1.0 + drift_ppm * 1e-6
    first_device = clock_offset_s + scale * time_s[0]
    last_device = clock_offset_s + scale * time_s[-1]
    period = 1.0 / sample_rate_hz
    first_index = math.ceil(first_device / period - 1e-9)
    last_index = math.floor(last_device / period + 1e-9)
    device_time_s = np.arange(first_index, last_index + 1) * period
    true_time = (device_time_s - clock_offset_s) / scale
    true_angle = np.interp(true_time, time_s, angle_rad)
    counts = np.rint(geometry.zero_offset_counts
                     + geometry.sign * true_angle / geometry.resolution_rad).astype(np.int64)
    return DeviceSamples(true_time, np.rint(device_time_s * 1e6).astype(np.int64), counts,
                         true_angle)
