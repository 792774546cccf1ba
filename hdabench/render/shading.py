"""The per-pixel work of a perspective frame besides its two ray casts, compiled with numba.

Each kernel computes, element by element and in the same order of operations, what the
NumPy expressions of ``perspective`` 0.1 computed (no ``fastmath``, so no contraction
into fused multiply-adds and no reordering): the bits of a frame are unchanged
(``tests/test_perspective.py`` compares them with the NumPy path, which
``benchmarks/render_reference.py`` keeps). What changes is the time: 0.1's NumPy path
spent about as long gathering, interpolating and shading as the ray casts took, in
temporary arrays of a million rows (issue 27).

* :func:`ray_directions`: ``camera.rays_through`` at the pixel centres;
* :func:`hit_points`: ``origin + dir * t`` of the rays that hit;
* :func:`grid_surface`: one height grid's bilinear normals (renormalised) and albedo at
  the hits it holds (``perspective.TerrainScene.surface``);
* :func:`finish_frame`: the lunar-Lambert I/F of the lit hits (McEwen 1991;
  ``photometry.lunar_lambert``), black where the shadow ray hit terrain, and the frame's
  shadow and range layers, written straight into the frame's arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

_DEG = 180.0 / math.pi  # numpy's rad2deg factor


@njit(cache=True, parallel=True)
def _rays(width, height, cx, cy, fx, fy, R, origin, out, rays):  # type: ignore[no-untyped-def]
    for r in prange(height):
        v = (r + 0.5 - cy) / fy
        for c in range(width):
            u = (c + 0.5 - cx) / fx
            k = r * width + c
            for j in range(3):
                out[k, j] = (u * R[0, j] + v * R[1, j]) + 1.0 * R[2, j]
            n = math.sqrt((out[k, 0] * out[k, 0] + out[k, 1] * out[k, 1]) + out[k, 2] * out[k, 2])
            for j in range(3):
                out[k, j] = out[k, j] / n
                rays[k, j] = np.float32(origin[j])
                rays[k, 3 + j] = np.float32(out[k, j])


def ray_directions(
    width: int, height: int, cx: float, cy: float, fx: float, fy: float, R: NDArray[np.floating],
    origin: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float32]]:  # fmt: skip
    """Unit world directions (height * width, 3) of the rays through the pixel centres, row-major
    (COLMAP convention: pixel (c, r) is centred at (c + 0.5, r + 0.5)); world = R.T @ camera.
    Also the same rays from ``origin`` as open3d casts them ((n, 6) float32)."""
    out = np.empty((height * width, 3), np.float64)
    rays = np.empty((height * width, 6), np.float32)
    _rays(
        int(width), int(height), float(cx), float(cy), float(fx), float(fy), np.asarray(R, np.float64),
        np.asarray(origin, np.float64), out, rays,
    )  # fmt: skip
    return out, rays


@njit(cache=True, parallel=True)
def _shadow_rays(p, normals, eps, s, rays):  # type: ignore[no-untyped-def]
    for i in prange(p.shape[0]):
        for j in range(3):
            rays[i, j] = np.float32(p[i, j] + normals[i, j] * eps)
            rays[i, 3 + j] = np.float32(s[j])


def shadow_rays(
    p: NDArray[np.float64], normals: NDArray[np.float64], eps_m: float, sun: NDArray[np.float64]
) -> NDArray[np.float32]:
    """Rays towards the sun from ``eps_m`` off the surface along its normal, (n, 6) float32."""
    rays = np.empty((p.shape[0], 6), np.float32)
    _shadow_rays(p, normals, float(eps_m), np.asarray(sun, np.float64), rays)
    return rays


@njit(cache=True, parallel=True)
def _points(origin, dirs, t, idx, out):  # type: ignore[no-untyped-def]
    for i in prange(idx.size):
        k = idx[i]
        for j in range(3):
            out[i, j] = origin[j] + dirs[k, j] * t[k]


def hit_points(
    origin: NDArray[np.float64], dirs: NDArray[np.float64], t: NDArray[np.float64], idx: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Map points (n, 3) ``origin + dirs[idx] * t[idx]`` of the rays ``idx``."""
    out = np.empty((idx.size, 3), np.float64)
    _points(np.asarray(origin, np.float64), dirs, t, idx, out)
    return out


