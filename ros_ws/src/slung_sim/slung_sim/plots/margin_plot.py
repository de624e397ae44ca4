"""The picture of a margin trend: frequency squared and damping against speed.

Top: the softening mode's ``|s|^2`` with its intervals, the static fit, its extrapolation
to zero and its 95 % band; bottom: each channel's damping ratio and its fit. The linear
truth (``slung-stability``'s eigenvalues), where the model has one, is drawn beside.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import scipy.stats

from slung_sim.modal.report import StepPrediction
from slung_sim.modal.sweep import SpeedPoint
from slung_sim.modal.trend import MarginTrend
from slung_sim.plots import style


class LinearCurve(NamedTuple):
    """The linear model's values against speed, and its onset speed (NaN: none)."""

    speeds_m_s: np.ndarray
    natural_frequency_sq: dict[str, np.ndarray]
    damping_ratio: dict[str, np.ndarray]
    onset_speed_m_s: float
    onset_label: str


def _band(axis: object, trend: MarginTrend, top: float, colour: str) -> None:
    speeds = np.linspace(0.0, top, 300)
    centre = trend.value_at(speeds)
    quantile = float(scipy.stats.norm.ppf(0.5 + 0.5 * trend.confidence))
    spread = quantile * trend.stderr_at(speeds)
    axis.plot(speeds, centre, "-", color=colour, lw=1.0,  # type: ignore[attr-defined]
              label=f"{trend.kind.value} fit")
    axis.fill_between(speeds, centre - spread, centre + spread,  # type: ignore[attr-defined]
                      color=colour, alpha=0.2)
    if math.isfinite(trend.zero_speed_m_s):
        low, high = trend.band_m_s
        axis.axvline(trend.zero_speed_m_s, color=colour, ls="--",  # type: ignore[attr-defined]
                     label=f"predicted {trend.zero_speed_m_s:.3f} m/s "
                           f"[{low:.3f}, {high:.3f}]")


def plot_margin(path: Path, points: Sequence[SpeedPoint], steps: Sequence[StepPrediction],
                channels: Sequence[str], static_channel: str, title: str,
                truth: LinearCurve | None = None) -> Path:
    """Write the two panels to ``path`` (PNG)."""
    fig, (stiffness, damping) = style.figure(2, width_in=9.0, row_height_in=3.4)
    speeds = np.array([p.speed_m_s for p in points])
    final = steps[-1].trends if steps else None
    candidates = [speeds.max() * 1.3]
    if final is not None and final.predicted() is not None:
        predicted = final.predicted()
        assert predicted is not None
        band_high = predicted.band_m_s[1]
        candidates.append(min(predicted.zero_speed_m_s * 1.15,
                              band_high * 1.05 if math.isfinite(band_high) else math.inf))
    if truth is not None and math.isfinite(truth.onset_speed_m_s):
        candidates.append(truth.onset_speed_m_s * 1.15)
    top = float(max(candidates))
    colours = dict(zip(channels, ("tab:blue", "tab:orange")))
    for channel in channels:
        modes = [p.mode_of(channel) for p in points]
        present = [(s, m) for s, m in zip(speeds, modes) if m is not None]
        if not present:
            continue
        x = np.array([s for s, _ in present])
        quantile = float(scipy.stats.norm.ppf(0.975))
        stiffness.errorbar(x, [m.natural_frequency_sq_rad2_s2 for _, m in present],
                           yerr=[quantile * m.natural_frequency_sq_stderr_rad2_s2
                                 for _, m in present], fmt="o", color=colours[channel],
                           ms=4, label=f"{channel} mode |s|^2 (95 %)")
        damping.errorbar(x, [m.damping_ratio for _, m in present],
                         yerr=[quantile * m.damping_ratio_stderr for _, m in present],
                         fmt="o", color=colours[channel], ms=4, label=f"{channel} mode")
        if truth is not None and channel in truth.natural_frequency_sq:
            stiffness.plot(truth.speeds_m_s, truth.natural_frequency_sq[channel], ":",
                           color=colours[channel], label=f"{channel}: linear model")
            damping.plot(truth.speeds_m_s, truth.damping_ratio[channel], ":",
                         color=colours[channel], label=f"{channel}: linear model")
    if final is not None:
        if final.static is not None:
            _band(stiffness, final.static, top, "tab:green")
        for channel, trend in final.damping.items():
            _band(damping, trend, top, colours.get(channel, "tab:red"))
    if truth is not None and math.isfinite(truth.onset_speed_m_s):
        for axis in (stiffness, damping):
            axis.axvline(truth.onset_speed_m_s, color="k", lw=0.8,
                         label=f"linear {truth.onset_label} {truth.onset_speed_m_s:.3f} m/s")
    for axis in (stiffness, damping):
        axis.axhline(0.0, color="k", lw=0.5)
        axis.set_xlim(0.0, top)
        axis.legend(fontsize=7, loc="best")
    stiffness.set_ylabel("|s|^2 [rad^2/s^2]")
    stiffness.set_title(title)
    damping.set_ylabel("damping ratio [-]")
    damping.set_xlabel("freestream speed [m/s]")
    return style.save(fig, path)
