"""From the 3D branch's point cloud to terrain: a gridded DEM, slope and roughness maps, and
the thesis' plane fit per candidate site (Posada 2020 sec. 2.2.8, eqs. 2.9-2.14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import LinearNDInterpolator
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from hdabench.landers import LanderProfile
from hdabench.truth.compute import compute_truth

# the origin of each site's plane fit lies this far below the site (m): eq. 2.9 fits
# a x + b y + c z = 1, which cannot hold a plane through the origin
PLANE_DATUM_M = 100.0


def map_to_grid(
    x: NDArray[np.float64], y: NDArray[np.float64], transform: tuple[float, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Map coordinates (m) to fractional (row, col) of pixel centres on the scene grid
    (``transform`` in affine order a, b, c, d, e, f: x = a col + b row + c at the pixel corner)."""
    a, b, c, d, e, f = transform
    det = a * e - b * d
    col = (e * (x - c) - b * (y - f)) / det - 0.5
    row = (-d * (x - c) + a * (y - f)) / det - 0.5
    return row, col


def grid_to_map(
    row: NDArray[np.float64], col: NDArray[np.float64], transform: tuple[float, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixel-centre (row, col) to map coordinates (m)."""
    a, b, c, d, e, f = transform
    return a * (col + 0.5) + b * (row + 0.5) + c, d * (col + 0.5) + e * (row + 0.5) + f


def grid_dem(
    points: NDArray[np.float64],
    transform: tuple[float, ...],
    shape: tuple[int, int],
    gsd_m: float,
    max_gap_m: float,
) -> NDArray[np.float32]:
    """The cloud as an elevation map on the scene grid: linear interpolation over the
    Delaunay triangulation of the points (scipy), NaN where no point lies within
    ``max_gap_m`` or outside the cloud's hull."""
    out = np.full(shape, np.nan, np.float32)
    if len(points) < 3:
        return out
    r, c = map_to_grid(points[:, 0], points[:, 1], transform)
    inside = (r > -1) & (r < shape[0]) & (c > -1) & (c < shape[1])
    margin = max_gap_m / gsd_m + 1
    near = (r > -margin) & (r < shape[0] + margin) & (c > -margin) & (c < shape[1] + margin)
    if inside.sum() < 3:
        return out
    seen = np.zeros(shape, bool)
    seen[
        np.clip(np.rint(r[inside]), 0, shape[0] - 1).astype(int),
        np.clip(np.rint(c[inside]), 0, shape[1] - 1).astype(int),
    ] = True
    dist_m = distance_transform_edt(~seen) * gsd_m
    want = dist_m <= max_gap_m
    try:
        interp = LinearNDInterpolator(np.c_[r[near], c[near]], points[near, 2])
    except Exception:  # degenerate (collinear) cloud: nothing to interpolate
        return out
    rr, cc = np.nonzero(want)
    out[rr, cc] = interp(rr, cc).astype(np.float32)
    return out


@dataclass(frozen=True)
class PlaneFit:
    """The thesis' plane fit over the points of one footprint: slope (deg, eqs. 2.11-2.13),
    roughness (the largest point-to-plane distance, eq. 2.14, m) and the point count."""

    slope_deg: float
    roughness_m: float
    n_points: int


def plane_fit(points: NDArray[np.float64]) -> PlaneFit:
    """Least-squares plane a x + b y + c z = 1 (eqs. 2.9-2.10: p = (G^T G)^-1 G^T d, d = 1),
    in coordinates about the points' centroid with the origin ``PLANE_DATUM_M`` below;
    slope = the angle between the plane normal and gravity (eq. 2.12, folded to <= 90 deg,
    eq. 2.13); roughness = max_k |a x_k + b y_k + c z_k - 1| / |(a, b, c)| (eq. 2.14)."""
    n = len(points)
    if n < 3:
        return PlaneFit(float("nan"), float("nan"), n)
    g = points - points.mean(axis=0)
    g[:, 2] += PLANE_DATUM_M
    p, *_ = np.linalg.lstsq(g, np.ones(n), rcond=None)
    norm = float(np.linalg.norm(p))
    if not norm > 0:
        return PlaneFit(float("nan"), float("nan"), n)
    beta = math.degrees(math.acos(min(1.0, abs(p[2]) / norm)))
    beta = 180.0 - beta if beta > 90.0 else beta
    rough = float(np.max(np.abs(g @ p - 1.0)) / norm)
    return PlaneFit(beta, rough, n)


class SitePlanes:
    """Plane fits of the cloud's points within a lander footprint of given centres."""

    def __init__(self, points: NDArray[np.float64], transform: tuple[float, ...]) -> None:
        self.points = points
        self.transform = transform
        self.tree = cKDTree(points[:, :2]) if len(points) else None

    def at(self, row: float, col: float, radius_m: float, min_points: int) -> PlaneFit | None:
        """The fit at a grid centre, or None with fewer than ``min_points`` points."""
        if self.tree is None:
            return None
        x, y = grid_to_map(np.array([row], float), np.array([col], float), self.transform)
        idx = self.tree.query_ball_point([float(x[0]), float(y[0])], radius_m)
        if len(idx) < min_points:
            return None
        return plane_fit(self.points[idx])


def hazard_score(
    dem: NDArray[np.float32], gsd_m: float, lander: LanderProfile
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """Slope and roughness of the lander footprint at every centre of the reconstructed DEM
    (hdabench's ``plane`` footprint definition, the least-squares plane of eq. 2.9 over the
    footprint cells) and a 3D safety score: 1 - 0.5 x max(slope / limit, roughness / limit),
    clipped to [0, 1], so 0.5 at the lander's limit; NaN where the footprint is not
    fully reconstructed."""
    tm = compute_truth(dem, gsd_m, lander, definition="plane")
    ratio = np.maximum(tm.slope_deg / lander.max_slope_deg, tm.roughness_m / lander.max_roughness_m)
    score = np.clip(1.0 - 0.5 * ratio, 0.0, 1.0).astype(np.float32)
    score[~tm.valid] = np.nan
    return tm.slope_deg, tm.roughness_m, score
