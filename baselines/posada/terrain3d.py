"""From the 3D branch's point cloud to terrain: a gridded DEM, slope and roughness maps, and
the thesis' plane fit per candidate site (Posada 2020 sec. 2.2.8, eqs. 2.9-2.14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from hdabench.model.landers import LanderProfile
from hdabench.truth.compute import compute_truth

# the origin of each site's plane fit lies this far below the site (m): eq. 2.9 fits
# a x + b y + c z = 1, which cannot hold a plane through the origin
PLANE_DATUM_M = 100.0
HOLE_FILL_M = 0.3  # holes in the DEM this wide (Gaussian sigma) are filled for the hazard maps
PRIOR_NEIGHBOURS = 12
PRIOR_OUTLIER_M = 1.0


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
    sigma_m: float,
    min_support: float,
    weights: NDArray[np.float64] | None = None,
) -> NDArray[np.float32]:
    """The cloud as an elevation map on the scene grid by first-order normalised convolution
    (Knutsson & Westin 1993): at every cell, the Gaussian-weighted (``sigma_m``) least-squares
    plane through the nearby points, evaluated at the cell centre. A noisy point cloud is
    averaged rather than interpolated, and the local plane keeps slopes unbiased where the
    points lie unevenly. ``weights`` (one per point, e.g. from its triangulation angle)
    multiply the kernel. NaN where fewer than ``min_support`` points lie within about
    ``sigma_m`` (the kernel mass in units of its peak) or the local fit is degenerate."""
    out = np.full(shape, np.nan, np.float32)
    if len(points) < 3:
        return out
    r, c = map_to_grid(points[:, 0], points[:, 1], transform)
    ri, ci = np.rint(r).astype(np.int64), np.rint(c).astype(np.int64)
    inside = (ri >= 0) & (ri < shape[0]) & (ci >= 0) & (ci < shape[1])
    if inside.sum() < 3:
        return out
    w = np.ones(len(points)) if weights is None else np.asarray(weights, np.float64)
    ri, ci, r, c, z, w = ri[inside], ci[inside], r[inside], c[inside], points[inside, 2], w[inside]
    z0 = float(np.median(z))
    dr, dc, dz = r - ri, c - ci, z - z0  # point offsets from their cell centre (px) and a datum (m)
    flat = ri * shape[1] + ci
    size = shape[0] * shape[1]
    sig_px = sigma_m / gsd_m

    def blur(values: NDArray[np.float64]) -> NDArray[np.float64]:
        img = np.bincount(flat, weights=values, minlength=size).reshape(shape)
        return np.asarray(cv2.GaussianBlur(img, (0, 0), sig_px, borderType=cv2.BORDER_CONSTANT), np.float64)

    # cell (R, C) sees a point at (ri + dr, ci + dc) at local offsets u = ri + dr - R, v = ...;
    # with the kernel g(ri - R, ci - C): sum g w u = blur(w (ri+dr)) - R blur(w), and so on
    R, C = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    pr, pc = ri + dr, ci + dc
    m0 = blur(w)
    count = blur(np.ones_like(w)) * (2 * np.pi * sig_px**2)  # points within ~sigma
    mr, mc = blur(w * pr) - R * m0, blur(w * pc) - C * m0
    mrr = blur(w * pr * pr) - 2 * R * blur(w * pr) + R * R * m0
    mcc = blur(w * pc * pc) - 2 * C * blur(w * pc) + C * C * m0
    mrc = blur(w * pr * pc) - R * blur(w * pc) - C * blur(w * pr) + R * C * m0
    mz = blur(w * dz)
    mrz, mcz = blur(w * pr * dz) - R * mz, blur(w * pc * dz) - C * mz
    A = np.stack([np.stack([m0, mr, mc], -1), np.stack([mr, mrr, mrc], -1), np.stack([mc, mrc, mcc], -1)], -2)
    b = np.stack([mz, mrz, mcz], -1)
    ok = (count >= min_support) & (m0 > 0)
    det = np.linalg.det(A[ok])
    scale = m0[ok] ** 3 * sig_px**4
    good = np.abs(det) > 1e-6 * scale
    idx = np.flatnonzero(ok.ravel())[good]
    sol = np.linalg.solve(A[ok][good], b[ok][good][..., None])[..., 0]
    out.ravel()[idx] = (sol[:, 0] + z0).astype(np.float32)
    return out


def prior_surface(
    points: NDArray[np.float64],
    transform: tuple[float, ...],
    shape: tuple[int, int],
    gsd_m: float,
    sigma_m: float,
) -> NDArray[np.float32] | None:
    """A smooth surface through the cloud with no holes (the plane sweep's search centre):
    the cloud gridded at a wide ``sigma_m`` on a grid of ``sigma_m / 4`` cells, holes filled
    from the nearest gridded cell, resampled to the scene grid; None when the cloud holds no
    point over the grid. Points more than ``PRIOR_OUTLIER_M`` from the median height of
    their ``PRIOR_NEIGHBOURS`` nearest neighbours are left out first: one wrong point where
    the cloud is thin would otherwise move the search window off the ground."""
    if len(points) > PRIOR_NEIGHBOURS:
        _, nb = cKDTree(points[:, :2]).query(points[:, :2], PRIOR_NEIGHBOURS + 1)
        local = np.median(points[nb[:, 1:], 2], axis=1)
        points = points[np.abs(points[:, 2] - local) <= PRIOR_OUTLIER_M]
    f = max(1, int(sigma_m / 4 / gsd_m))
    a, b, c, d, e, g = transform
    coarse_t = (a * f, b * f, c, d * f, e * f, g)
    coarse_shape = (math.ceil(shape[0] / f), math.ceil(shape[1] / f))
    dem = grid_dem(points, coarse_t, coarse_shape, gsd_m * f, sigma_m, 1.0)
    holes = ~np.isfinite(dem)
    if holes.all():
        return None
    if holes.any():
        _, (ri, ci) = distance_transform_edt(holes, return_indices=True)
        dem = dem[ri, ci]
    return upsample_cells(dem.astype(np.float32), f, shape)


def upsample_cells(a: NDArray[np.float32], f: int, shape: tuple[int, ...]) -> NDArray[np.float32]:
    """A grid of f x f-pixel cells (cell (R, C) centred on pixel (f R + (f - 1) / 2, ...)) to
    the scene grid, bilinear between cell centres; NaN spreads to the pixels it touches."""
    if f == 1:
        return a[: shape[0], : shape[1]]
    rr = ((np.arange(shape[0]) - (f - 1) / 2.0) / f).astype(np.float32)
    cc = ((np.arange(shape[1]) - (f - 1) / 2.0) / f).astype(np.float32)
    mr, mc = np.meshgrid(rr, cc, indexing="ij")
    out = cv2.remap(a, mc, mr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(out, np.float32)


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


def dem_points(dem: NDArray[np.float32], transform: tuple[float, ...], step: int) -> NDArray[np.float64]:
    """The reconstructed cells of a DEM, every ``step``-th row and column, as map points (N x 3)."""
    r, c = np.nonzero(np.isfinite(dem[::step, ::step]))
    r, c = r * step, c * step
    x, y = grid_to_map(r.astype(np.float64), c.astype(np.float64), transform)
    return np.c_[x, y, dem[r, c].astype(np.float64)]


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


def fill_small_holes(dem: NDArray[np.float32], sigma_px: float) -> NDArray[np.float32]:
    """The DEM with holes of about ``sigma_px`` filled by normalised convolution (a Gaussian
    average of the cells around); larger holes stay NaN. Only the hazard maps use it: a
    single missing cell would otherwise void every footprint over it."""
    ok = np.isfinite(dem)
    if ok.all() or not ok.any():
        return dem
    w = cv2.GaussianBlur(ok.astype(np.float32), (0, 0), sigma_px)
    v = cv2.GaussianBlur(np.where(ok, dem, 0.0).astype(np.float32), (0, 0), sigma_px)
    fill = (~ok) & (w > 0.25)
    out = dem.copy()
    out[fill] = v[fill] / w[fill]
    return out


def hazard_score(
    dem: NDArray[np.float32], gsd_m: float, lander: LanderProfile
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """Slope and roughness of the lander footprint at every centre of the reconstructed DEM
    (hdabench's ``plane`` footprint definition, the least-squares plane of eq. 2.9 over the
    footprint cells) and a 3D safety score: 1 - 0.5 x max(slope / limit, roughness / limit),
    clipped to [0, 1], so 0.5 at the lander's limit; NaN where the footprint is not
    fully reconstructed."""
    tm = compute_truth(fill_small_holes(dem, HOLE_FILL_M / gsd_m), gsd_m, lander, definition="plane")
    ratio = np.maximum(tm.slope_deg / lander.max_slope_deg, tm.roughness_m / lander.max_roughness_m)
    score = np.clip(1.0 - 0.5 * ratio, 0.0, 1.0).astype(np.float32)
    score[~tm.valid] = np.nan
    return tm.slope_deg, tm.roughness_m, score
