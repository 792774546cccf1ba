"""Writing matplotlib figures: as PNG, atomically, with the figure closed afterwards."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hdabench.util.atomic import atomic_path


def save_figure(fig: Any, out: str | Path, dpi: int = 90) -> Path:
    """Write a matplotlib figure as PNG atomically and close it; returns the path."""
    import matplotlib.pyplot as plt

    path = Path(out)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path