@njit(cache=True, parallel=True)
def _surface(x, y, x0, y0, gsd, normals, albedo, todo, n_out, a_out):  # type: ignore[no-untyped-def]
    rows, cols = albedo.shape
    for i in prange(x.size):
        if not todo[i]:
            continue
        c = (x[i] - x0) / gsd
        r = (y0 - y[i]) / gsd
        if not (c >= 0 and r >= 0 and c <= cols - 1 and r <= rows - 1):
            continue
        r0 = math.floor(r)  # np.clip(floor(r), 0, rows - 2)
        r0 = 0 if r0 < 0 else (rows - 2 if r0 > rows - 2 else r0)
        c0 = math.floor(c)
        c0 = 0 if c0 < 0 else (cols - 2 if c0 > cols - 2 else c0)
        fr = min(max(r - r0, 0.0), 1.0)
        fc = min(max(c - c0, 0.0), 1.0)
        for j in range(3):
            top = normals[r0, c0, j] * (1 - fc) + normals[r0, c0 + 1, j] * fc
            bot = normals[r0 + 1, c0, j] * (1 - fc) + normals[r0 + 1, c0 + 1, j] * fc
            n_out[i, j] = top * (1 - fr) + bot * fr
        n = math.sqrt((n_out[i, 0] * n_out[i, 0] + n_out[i, 1] * n_out[i, 1]) + n_out[i, 2] * n_out[i, 2])
        for j in range(3):
            n_out[i, j] = n_out[i, j] / n
        top = albedo[r0, c0] * (1 - fc) + albedo[r0, c0 + 1] * fc
        bot = albedo[r0 + 1, c0] * (1 - fc) + albedo[r0 + 1, c0 + 1] * fc
        a_out[i] = top * (1 - fr) + bot * fr
        todo[i] = False


def grid_surface(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    grid: tuple[float, float, float, NDArray[np.float64], NDArray[np.floating]],
    todo: NDArray[np.bool_],
    normals_out: NDArray[np.float64],
    albedo_out: NDArray[np.float64],
) -> None:
    """Where ``todo`` and the grid ``(x0_m, y0_m, gsd_m, normals, albedo)`` holds the map point
    (within its outer pixel centres): the bilinear normal, renormalised, and albedo, written
    into the outputs; those points leave ``todo``."""
    x0, y0, gsd, normals, albedo = grid
    _surface(x, y, float(x0), float(y0), float(gsd), normals, albedo, todo, normals_out, albedo_out)


@njit(cache=True, parallel=True)
def _finish(normals, dirs, idx, s, shadowed, albedo, dist, rad, shadow, rng):  # type: ignore[no-untyped-def]
    for k in prange(rad.size):
        rad[k] = 0.0
        shadow[k] = False
        rng[k] = np.nan
    for i in prange(idx.size):
        k = idx[i]
        rng[k] = np.float32(dist[k])
        if shadowed[i]:
            shadow[k] = True
            continue
        # mu: numpy's einsum("ij,ij->i") of three products sums them as (0 + 2) + 1; (-a) b = -(a b)
        dot = (normals[i, 0] * dirs[k, 0] + normals[i, 2] * dirs[k, 2]) + normals[i, 1] * dirs[k, 1]
        mu = max(-dot, 1e-6)
        mu0 = max((normals[i, 0] * s[0] + normals[i, 1] * s[1]) + normals[i, 2] * s[2], 0.0)
        cos_g = ((-dirs[k, 0]) * s[0] + (-dirs[k, 1]) * s[1]) + (-dirs[k, 2]) * s[2]
        a = math.acos(min(max(cos_g, -1.0), 1.0)) * _DEG
        lw = ((1.0 - 0.019 * a) + 0.242e-3 * (a * a)) - 1.46e-6 * math.pow(a, 3.0)
        rad[k] = np.float32(albedo[i] * ((2.0 * lw) * mu0 / (mu0 + mu) + (1.0 - lw) * mu0))


def finish_frame(
    normals: NDArray[np.float64],
    dirs: NDArray[np.float64],
    idx: NDArray[np.int64],
    sun: NDArray[np.float64],
    shadowed: NDArray[np.bool_],
    albedo: NDArray[np.float64],
    dist: NDArray[np.float64],
) -> tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.float32]]:
    """The frame's pixels (flat, one per ray): the lunar-Lambert I/F of the hits
    (``photometry.lunar_lambert`` with each ray's phase angle and emission cosine, clipped at
    1e-6), 0 where ``shadowed`` or missed; whether a hit is shadowed; its range (m, NaN where
    missed). ``dirs[idx]`` are the hits' rays, ``dist`` every ray's range."""
    n = dirs.shape[0]
    rad = np.empty(n, np.float32)
    shadow = np.empty(n, np.bool_)
    rng = np.empty(n, np.float32)
    _finish(normals, dirs, idx, np.asarray(sun, np.float64), shadowed, albedo, dist, rad, shadow, rng)
    return rad, shadow, rng
