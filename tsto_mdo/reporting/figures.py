"""What the plot modules share: pyplot on the file-only Agg back end, imported when a plot is
made (commands that draw nothing do not import matplotlib), and saving a figure to a file."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot, on the Agg back end (files only, no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (its folder made if missing) and close it; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path
