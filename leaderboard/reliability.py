"""The reliability diagram of a leaderboard group (issue 36): for each complete run scored with
``hda-v2``, the observed share of safe centres against the mean ``safety`` in ten fixed-width
bins of safety, pooled over the split's scenes from the per-scene counts of ``scenes.csv``
(``v2_rel_n_b``, ``v2_rel_s_b``, ``v2_rel_y_b``; a failed scene has no map and adds nothing).
A calibrated map lies on the diagonal; the ECE of each run is in its table row."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np

from hdabench.leaderboard.figures import png
from hdabench.metrics.hda_v2 import RELIABILITY_BINS


def pooled_bins(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(centres, mean safety, share safe) per bin of one run, pooled over its scenes; None
    without hda-v2's counts."""
    import pandas as pd

    f = Path(path) / "scenes.csv"
    if not f.is_file():
        return None
    t = pd.read_csv(f, dtype={"scene": str}, keep_default_na=False, na_values={"": [""]})
    cols = [f"v2_rel_{k}_{b}" for k in ("n", "s", "y") for b in range(RELIABILITY_BINS)]
    if not set(cols) <= set(t.columns):
        return None
    sums = t[cols].sum().to_numpy(np.float64).reshape(3, RELIABILITY_BINS)
    n, s, y = sums
    with np.errstate(invalid="ignore", divide="ignore"):
        return n, s / n, y / n


def reliability_html(rows: list[Any]) -> str:
    """The group's reliability diagram as an HTML figure ('' when no run has the counts)."""
    runs = [(r, b) for r in rows if (b := pooled_bins(r.path)) is not None]
    if not runs:
        return ""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4.5))
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="calibrated")
    for r, (n, s, y) in runs:
        used = n > 0
        ax.plot(s[used], y[used], "o-", ms=4, label=f"{r.get('method')} ({Path(r.path).name})")
    ax.set_xlabel("mean safety in the bin")
    ax.set_ylabel("share of truly safe centres")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    alt = "reliability diagram: observed share safe against mean safety, per bin, pooled over scenes"
    return (
        "<h3>Reliability (hda-v2)</h3><p class='note'>Safety as P(safe): ten fixed-width bins of safety, "
        "pooled over the split's centres; a calibrated map lies on the dashed line.</p>"
        f"<div class='figs'><img alt='{html.escape(alt)}' src='{png(fig)}'></div>"
    )
