"""Each mode's frequency and damping ratio in one run, with confidence intervals.

Two stages (docs/physics.md, "Predicting divergence"):

1. the matrix pencil (Hua and Sarkar) of the channels' stacked Hankel matrices gives the
   poles ``s = sigma + i omega`` shared by every channel, without a starting guess;
2. a nonlinear least-squares fit of damped sinusoids (and real exponentials), started at
   those poles, refines them; the covariance ``s^2 (J^T J)^-1`` of that fit, from its
   own residuals (each channel weighted by its residual level), gives the intervals.

The traces are put on a uniform time base, gaps (NaN) bridged, and averaged in blocks
down to at most ``max_samples`` samples: a moving average is a linear filter, so it
keeps every exponent ``s`` and only rescales amplitudes.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import scipy.optimize
import scipy.stats

from slung_sim.errors import SlungSimError

#: Samples the fit works on at most (block means of the trace) [-].
MAX_SAMPLES: int = 1500
#: Samples the pencil (only the fit's starting point) works on at most [-].
PENCIL_SAMPLES: int = 400
#: A pole with |Im s| below this fraction of the sample rate's Nyquist is real [-].
REAL_POLE_FRACTION: float = 1e-4
#: Singular values below this fraction of the largest are rounding [-].
SINGULAR_FLOOR: float = 1e-7
#: Oscillatory poles damped more than this are noise, not modes [-].
MAX_DAMPING_RATIO: float = 0.7
#: A mode whose amplitude is below this many standard errors on every channel is noise.
SIGNIFICANCE: float = 4.0
#: Traces with more NaN than this fraction are refused [-].
MAX_GAP_FRACTION: float = 0.2


class ModeEstimate(NamedTuple):
    """One identified oscillatory mode.

    Attributes
    ----------
    growth_rate_per_s, growth_rate_stderr_per_s : float
        sigma = Re(s) [1/s] (negative: decaying) and its standard error.
    frequency_rad_s, frequency_stderr_rad_s : float
        The damped frequency omega = Im(s) [rad/s] (``slung-stability``'s
        ``frequency_rad_s``) and its standard error.
    natural_frequency_sq_rad2_s2, natural_frequency_sq_stderr_rad2_s2 : float
        |s|^2 [rad^2/s^2], the mode's stiffness over its inertia, and its standard error.
    damping_ratio, damping_ratio_stderr : float
        zeta = -sigma / |s| [-] and its standard error.
    covariance : ndarray, shape (2, 2)
        Covariance of (sigma, omega).
    amplitudes : dict
        Channel name -> amplitude at t = 0 [the channel's unit, rad for angles].
    dominant : str
        The channel with the largest amplitude.
    """

    growth_rate_per_s: float
    growth_rate_stderr_per_s: float
    frequency_rad_s: float
    frequency_stderr_rad_s: float
    natural_frequency_sq_rad2_s2: float
    natural_frequency_sq_stderr_rad2_s2: float
    damping_ratio: float
    damping_ratio_stderr: float
    covariance: np.ndarray
    amplitudes: dict[str, float]
    dominant: str

    @property
    def natural_frequency_rad_s(self) -> float:
        """|s| [rad/s]."""
        return math.sqrt(self.natural_frequency_sq_rad2_s2)

    def interval(self, field: str, confidence: float = 0.95) -> tuple[float, float]:
        """(low, high) two-sided normal interval of ``frequency``, ``damping_ratio``,
        ``growth_rate`` or ``natural_frequency_sq`` at ``confidence``."""
        names = {"frequency": ("frequency_rad_s", "frequency_stderr_rad_s"),
                 "damping_ratio": ("damping_ratio", "damping_ratio_stderr"),
                 "growth_rate": ("growth_rate_per_s", "growth_rate_stderr_per_s"),
                 "natural_frequency_sq": ("natural_frequency_sq_rad2_s2",
                                          "natural_frequency_sq_stderr_rad2_s2")}
        if field not in names:
            raise SlungSimError(f"interval of {field!r}: one of {'|'.join(names)}")
        value, error = (getattr(self, name) for name in names[field])
        half = float(scipy.stats.norm.ppf(0.5 + 0.5 * confidence)) * error
        return value - half, value + half


class Identification(NamedTuple):
    """The modes of one run, by increasing frequency, and how the fit went.

    Attributes
    ----------
    modes : tuple of ModeEstimate
    real_poles_per_s : tuple of float
        Real exponents fitted beside the modes (an offset is 0) [1/s].
    residual_rms : dict
        Channel -> RMS of the fit's residual [the channel's unit].
    sample_step_s : float
        Step of the samples fitted (after block averaging) [s].
    samples : int
        Samples per channel fitted.
    gaps_bridged : int
        NaN samples bridged by interpolation.
    """

    modes: tuple[ModeEstimate, ...]
    real_poles_per_s: tuple[float, ...]
    residual_rms: dict[str, float]
    sample_step_s: float
    samples: int
    gaps_bridged: int

    def mode_of(self, channel: str) -> ModeEstimate | None:
        """The mode with the largest amplitude on ``channel`` (None: no mode)."""
        found = [m for m in self.modes if channel in m.amplitudes]
        return max(found, key=lambda m: abs(m.amplitudes[channel]), default=None)


class _Prepared(NamedTuple):
    time_s: np.ndarray
    data: np.ndarray
    names: tuple[str, ...]
    step_s: float
    gaps: int
    valid: np.ndarray


def _prepare(time_s: np.ndarray, channels: Mapping[str, np.ndarray],
             max_samples: int) -> _Prepared:
    """Uniform, gap-free, block-averaged channels (rows) on a time base from 0."""
    time = np.asarray(time_s, dtype=float)
    if time.ndim != 1 or time.size < 16:
        raise SlungSimError(f"a run needs at least 16 samples, not {time.size}")
    if not channels:
        raise SlungSimError("no channel to identify (give a swing or a yaw trace)")
    if not np.all(np.isfinite(time)) or np.any(np.diff(time) <= 0.0):
        raise SlungSimError("sample times must be finite and increasing")
    names = tuple(channels)
    rows = []
    masks = []
    gaps = 0
    for name in names:
        values = np.asarray(channels[name], dtype=float)
        if values.shape != time.shape:
            raise SlungSimError(f"channel {name!r} has {values.size} samples, times {time.size}")
        bad = ~np.isfinite(values)
        if bad.mean() > MAX_GAP_FRACTION:
            raise SlungSimError(f"channel {name!r}: {bad.sum()} of {values.size} samples are "
                                f"not finite (more than {MAX_GAP_FRACTION:.0%})")
        if bad.any():
            values = np.interp(time, time[~bad], values[~bad])
            gaps += int(bad.sum())
        rows.append(values)
        masks.append((~bad).astype(float))
    data, valid = np.array(rows), np.array(masks)
    steps = np.diff(time)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) > 1e-3 * step:
        uniform = time[0] + step * np.arange(int((time[-1] - time[0]) / step) + 1)
        data = np.array([np.interp(uniform, time, row) for row in data])
        valid = np.array([np.interp(uniform, time, row) for row in valid])
        time = uniform
    block = max(1, math.ceil(time.size / max_samples))
    count = time.size // block
    data = data[:, :count * block].reshape(len(names), count, block).mean(axis=2)
    # A block with a bridged sample is left out of the fit (kept for the pencil's start).
    valid = (valid[:, :count * block].reshape(len(names), count, block).min(axis=2)
             >= 1.0).astype(float)
    # The block mean of exp(s t) over a block is a multiple of exp(s t_mid).
    centres = time[:count * block].reshape(count, block).mean(axis=1)
    return _Prepared(centres - centres[0], data, names, step * block, gaps, valid)


def matrix_pencil(data: np.ndarray, step_s: float, max_poles: int) -> np.ndarray:
    """Poles s [1/s] shared by the rows of ``data`` (channels x samples), at most
    ``max_poles``, by the matrix pencil of the stacked Hankel matrices."""
    count = data.shape[1]
    pencil = count // 3
    scale = np.sqrt(np.mean(data ** 2, axis=1, keepdims=True))
    scale[scale == 0.0] = 1.0
    normal = data / scale
    hankel = np.vstack([np.lib.stride_tricks.sliding_window_view(row, pencil + 1)
                        for row in normal])
    _, singular, right = np.linalg.svd(hankel, full_matrices=False)
    floor = np.median(singular[max_poles:]) if singular.size > max_poles else 0.0
    keep = int(np.sum(singular > max(SINGULAR_FLOOR * singular[0], 3.0 * floor)))
    keep = max(1, min(keep, max_poles))
    basis = right[:keep].conj().T
    shift = np.linalg.lstsq(basis[:-1], basis[1:], rcond=None)[0]
    z = np.linalg.eigvals(shift)
    z = z[np.abs(z) > 1e-12]
    return np.asarray(np.log(z.astype(complex)) / step_s)


def _exp(exponent: np.ndarray) -> np.ndarray:
    """exp, its argument clipped so that a trial step of the fit cannot overflow."""
    return np.asarray(np.exp(np.clip(exponent, -700.0, 700.0)))


class _Layout(NamedTuple):
    oscillatory: int
    real: int
    channels: int


def _model(parameters: np.ndarray, time: np.ndarray, layout: _Layout) -> np.ndarray:
    """The channels' sum of damped sinusoids and exponentials (channels x samples)."""
    k, r, c = layout
    out = np.zeros((c, time.size))
    sigma, omega = parameters[:k], parameters[k:2 * k]
    rates = parameters[2 * k:2 * k + r]
    amplitudes = parameters[2 * k + r:].reshape(c, 2 * k + r)
    for j in range(k):
        envelope = _exp(sigma[j] * time)
        cosine, sine = envelope * np.cos(omega[j] * time), envelope * np.sin(omega[j] * time)
        out += amplitudes[:, 2 * j:2 * j + 1] * cosine + amplitudes[:, 2 * j + 1:2 * j + 2] * sine
    for j in range(r):
        out += amplitudes[:, 2 * k + j:2 * k + j + 1] * _exp(rates[j] * time)
    return out


