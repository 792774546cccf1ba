"""Tools methods share for turning a safety map into ranked landing sites."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt, label

from hdabench.methods.contract import Site


def region_centre_sites(safe: NDArray[np.bool_], k: int = 5) -> tuple[Site, ...]:
    """One site per connected safe region, the ``k`` largest regions first.

    Each site is the point of its region farthest from any hazard (the maximum of the
    Euclidean distance transform), scored by the region's area in pixels.
    """
    lab, n = label(safe)
    if n == 0:
        return ()
    areas = np.bincount(lab.ravel())[1:]
    dist = distance_transform_edt(safe)
    order = np.argsort(-areas, kind="stable")[:k]
    sites = []
    for idx in order:
        region = lab == idx + 1
        flat = np.where(region, dist, -1.0).argmax()
        r, c = np.unravel_index(flat, safe.shape)
        sites.append(Site(float(r), float(c), float(areas[idx])))
    return tuple(sites)


def best_score_sites(score: NDArray[np.floating], k: int = 5, min_sep_px: float = 10.0) -> tuple[Site, ...]:
    """The ``k`` highest-scoring pixels at least ``min_sep_px`` apart (greedy suppression)."""
    s = np.asarray(score, dtype=np.float64).copy()
    rows, cols = np.mgrid[0 : s.shape[0], 0 : s.shape[1]]
    sites = []
    for _ in range(k):
        flat = int(np.argmax(s))
        r, c = np.unravel_index(flat, s.shape)
        if not np.isfinite(s[r, c]) or s[r, c] == -np.inf:
            break
        sites.append(Site(float(r), float(c), float(s[r, c])))
        s[(rows - r) ** 2 + (cols - c) ** 2 <= min_sep_px**2] = -np.inf
    return tuple(sites)
