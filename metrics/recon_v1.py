"""Metrics ``recon-v1``: a method's reconstructed elevation map scored against the truth DEM.

A separate, separately versioned group beside ``hda-v1`` (which it leaves unchanged). It
scores ``Detection.dem`` over the scene's *landing-area cells*: the cells whose truth DEM
has data (``truth.dem_m`` finite).

* ``dem_coverage``: fraction of the landing-area cells the method reconstructed (finite
  ``dem``); 0 when the method returns no DEM or the scene failed.
* ``dem_coverage_lit``: the same over the cells outside cast shadow (``truth.shadow``
  false), where a passive camera can see the ground.
* ``dem_rmse_m``: root mean square of ``dem - truth`` over the reconstructed cells after
  removing the best vertical offset, i.e. the mean difference (the least-squares offset):
  a navigation altitude bias is not a terrain error. NaN (left out of the suite mean) when
  nothing was reconstructed.
* ``dem_p95_abs_m``: the 95th percentile of ``|dem - truth - offset|`` with the same offset.
* ``dem_offset_m``: the removed offset itself (reported, not ranked).

Suite figures are means over scenes (NaN-skipping), as in ``hda-v1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdabench.metrics.hda_v1 import MetricDef
from hdabench.model.scene import TruthLayers
from hdabench.util.hashing import settings_signature

VERSION = "recon-v1"

METRICS = (
    MetricDef("dem_rmse_m", False, float("nan"), "m"),
    MetricDef("dem_p95_abs_m", False, float("nan"), "m"),
    MetricDef("dem_coverage", True, 0.0),
    MetricDef("dem_coverage_lit", True, 0.0),
    MetricDef("dem_offset_m", False, float("nan"), "m", ranked=False),  # signed: no better direction
)
METRIC_NAMES = tuple(m.name for m in METRICS)


@dataclass(frozen=True)
class ReconConfig:
    """Settings of ``recon-v1``; their hash goes into every result that carries the group."""

    version: str = VERSION
    percentile: float = 95.0

    def signature(self) -> str:
        """Short sha256 of the settings."""
        return settings_signature(self)


def worst_case() -> dict[str, float]:
    """What a failed scene (or one without a DEM) scores: no coverage, errors undefined."""
    return {m.name: m.worst for m in METRICS}


def score_dem(
    dem: NDArray[np.float32] | None, truth: TruthLayers, cfg: ReconConfig | None = None
) -> dict[str, float]:
    """All ``recon-v1`` metrics of one validated elevation map against one scene's truth."""
    cfg = cfg or ReconConfig()
    if dem is None:
        return worst_case()
    area = np.isfinite(truth.dem_m)
    n_area = int(area.sum())
    if n_area == 0:
        return {m.name: float("nan") for m in METRICS}
    got = area & np.isfinite(dem)
    lit = area & ~truth.shadow
    out = {
        "dem_coverage": float(got.sum() / n_area),
        "dem_coverage_lit": float((got & lit).sum() / lit.sum()) if lit.any() else float("nan"),
    }
    if not got.any():
        return {**worst_case(), **out}
    diff = dem[got].astype(np.float64) - truth.dem_m[got].astype(np.float64)
    offset = float(diff.mean())
    resid = np.abs(diff - offset)
    out.update(
        dem_rmse_m=float(np.sqrt(np.mean(resid**2))),
        dem_p95_abs_m=float(np.percentile(resid, cfg.percentile)),
        dem_offset_m=offset,
    )
    return out


def aggregate(rows: list[dict[str, float]]) -> dict[str, float]:
    """Suite figures: the mean of each metric over scenes (NaN-skipping)."""
    out = {}
    for name in METRIC_NAMES:
        vals = np.array([r.get(name, np.nan) for r in rows], dtype=np.float64)
        out[name] = float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")
    return out
