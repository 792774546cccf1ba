"""Brute-force reference implementation of both truth definitions.

Written independently of the fast kernels for testing and benchmarking: for each
landing centre it gathers the footprint pixels and solves the least-squares plane
with ``numpy.linalg.lstsq`` (``plane``), or builds the upper convex hull of the pad
contacts with ``scipy.spatial.ConvexHull`` (``pads``). It shares only the footprint
discretisation (:mod:`.footprint`) with the fast path, which is part of the
definition. It is slow (seconds for a few thousand centres).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from hdabench.model.landers import LanderProfile
from hdabench.truth.compute import DEFAULT_STEP_DEG, footprint_grid
from hdabench.truth.footprint import disk_offsets, pad_layout


def reference_truth(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    lander: LanderProfile,
    definition: str,
    centres: list[tuple[int, int]],
    step_deg: float = DEFAULT_STEP_DEG,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Slope (deg) and roughness (m) at each (row, col) in ``centres``; NaN if invalid."""
    grid = footprint_grid(lander, gsd_m)
    z = np.asarray(dem_m, dtype=np.float64)
    disk = disk_offsets(grid.radius_px)
    pad_disk = disk_offsets(grid.pad_radius_px)
    lay = pad_layout(grid.radius_px, grid.pad_radius_px, grid.n_pads, step_deg)
    slopes = np.full(len(centres), np.nan)
    roughs = np.full(len(centres), np.nan)
    for n, (i, j) in enumerate(centres):
        rr, cc = i + disk[:, 0], j + disk[:, 1]
        if rr.min() < 0 or cc.min() < 0 or rr.max() >= z.shape[0] or cc.max() >= z.shape[1]:
            continue
        zs = z[rr, cc]
        if not np.isfinite(zs).all():
            continue
        # local metric coordinates: x east, y north, metres
        x = disk[:, 1] * gsd_m
        y = -disk[:, 0] * gsd_m
        if definition == "plane":
            g = np.column_stack([x, y, np.ones_like(x)])
            (p, q, c), *_ = np.linalg.lstsq(g, zs, rcond=None)
            normal = np.array([-p, -q, 1.0])
            cosb = 1.0 / np.linalg.norm(normal)
            slopes[n] = np.degrees(np.arccos(cosb))
            roughs[n] = np.max(np.abs(zs - (p * x + q * y + c))) * cosb
        else:
            worst_s, worst_r = 0.0, 0.0
            for k in range(lay.offsets.shape[0]):
                pts = []
                for dy, dx in lay.offsets[k]:
                    hp = z[i + dy + pad_disk[:, 0], j + dx + pad_disk[:, 1]].max()
                    pts.append((dx * gsd_m, -dy * gsd_m, hp))
                facets = _upper_facets(np.array(pts))
                if definition != "pads-v2":
                    facets = facets[:1]  # pads-v1: the steepest tied facet only
                for p, q, c in facets:
                    cosb = 1.0 / np.sqrt(1 + p * p + q * q)
                    worst_s = max(worst_s, float(np.degrees(np.arccos(cosb))))
                    worst_r = max(worst_r, float(np.max(zs - (p * x + q * y + c)) * cosb))
            slopes[n], roughs[n] = worst_s, worst_r
    return slopes, roughs


def _upper_facets(pts: NDArray[np.float64]) -> list[tuple[float, float, float]]:
    """Planes z = p x + q y + c of the upper-hull facets above (0, 0), steepest first: one,
    or two or more tied ones when (0, 0) lies on a hull edge (within 1e-9 m)."""
    try:
        hull = ConvexHull(pts)
    except QhullError:  # coplanar contacts: the plane through all of them
        g = np.column_stack([pts[:, 0], pts[:, 1], np.ones(len(pts))])
        (p, q, c), *_ = np.linalg.lstsq(g, pts[:, 2], rcond=None)
        return [(float(p), float(q), float(c))]
    found: list[tuple[float, float, float]] = []
    for (a, b, cz, d), simplex in zip(hull.equations, hull.simplices, strict=True):
        if cz <= 1e-12:  # not an upward facet
            continue
        if _contains(pts[simplex][:, :2]):
            found.append((-a / cz, -b / cz, -d / cz))
    if not found:
        raise RuntimeError("no upper hull facet above the centre")
    top = max(c for _, _, c in found)
    tied = [f for f in found if f[2] >= top - 1e-9]
    return sorted(tied, key=lambda f: -(f[0] ** 2 + f[1] ** 2))


def _contains(tri: NDArray[np.float64]) -> bool:
    (x0, y0), (x1, y1), (x2, y2) = tri
    d1 = (x1 - x0) * (-y0) - (y1 - y0) * (-x0)
    d2 = (x2 - x1) * (-y1) - (y2 - y1) * (-x1)
    d3 = (x0 - x2) * (-y2) - (y0 - y2) * (-x2)
    eps = 1e-9
    return not ((d1 < -eps or d2 < -eps or d3 < -eps) and (d1 > eps or d2 > eps or d3 > eps))
