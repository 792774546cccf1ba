"""The perspective flash-lidar model (profiles with ``model = "perspective"``): beams cast
from one sensor position onto the terrain mesh with open3d's ``RaycastingScene`` (Embree).

Geometry. The sensor sits at slant range ``altitude_m`` from the scene centre (at the
DEM's median height), ``off_nadir_deg`` off the vertical towards ``view_azimuth_deg`` (the
sun's side, as in the parallel model), and points at that centre. Its beams are spaced
``ifov_mrad`` in angle (a pinhole array of focal length 1 / IFOV pixels: the detector
array stepped over the area from one position), as many as cover the scene; ``ifov_mrad``
0 spaces them one grid post apart at the centre. Each beam's return is the first terrain
hit, so occlusion, the foreshortening of slopes facing away, and post spacing that grows
with range all come from the geometry, not from a rule.

Measurement. Each range gets Gaussian noise ``range_sigma_m`` along its beam; a random
``dropout_fraction`` of beams, beams that miss the terrain, and hits on no-data cells
return nothing. The point cloud is gridded the way a hazard-detection processor grids a
range image: neighbouring returns are joined into triangles in image order (a triangle
with an edge longer than ``MAX_EDGE_POSTS`` beam spacings at its range spans an occlusion
gap and is left out), and the scene grid's cells take the height of that surface straight
below them (a vertical ray cast onto it); a cell under no triangle is NaN.

References: the flash-lidar hazard-detection geometry of ALHAT (Amzajerdian et al. 2011,
SPIE 8192; Epp et al. 2013); range-image triangulation with edge-length pruning is the
usual way such processors build a DEM (e.g. Johnson et al. 2002, "Lidar-based hazard
avoidance for safe landing on Mars", J. Guid. Control Dyn. 25(6)).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hdabench.lidar.profile import MODEL_VERSIONS, LidarProfile
from hdabench.render.camera import PinholeCamera, look_at, pixel_rays, project
from hdabench.render.perspective import HeightGrid, TerrainScene, as_tensor
from hdabench.util.errors import InputError

VERSION = MODEL_VERSIONS["perspective"]
MAX_EDGE_POSTS = 4.0  # a gridding triangle longer than this many beam spacings spans a gap
MAX_BEAMS = 25_000_000  # a profile that needs more beams than this for one scene is refused


def sensor_pose(
    dem_m: NDArray[np.floating], gsd_m: float, profile: LidarProfile, view_azimuth_deg: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The sensor's pose (R, t; x_cam = R X + t) in the grid's frame: x east, y north, z up (m),
    pixel (r, c) centred at (c gsd, -r gsd)."""
    h, w = dem_m.shape
    z0 = float(np.nanmedian(dem_m)) if np.isfinite(dem_m).any() else 0.0
    target = np.array([(w - 1) / 2.0 * gsd_m, -(h - 1) / 2.0 * gsd_m, z0])
    off, az = math.radians(profile.off_nadir_deg), math.radians(view_azimuth_deg)
    towards = np.array([math.sin(off) * math.sin(az), math.sin(off) * math.cos(az), math.cos(off)])
    centre = target + profile.altitude_m * towards
    # image "up" towards the far side of the scene (north when looking straight down)
    up = (0.0, 1.0, 0.0) if profile.off_nadir_deg < 1e-6 else (-towards[0], -towards[1], 0.0)
    return look_at(centre, target, up=up)


def _beam_camera(
    dem_m: NDArray[np.floating], gsd_m: float, profile: LidarProfile, R: NDArray[np.float64],
    t: NDArray[np.float64],
) -> PinholeCamera:  # fmt: skip
    """The beam array (one pixel per beam) that covers the whole scene from the pose."""
    ifov = profile.ifov_mrad * 1e-3 or gsd_m / profile.altitude_m
    f = 1.0 / ifov
    h, w = dem_m.shape
    zs = dem_m[np.isfinite(dem_m)]
    lo, hi = (float(zs.min()), float(zs.max())) if zs.size else (0.0, 0.0)
    xs, ys = np.array([0.0, (w - 1) * gsd_m]), np.array([0.0, -(h - 1) * gsd_m])
    corners = np.array([[x, y, z] for x in xs for y in ys for z in (lo, hi)])
    uv, depth = project(PinholeCamera(1, 1, f, f, 0.0, 0.0), R, t, corners)
    if not (depth > 0).all():
        raise InputError(f"lidar profile {profile.name!r}: the sensor is not above the whole scene")
    u0, v0 = np.floor(uv.min(axis=0)) - 1.0
    u1, v1 = np.ceil(uv.max(axis=0)) + 1.0
    width, height = int(u1 - u0), int(v1 - v0)
    if width * height > MAX_BEAMS:
        raise InputError(
            f"lidar profile {profile.name!r}: {width} x {height} beams to cover the scene "
            f"(more than {MAX_BEAMS:,}); use a larger ifov_mrad"
        )
    return PinholeCamera(width, height, f, f, -u0, -v0)


