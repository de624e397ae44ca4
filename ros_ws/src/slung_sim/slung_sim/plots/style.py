"""The one look of the project's plots: Agg backend, figure size, grid, saving."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

#: Resolution of every saved plot [dots per inch].
DPI: int = 120
#: Colour of the alert markers (the monitor's GROWING and DIVERGED).
ALERT_COLOUR: str = 'tab:red'


def figure(rows: int, height_ratios: list[float] | None = None,
           width_in: float = 10.0, row_height_in: float = 2.4) -> tuple[Any, list[Any]]:
    """A figure with ``rows`` axes stacked on one shared time axis."""
    fig, axes = plt.subplots(rows, 1, sharex=True, squeeze=False,
                             figsize=(width_in, row_height_in * rows + 0.6),
                             gridspec_kw={'height_ratios': height_ratios} if height_ratios
                             else None)
    column = [row[0] for row in axes]
    for axis in column:
        axis.grid(True, alpha=0.3)
    return fig, column


def save(fig: Any, path: Path | str) -> Path:
    """Lay out, write ``path`` (PNG) and close the figure; return the path."""
    path = Path(path)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
