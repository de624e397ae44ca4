"""A sweep's or a set of recorded runs' results as a table and as JSON-ready data.

Per speed: each channel's mode (frequency and damping ratio with their intervals) and the
prediction of the speeds so far (the lowest predicted zero-margin speed and its band).
``slung-speed-sweep`` and ``slung-margin`` both print and write these.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from slung_sim.modal.identify import ModeEstimate
from slung_sim.modal.sweep import KIND_LABELS, SpeedPoint, TrendSet, trends
from slung_sim.modal.trend import MarginTrend

#: The confidence of every interval printed [-].
CONFIDENCE: float = 0.95


class StepPrediction(NamedTuple):
    """After a speed: the trends of the speeds up to it, and the margin there."""

    speed_m_s: float
    trends: TrendSet
    predicted: MarginTrend | None
    margin: float


def step_predictions(points: Sequence[SpeedPoint], static_channel: str,
                     channels: Sequence[str]) -> list[StepPrediction]:
    """The prediction after each speed, from the speeds up to it (in the order run)."""
    found = []
    for count in range(1, len(points) + 1):
        so_far = trends(points[:count], static_channel, channels)
        predicted = so_far.predicted()
        speed = points[count - 1].speed_m_s
        margin = predicted.margin_at(speed) if predicted is not None else math.nan
        found.append(StepPrediction(speed, so_far, predicted, margin))
    return found


def _number(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def mode_json(mode: ModeEstimate | None) -> dict[str, object] | None:
    """One mode with its 95 % intervals (NaN and inf as null)."""
    if mode is None:
        return None
    return {"frequency_rad_s": mode.frequency_rad_s,
            "frequency_interval_rad_s": [_number(v) for v in mode.interval("frequency",
                                                                            CONFIDENCE)],
            "damping_ratio": mode.damping_ratio,
            "damping_ratio_interval": [_number(v) for v in mode.interval("damping_ratio",
                                                                         CONFIDENCE)],
            "growth_rate_per_s": mode.growth_rate_per_s,
            "natural_frequency_sq_rad2_s2": mode.natural_frequency_sq_rad2_s2,
            "natural_frequency_sq_stderr_rad2_s2": mode.natural_frequency_sq_stderr_rad2_s2,
            "amplitudes": mode.amplitudes, "dominant": mode.dominant}


def trend_json(trend: MarginTrend | None) -> dict[str, object] | None:
    """A trend: kind, fit, predicted speed and band."""
    if trend is None:
        return None
    return {"kind": trend.kind.value, "degree": trend.degree,
            "coefficients": [float(c) for c in trend.coefficients],
            "zero_speed_m_s": _number(trend.zero_speed_m_s),
            "band_m_s": [_number(v) for v in trend.band_m_s],
            "confidence": trend.confidence, "scatter_scale": trend.scatter_scale}


def results_json(points: Sequence[SpeedPoint], steps: Sequence[StepPrediction],
                 channels: Sequence[str]) -> list[dict[str, object]]:
    """Per speed: modes by channel, the fit's residual, the prediction after it."""
    rows = []
    for point, step in zip(points, steps):
        rows.append({
            "speed_m_s": point.speed_m_s,
            "modes": {channel: mode_json(point.mode_of(channel)) for channel in channels},
            "residual_rms": point.identification.residual_rms,
            "prediction": trend_json(step.predicted),
            "margin": _number(step.margin),
            "trends": {"static": trend_json(step.trends.static),
                       "flutter": trend_json(step.trends.flutter),
                       "damping": {k: trend_json(v) for k, v in step.trends.damping.items()}}})
    return rows


def _mode_text(mode: ModeEstimate | None) -> str:
    if mode is None:
        return f"{'-':>36s}"
    half_f = 0.5 * (mode.interval("frequency", CONFIDENCE)[1]
                    - mode.interval("frequency", CONFIDENCE)[0])
    half_z = 0.5 * (mode.interval("damping_ratio", CONFIDENCE)[1]
                    - mode.interval("damping_ratio", CONFIDENCE)[0])
    return (f"{mode.frequency_rad_s:7.4f} +- {half_f:6.4f} "
            f"{mode.damping_ratio:+8.5f} +- {half_z:7.5f}")


def prediction_text(trend: MarginTrend | None) -> str:
    """``3.5335 m/s [3.5333, 3.5337] static divergence`` or why there is none."""
    if trend is None:
        return "none yet (a trend needs three speeds)"
    low, high = trend.band_m_s
    return (f"{trend.zero_speed_m_s:.4f} m/s [{low:.4f}, {high:.4f}] "
            f"{KIND_LABELS[trend.kind]}")


def format_table(points: Sequence[SpeedPoint], steps: Sequence[StepPrediction],
                 channels: Sequence[str]) -> str:
    """Per speed, each channel's mode (95 % intervals) and the prediction after it."""
    head = f"{'speed [m/s]':>11s} " + " ".join(
        f"{channel + ': freq [rad/s]   damping ratio':>36s}" for channel in channels)
    lines = [head + f"  {'margin':>7s}  predicted zero-margin speed [95 % band]"]
    lines.append("-" * (len(lines[0]) + 30))
    for point, step in zip(points, steps):
        modes = " ".join(_mode_text(point.mode_of(channel)) for channel in channels)
        margin = f"{step.margin:7.3f}" if math.isfinite(step.margin) else f"{'-':>7s}"
        lines.append(f"{point.speed_m_s:11.4f} {modes}  {margin}  "
                     f"{prediction_text(step.predicted)}")
    return "\n".join(lines)


def write_results(path: Path, data: dict[str, object], as_json: bool, heading: str,
                  points: Sequence[SpeedPoint], steps: Sequence[StepPrediction],
                  channels: Sequence[str]) -> None:
    """Write ``data`` to ``path`` (JSON) and print it, or print the heading, the table and
    the final prediction."""
    text = json.dumps(data, indent=1)
    path.write_text(text)
    if as_json:
        print(text)
        return
    print(heading)
    print(format_table(points, steps, channels))
    print(f"predicted: {prediction_text(steps[-1].predicted if steps else None)}")