def cast_dem(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    profile: LidarProfile,
    view_azimuth_deg: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """The lidar DEM of the truth ``dem_m`` (m, NaN = no data) on the same grid (module docstring)."""
    z = np.asarray(dem_m, np.float64)
    nodata = ~np.isfinite(z)
    filled = np.where(nodata, np.nanmedian(z) if (~nodata).any() else 0.0, z)
    R, t = sensor_pose(z, gsd_m, profile, view_azimuth_deg)
    cam = _beam_camera(z, gsd_m, profile, R, t)
    terrain = TerrainScene([HeightGrid(filled, np.zeros_like(filled), 0.0, 0.0, gsd_m)])
    origin, dirs = pixel_rays(cam, R, t)
    d = dirs.reshape(-1, 3)
    dist = terrain.cast(np.broadcast_to(origin, d.shape), d)
    got = np.isfinite(dist)
    hit = origin + d * np.where(got, dist, 0.0)[:, None]
    r = np.rint(-hit[:, 1] / gsd_m).astype(np.int64)
    c = np.rint(hit[:, 0] / gsd_m).astype(np.int64)
    inside = got & (r >= 0) & (c >= 0) & (r < z.shape[0]) & (c < z.shape[1])
    got &= inside
    got[inside] &= ~nodata[r[inside], c[inside]]
    if profile.range_sigma_m > 0:
        dist = dist + rng.normal(0.0, profile.range_sigma_m, dist.shape)
    if profile.dropout_fraction > 0:
        got &= rng.random(dist.shape) >= profile.dropout_fraction
    points = origin + d * np.where(got, dist, 0.0)[:, None]
    spacing = np.where(got, dist, 0.0) / cam.fx  # beam spacing at each return's range (m)
    return _grid(points, got, spacing, cam.height, cam.width, z.shape, gsd_m)


def _grid(
    points: NDArray[np.float64], got: NDArray[np.bool_], spacing: NDArray[np.float64], rows: int,
    cols: int, shape: tuple[int, int], gsd_m: float,
) -> NDArray[np.float32]:  # fmt: skip
    """The returns' surface (triangles in image order, gaps left out) sampled straight below
    every grid cell centre; NaN where no triangle lies above or below a cell."""
    import open3d as o3d

    P = points.reshape(rows, cols, 3)
    ok = got.reshape(rows, cols)
    lim = MAX_EDGE_POSTS * spacing.reshape(rows, cols)

    def short(d: NDArray[np.float64], limit: NDArray[np.float64]) -> NDArray[np.bool_]:
        return np.asarray(np.einsum("...k,...k->...", d, d) <= limit**2)

    # quad (i, j)-(i, j+1)-(i+1, j)-(i+1, j+1) = corners a, b, c, e; triangles (a, c, b), (b, c, e)
    lim_q = np.maximum(np.maximum(lim[:-1, :-1], lim[:-1, 1:]), np.maximum(lim[1:, :-1], lim[1:, 1:]))
    top = short(P[:-1, 1:] - P[:-1, :-1], lim_q)  # a-b
    bottom = short(P[1:, 1:] - P[1:, :-1], lim_q)  # c-e
    left = short(P[1:, :-1] - P[:-1, :-1], lim_q)  # a-c
    right = short(P[1:, 1:] - P[:-1, 1:], lim_q)  # b-e
    diag = short(P[1:, :-1] - P[:-1, 1:], lim_q)  # b-c
    keep_1 = (ok[:-1, :-1] & ok[1:, :-1] & ok[:-1, 1:] & top & left & diag).ravel()
    keep_2 = (ok[:-1, 1:] & ok[1:, :-1] & ok[1:, 1:] & bottom & right & diag).ravel()
    idx = np.arange(rows * cols, dtype=np.uint32).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, e = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    tris = np.concatenate([np.stack([a[keep_1], c[keep_1], b[keep_1]], 1),
                           np.stack([b[keep_2], c[keep_2], e[keep_2]], 1)])  # fmt: skip
    h, w = shape
    out = np.full(h * w, np.nan)
    if len(tris):
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(as_tensor(points.astype(np.float32)), as_tensor(tris))
        z_top = float(points[got, 2].max()) + 10.0
        rr, cc = np.mgrid[0:h, 0:w]
        rays = np.zeros((h * w, 6), np.float32)
        rays[:, 0], rays[:, 1], rays[:, 2], rays[:, 5] = cc.ravel() * gsd_m, -rr.ravel() * gsd_m, z_top, -1.0
        t_hit = np.asarray(scene.cast_rays(as_tensor(rays), nthreads=0)["t_hit"].numpy(), np.float64)
        out = z_top - t_hit  # inf (a miss) -> -inf
        out[~np.isfinite(out)] = np.nan
    return out.reshape(h, w).astype(np.float32)