def _jacobian(parameters: np.ndarray, time: np.ndarray, layout: _Layout,
              weights: np.ndarray) -> np.ndarray:
    """d(weighted residual)/d(parameters), rows channel-major as ``_model(...).ravel()``."""
    k, r, c = layout
    n = time.size
    sigma, omega = parameters[:k], parameters[k:2 * k]
    rates = parameters[2 * k:2 * k + r]
    amplitudes = parameters[2 * k + r:].reshape(c, 2 * k + r)
    out = np.zeros((c, n, parameters.size))
    base = 2 * k + r
    for j in range(k):
        envelope = _exp(sigma[j] * time)
        cosine, sine = envelope * np.cos(omega[j] * time), envelope * np.sin(omega[j] * time)
        a, b = amplitudes[:, 2 * j:2 * j + 1], amplitudes[:, 2 * j + 1:2 * j + 2]
        out[:, :, j] = time * (a * cosine + b * sine)
        out[:, :, k + j] = time * (b * cosine - a * sine)
        for channel in range(c):
            out[channel, :, base + channel * base + 2 * j] = cosine
            out[channel, :, base + channel * base + 2 * j + 1] = sine
    for j in range(r):
        growth = _exp(rates[j] * time)
        out[:, :, 2 * k + j] = amplitudes[:, 2 * k + j:2 * k + j + 1] * time * growth
        for channel in range(c):
            out[channel, :, base + channel * base + 2 * k + j] = growth
    return np.asarray((out * weights[:, None, None]).reshape(c * n, parameters.size))


