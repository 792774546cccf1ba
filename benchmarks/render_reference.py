"""The perspective renderer's per-pixel work as 0.1 computed it, in NumPy: the reference
that ``hdabench.render.shading`` must equal bit for bit (tests/test_perspective.py) and the
"before" that ``bench_descent.py`` times in the same run. The ray casts are the package's."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hdabench.render.camera import PinholeCamera, pixel_rays
from hdabench.render.perspective import SHADOW_EPS_M, Frame, TerrainScene
from hdabench.render.photometry import dot3, lunar_lambert, sun_vector
from hdabench.util import fixedmath as fm


def _bilinear(
    grid: NDArray[np.floating], r: NDArray[np.float64], c: NDArray[np.float64]
) -> NDArray[np.float64]:
    rows, cols = grid.shape[:2]
    r0 = np.clip(np.floor(r).astype(np.int64), 0, rows - 2)
    c0 = np.clip(np.floor(c).astype(np.int64), 0, cols - 2)
    fr = np.clip(r - r0, 0.0, 1.0)
    fc = np.clip(c - c0, 0.0, 1.0)
    if grid.ndim == 3:
        fr, fc = fr[:, None], fc[:, None]
    top = grid[r0, c0] * (1 - fc) + grid[r0, c0 + 1] * fc
    bot = grid[r0 + 1, c0] * (1 - fc) + grid[r0 + 1, c0 + 1] * fc
    return np.asarray(top * (1 - fr) + bot * fr, dtype=np.float64)


def surface(
    scene: TerrainScene, x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit normals (n, 3) and albedo (n,) at map points, from the finest grid holding each."""
    n = np.zeros((x.size, 3))
    n[:, 2] = 1.0
    alb = np.zeros(x.size)
    todo = np.ones(x.size, bool)
    for g, normals in zip(scene.grids, scene.normals, strict=False):
        sel = todo & g.contains(x, y)
        if sel.any():
            r = (g.y0_m - y[sel]) / g.gsd_m
            c = (x[sel] - g.x0_m) / g.gsd_m
            nn = _bilinear(normals, r, c)
            n[sel] = nn / np.linalg.norm(nn, axis=1, keepdims=True)
            alb[sel] = _bilinear(np.asarray(g.albedo), r, c)
            todo &= ~sel
    return n, alb


def render_radiance(
    scene: TerrainScene,
    cam: PinholeCamera,
    R: NDArray[np.floating],
    t: NDArray[np.floating],
    incidence_deg: float,
    azimuth_deg: float,
) -> Frame:
    """I/F seen by camera ``cam`` at pose (R, t) under the sun, cast shadows black, sky black."""
    origin, dirs = pixel_rays(cam, R, t)
    d = dirs.reshape(-1, 3)
    o = np.broadcast_to(origin, d.shape)
    dist = scene.cast(o, d)
    hit = np.isfinite(dist)
    p = o[hit] + d[hit] * dist[hit, None]
    normals, albedo = surface(scene, p[:, 0], p[:, 1])
    s = sun_vector(incidence_deg, azimuth_deg)
    start = p + normals * SHADOW_EPS_M
    shadowed = scene.occluded(start, np.broadcast_to(s, start.shape))
    mu0 = np.clip(dot3(normals, s), 0.0, None)
    view = -d[hit]
    mu = np.clip(np.einsum("ij,ij->i", normals, view), 1e-6, None)
    phase = np.degrees(fm.arccos(np.clip(dot3(view, s), -1.0, 1.0)))
    radiance = np.zeros(d.shape[0])
    radiance[hit] = np.where(shadowed, 0.0, lunar_lambert(mu0, mu, phase, albedo))
    shadow = np.zeros(d.shape[0], bool)
    shadow[hit] = shadowed
    rng_m = np.full(d.shape[0], np.nan)
    rng_m[hit] = dist[hit]
    shape = (cam.height, cam.width)
    return Frame(
        radiance_if=radiance.reshape(shape).astype(np.float32),
        shadow=shadow.reshape(shape),
        missed=~hit.reshape(shape),
        range_m=rng_m.reshape(shape).astype(np.float32),
    )
