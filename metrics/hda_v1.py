"""Metrics ``hda-v1``: hazard maps and chosen sites scored against DEM-derived truth.

Map metrics are computed over the scene's *valid* landing centres, with the
predicted-safe set ``safety >= threshold`` (0.5):

* ``false_safe_rate`` = 1 - precision of the safe class = FP / (TP + FP): the
  fraction of centres called safe that are not (safety-critical; 0 when nothing is
  called safe).
* ``safe_recall`` = TP / (TP + FN): the fraction of truly safe centres found.
* ``auc``: ROC AUC of the safety score against truth (Mann-Whitney U with midranks).
* ``f1_unsafe``, ``iou_unsafe``: F1 and IoU of the unsafe class.

Site metrics, for the method's ranked sites (at most 5), at the nearest pixel:

* ``top1_safe_rate``: the first site is a truly safe centre (1/0).
* ``p_safe_top1``: P(safe landing) aiming at the first site, fixed-seed Monte Carlo under
  the lander's Gaussian dispersion (:func:`hdabench.truth.dispersion.p_safe_at`); the
  primary ranking metric.
* ``precision_at_5``: fraction of the returned sites that are safe.
* ``margin_top1_m``: distance from the first site to the nearest unsafe or invalid centre (m).

A scene with no site scores 0 on every site metric. A failed scene (exception,
crash, invalid output) scores the worst value of every metric. Suite figures are
means over scenes (each scene weighs the same); metrics undefined on a scene (e.g.
recall with no safe centre) are left out of that mean.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.stats import rankdata

from hdabench.methods.contract import Detection
from hdabench.model.landers import LanderProfile
from hdabench.model.scene import TruthLayers
from hdabench.truth.dispersion import p_safe_at
from hdabench.util.hashing import settings_signature

VERSION = "hda-v1"


@dataclass(frozen=True)
class MetricDef:
    """A metric's name, direction and worst value (what a failed scene gets); ``ranked`` False
    for a figure that is reported but has no better direction (a signed offset)."""

    name: str
    higher_is_better: bool
    worst: float
    unit: str = ""
    ranked: bool = True


METRICS = (
    MetricDef("false_safe_rate", False, 1.0),
    MetricDef("safe_recall", True, 0.0),
    MetricDef("auc", True, 0.0),
    MetricDef("f1_unsafe", True, 0.0),
    MetricDef("iou_unsafe", True, 0.0),
    MetricDef("top1_safe_rate", True, 0.0),
    MetricDef("p_safe_top1", True, 0.0),
    MetricDef("precision_at_5", True, 0.0),
    MetricDef("margin_top1_m", True, 0.0, "m"),
)
METRIC_NAMES = tuple(m.name for m in METRICS)


@dataclass(frozen=True)
class MetricsConfig:
    """Settings of ``hda-v1``; their hash goes into every result."""

    version: str = VERSION
    threshold: float = 0.5
    mc_samples: int = 4096
    mc_seed: int = 0
    max_sites: int = 5

    def signature(self) -> str:
        """Short sha256 of the settings."""
        return settings_signature(self)


def worst_case() -> dict[str, float]:
    """Every metric at its worst value."""
    return {m.name: m.worst for m in METRICS}


def _auc(score: np.ndarray, label: np.ndarray) -> float:
    n_pos = int(label.sum())
    n_neg = label.size - n_pos
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = rankdata(score)
    return float((ranks[label].sum() - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def score_scene(
    det: Detection, truth: TruthLayers, lander: LanderProfile, gsd_m: float, cfg: MetricsConfig | None = None
) -> dict[str, float]:
    """All ``hda-v1`` metrics of one validated detection against one scene's truth."""
    cfg = cfg or MetricsConfig()
    valid = truth.valid
    y = truth.safe[valid]
    s = det.safety[valid]
    pred = s >= cfg.threshold
    tp = int(np.sum(pred & y))
    fp = int(np.sum(pred & ~y))
    fn = int(np.sum(~pred & y))
    tn = int(np.sum(~pred & ~y))
    out: dict[str, float] = {
        "false_safe_rate": fp / (tp + fp) if tp + fp else 0.0,
        "safe_recall": tp / (tp + fn) if tp + fn else float("nan"),
        "auc": _auc(s, y),
        # unsafe class: true positives are tn, false positives fn, false negatives fp
        "f1_unsafe": 2 * tn / (2 * tn + fn + fp) if tn + fn + fp else float("nan"),
        "iou_unsafe": tn / (tn + fn + fp) if tn + fn + fp else float("nan"),
    }
    sites = det.sites[: cfg.max_sites]
    if not sites:
        out.update(top1_safe_rate=0.0, p_safe_top1=0.0, precision_at_5=0.0, margin_top1_m=0.0)
        return out
    safe = truth.safe
    rows = [min(max(round(st.row), 0), safe.shape[0] - 1) for st in sites]
    cols = [min(max(round(st.col), 0), safe.shape[1] - 1) for st in sites]
    flags = [bool(safe[r, c]) for r, c in zip(rows, cols, strict=True)]
    dist_px = distance_transform_edt(safe)  # 0 on unsafe centres, else distance to nearest unsafe
    out["top1_safe_rate"] = float(flags[0])
    out["p_safe_top1"] = p_safe_at(
        safe, sites[0].row, sites[0].col, gsd_m, lander.dispersion_sigma_m, cfg.mc_samples, cfg.mc_seed
    )
    out["precision_at_5"] = sum(flags) / len(flags)
    out["margin_top1_m"] = float(dist_px[rows[0], cols[0]] * gsd_m)
    return out


def aggregate(rows: list[dict[str, float]]) -> dict[str, float]:
    """Suite figures: the mean of each metric over scenes (NaN-skipping)."""
    return scene_means(rows, METRIC_NAMES)


def scene_means(rows: list[dict[str, Any]], names: tuple[str, ...]) -> dict[str, float]:
    """The mean over scenes of each metric in ``names``, NaN left out (NaN where none has one)."""
    out = {}
    for name in names:
        vals = np.array([r[name] for r in rows], dtype=np.float64)
        out[name] = float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")
    return out
