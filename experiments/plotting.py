"""What every experiment figure shares: the colours and how a figure is written to a PNG.

Figures are ``matplotlib.figure.Figure`` objects on an Agg canvas, so drawing them needs no
display and leaves pyplot's global backend alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: Resolution of every PNG (dots per inch).
FIGURE_DPI = 100
#: The epochs before the last one.
EPOCH_COLOUR = "tab:blue"
#: The last (learned) epoch, and target lines.
FINAL_COLOUR = "tab:red"
#: A desired value (force, path).
DESIRED_COLOUR = "tab:green"


def save_figure(figure: Figure, path: Path | str) -> Path:
    """Write ``figure`` as a PNG to ``path`` (its folder created if needed); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(figure)
    figure.savefig(path, dpi=FIGURE_DPI)
    return path


def draw_epoch_curves(axes: Any, xs: Sequence[np.ndarray], ys: Sequence[np.ndarray],
                      label: str) -> None:
    """Plot one curve ``(xs[i], ys[i])`` per epoch on ``axes``: the epochs before the last in
    ``EPOCH_COLOUR``, fading in with the epoch, the last one in ``FINAL_COLOUR``, dotted; the
    legend names them with ``label``."""
    count = len(ys)
    for index, (x, y) in enumerate(zip(xs[:-1], ys[:-1], strict=True)):
        alpha = 0.25 + 0.75 * index / max(count - 1, 1)
        axes.plot(x, y, color=EPOCH_COLOUR, alpha=alpha, lw=1.0,
                  label=f"{label}, epochs 1-{count - 1}" if index == 0 else None)
    axes.plot(xs[-1], ys[-1], color=FINAL_COLOUR, ls=":", lw=2.0,
              label=f"{label}, epoch {count} (final)")
