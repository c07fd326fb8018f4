"""What every experiment figure shares: the colours and how a figure is written to a PNG.

Figures are ``matplotlib.figure.Figure`` objects on an Agg canvas, so drawing them needs no
display and leaves pyplot's global backend alone.
"""

from __future__ import annotations

from pathlib import Path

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