def _linear_amplitudes(time: np.ndarray, data: np.ndarray, sigma: np.ndarray,
                       omega: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Each channel's amplitudes for fixed exponents (least squares)."""
    columns = []
    for s, w in zip(sigma, omega):
        envelope = _exp(s * time)
        columns += [envelope * np.cos(w * time), envelope * np.sin(w * time)]
    columns += [_exp(rate * time) for rate in rates]
    design = np.array(columns).T
    return np.asarray(np.linalg.lstsq(design, data.T, rcond=None)[0].T)


def identify_modes(time_s: np.ndarray, channels: Mapping[str, np.ndarray], *,
                   max_modes: int = 4, max_samples: int = MAX_SAMPLES) -> Identification:
    """The oscillatory modes in ``channels`` (name -> samples at ``time_s`` [s]).

    Parameters
    ----------
    max_modes : int
        Oscillatory modes looked for at most (the pencil also fits an offset and real
        exponentials; poles that are not significant are dropped).
    max_samples : int
        Block averaging brings the traces down to this many samples.

    Raises
    ------
    SlungSimError
        Too few samples, unordered times, a channel mostly NaN, or nothing oscillating.
    """
    if max_modes < 1:
        raise SlungSimError(f"max_modes={max_modes} must be at least 1")
    prepared = _prepare(time_s, channels, max_samples)
    time, data, step, valid = prepared.time_s, prepared.data, prepared.step_s, prepared.valid
    stride = max(1, math.ceil(time.size / PENCIL_SAMPLES))
    poles = matrix_pencil(data[:, ::stride], step * stride, 2 * max_modes + 2)
    nyquist = math.pi / (step * stride)
    real_tolerance = REAL_POLE_FRACTION * nyquist
    oscillating = sorted({round(p.imag, 12): p for p in poles
                          if p.imag > real_tolerance
                          and -p.real / abs(p) < MAX_DAMPING_RATIO}.values(),
                         key=lambda p: p.imag)
    reals = [p.real for p in poles if abs(p.imag) <= real_tolerance]
    if not oscillating:
        raise SlungSimError("no oscillatory mode found in the run (is it moving?)")
    if not reals:
        reals = [0.0]
    sigma0 = np.array([p.real for p in oscillating])
    omega0 = np.array([p.imag for p in oscillating])
    rates0 = np.array(reals)
    layout = _Layout(len(oscillating), len(reals), data.shape[0])
    start = np.concatenate([sigma0, omega0, rates0,
                            _linear_amplitudes(time, data, sigma0, omega0, rates0).ravel()])
    weights = 1.0 / np.maximum(np.sqrt(np.mean(data ** 2, axis=1)), 1e-300)
    solution = start
    for _ in range(2):
        def residual(p: np.ndarray, w: np.ndarray = weights) -> np.ndarray:
            return np.asarray(((_model(p, time, layout) - data) * w[:, None] * valid).ravel())
        def jacobian(p: np.ndarray, w: np.ndarray = weights) -> np.ndarray:
            return np.asarray(_jacobian(p, time, layout, w) * valid.reshape(-1, 1))
        fit = scipy.optimize.least_squares(residual, solution, jac=jacobian, method="lm",
                                           x_scale="jac")
        solution = fit.x
        misfit = (_model(solution, time, layout) - data) * valid
        level = np.sqrt(np.sum(misfit ** 2, axis=1) / np.maximum(valid.sum(axis=1), 1.0))
        weights = 1.0 / np.maximum(level, 1e-15 * np.max(np.abs(data), axis=1) + 1e-300)
    dof = max(1, int(valid.sum()) - solution.size)
    variance = float(np.sum(fit.fun ** 2)) / dof
    final = np.asarray(fit.jac)
    covariance = variance * np.linalg.pinv(final.T @ final)
    return _estimates(solution, covariance, layout, prepared, level)


def mode_from_pole(sigma: float, omega: float, covariance: np.ndarray,
                   amplitudes: dict[str, float]) -> ModeEstimate:
    """A ModeEstimate from its pole ``sigma + i omega`` [1/s] and the covariance of
    (sigma, omega), its derived quantities' errors by the delta method."""
    magnitude_sq = sigma * sigma + omega * omega
    magnitude = math.sqrt(magnitude_sq)
    grad_sq = np.array([2.0 * sigma, 2.0 * omega])
    grad_zeta = np.array([-omega * omega, sigma * omega]) / magnitude ** 3
    return ModeEstimate(
        sigma, float(math.sqrt(max(covariance[0, 0], 0.0))), omega,
        float(math.sqrt(max(covariance[1, 1], 0.0))), magnitude_sq,
        float(math.sqrt(max(grad_sq @ covariance @ grad_sq, 0.0))), -sigma / magnitude,
        float(math.sqrt(max(grad_zeta @ covariance @ grad_zeta, 0.0))), covariance,
        amplitudes, max(amplitudes, key=lambda name: amplitudes[name]))


def zero_amplitude(large: ModeEstimate, small: ModeEstimate, channel: str) -> ModeEstimate:
    """The small-amplitude limit of a mode seen at two amplitudes on ``channel``.

    sigma and omega are taken as linear in A^2 (a nonlinear model's frequency moves as
    the square of the amplitude) and extrapolated to A = 0. The covariance adds to the
    propagated errors a systematic term: the next order, taken no larger than the
    correction times ``(A_small / A_large)^2``.
    """
    a_large, a_small = abs(large.amplitudes[channel]), abs(small.amplitudes[channel])
    if not a_large > a_small > 0.0:
        raise SlungSimError(f"zero_amplitude needs a larger and a smaller amplitude on "
                            f"{channel!r}, not {a_large!r} and {a_small!r}")
    ratio = a_small ** 2 / (a_large ** 2 - a_small ** 2)
    pole_large = np.array([large.growth_rate_per_s, large.frequency_rad_s])
    pole_small = np.array([small.growth_rate_per_s, small.frequency_rad_s])
    correction = (pole_small - pole_large) * ratio
    pole = pole_small + correction
    covariance = (1.0 + ratio) ** 2 * small.covariance + ratio ** 2 * large.covariance \
        + np.diag((correction * a_small ** 2 / a_large ** 2) ** 2)
    return mode_from_pole(float(pole[0]), float(pole[1]), covariance, small.amplitudes)


def _estimates(solution: np.ndarray, covariance: np.ndarray, layout: _Layout,
               prepared: _Prepared, level: np.ndarray) -> Identification:
    k, r, c = layout
    amplitudes = solution[2 * k + r:].reshape(c, 2 * k + r)
    amplitude_cov = np.diag(covariance)[2 * k + r:].reshape(c, 2 * k + r)
    modes = []
    for j in range(k):
        sigma, omega = float(solution[j]), float(abs(solution[k + j]))
        pair = np.ix_([j, k + j], [j, k + j])
        cov = covariance[pair]
        sizes = {name: float(np.hypot(*amplitudes[i, 2 * j:2 * j + 2]))
                 for i, name in enumerate(prepared.names)}
        errors = [float(np.sqrt(amplitude_cov[i, 2 * j:2 * j + 2].sum()))
                  for i in range(c)]
        if not any(size > SIGNIFICANCE * error for size, error in zip(sizes.values(), errors)):
            continue
        modes.append(mode_from_pole(sigma, omega, cov, sizes))
    if not modes:
        raise SlungSimError("no significant oscillatory mode in the run (noise only?)")
    reals = tuple(float(v) for v in solution[2 * k:2 * k + r])
    return Identification(tuple(sorted(modes, key=lambda m: m.frequency_rad_s)), reals,
                          {name: float(level[i]) for i, name in enumerate(prepared.names)},
                          prepared.step_s, prepared.time_s.size, prepared.gaps)
