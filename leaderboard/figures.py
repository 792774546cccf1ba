"""Figures of the HTML leaderboard as inline data URIs (the page needs no network)."""

from __future__ import annotations

import base64
import io
from typing import Any


def png(fig: Any, jpeg: bool = False) -> str:
    """A figure as a data URI: PNG (plots), or JPEG (image thumbnails, a tenth of the size)."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fmt = "jpeg" if jpeg else "png"
    extra = {"pil_kwargs": {"quality": 75}} if jpeg else {}
    fig.savefig(buf, format=fmt, dpi=72 if jpeg else 80, bbox_inches="tight", **extra)
    plt.close(fig)
    return f"data:image/{fmt};base64," + base64.b64encode(buf.getvalue()).decode()
