"""The per-pixel work of a perspective frame besides its two ray casts, compiled with numba.

Each kernel computes, element by element and in the same order of operations, what the
NumPy expressions of ``perspective`` 0.1 computed (no ``fastmath``, so no contraction
into fused multiply-adds and no reordering): the bits of a frame are unchanged
(``tests/test_perspective.py`` compares them with the NumPy path, which
``benchmarks/render_reference.py`` keeps). What changes is the time: 0.1's NumPy path
spent about as long gathering, interpolating and shading as the ray casts took, in
temporary arrays of a million rows (issue 27).

* :func:`ray_directions`: ``camera.rays_through`` at the pixel centres;
* :func:`shade_hits`: in one pass over the frame, each hit's point, its surface, its ray
  towards the sun and its lunar-Lambert I/F (McEwen 1991; ``photometry.lunar_lambert``),
  written straight into the frame's arrays with its range;
* :func:`cast_shadows`: black where the sun ray hit terrain, and the shadow layer.

Doing the surface and the I/F in one pass, before the shadow cast, keeps no per-hit normal
or albedo array (64 bytes a pixel written and read again): 96 -> 85 ms of per-pixel work at
1024^2, against 272 ms of ray casts (a one-off comparison with the five-pass kernels of
ee225a3, 21 interleaved runs in one process; ``bench_descent.py`` prints the frame's ratio
to its casts, where this change is within the 2-core machine's noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from hdabench.util.errors import HdabenchError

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


@njit(cache=True, inline="always")  # inlined: a call would count references to four arrays per pixel
def _surface_at(geo, dims, normals, albedo, x, y):  # type: ignore[no-untyped-def]
    for g in range(geo.shape[0]):  # finest first: the first grid holding the point shades it
        x0, y0, gsd = geo[g, 0], geo[g, 1], geo[g, 2]
        rows, cols, off = dims[g, 0], dims[g, 1], dims[g, 2]
        c = (x - x0) / gsd
        r = (y0 - y) / gsd
        if not (c >= 0 and r >= 0 and c <= cols - 1 and r <= rows - 1):
            continue
        r0 = math.floor(r)  # np.clip(floor(r), 0, rows - 2)
        r0 = 0 if r0 < 0 else (rows - 2 if r0 > rows - 2 else r0)
        c0 = math.floor(c)
        c0 = 0 if c0 < 0 else (cols - 2 if c0 > cols - 2 else c0)
        fr = min(max(r - r0, 0.0), 1.0)
        fc = min(max(c - c0, 0.0), 1.0)
        k00 = off + r0 * cols + c0  # cell (r0, c0) of grid g, in the packed arrays
        k10 = k00 + cols
        top = normals[k00, 0] * (1 - fc) + normals[k00 + 1, 0] * fc
        bot = normals[k10, 0] * (1 - fc) + normals[k10 + 1, 0] * fc
        nx = top * (1 - fr) + bot * fr
        top = normals[k00, 1] * (1 - fc) + normals[k00 + 1, 1] * fc
        bot = normals[k10, 1] * (1 - fc) + normals[k10 + 1, 1] * fc
        ny = top * (1 - fr) + bot * fr
        top = normals[k00, 2] * (1 - fc) + normals[k00 + 1, 2] * fc
        bot = normals[k10, 2] * (1 - fc) + normals[k10 + 1, 2] * fc
        nz = top * (1 - fr) + bot * fr
        n = math.sqrt((nx * nx + ny * ny) + nz * nz)
        top = albedo[k00] * (1 - fc) + albedo[k00 + 1] * fc
        bot = albedo[k10] * (1 - fc) + albedo[k10 + 1] * fc
        return nx / n, ny / n, nz / n, top * (1 - fr) + bot * fr
    return 0.0, 0.0, 1.0, 0.0


@dataclass(frozen=True, eq=False)
class PackedGrids:
    """Height grids' shading layers packed for the kernels (finest first): per grid, ``geo``
    (x0_m, y0_m, gsd_m) and ``dims`` (rows, cols, offset of its first cell); every grid's
    cells, row-major one grid after another, in ``normals`` (cells, 3) and ``albedo``
    (cells,), float64 (a float32 albedo gives the same values as the promotion did)."""

    geo: NDArray[np.float64]
    dims: NDArray[np.int64]
    normals: NDArray[np.float64]
    albedo: NDArray[np.float64]

    @classmethod
    def pack(
        cls, grids: list[tuple[float, float, float, NDArray[np.floating], NDArray[np.floating]]]
    ) -> PackedGrids:
        """From ``(x0_m, y0_m, gsd_m, normals (rows, cols, 3), albedo (rows, cols))`` per grid."""
        for k, (*_, n, a) in enumerate(grids):
            if np.shape(n) != (*np.shape(a), 3) or np.ndim(a) != 2:
                raise HdabenchError(f"height grid {k}: albedo {np.shape(a)}, DEM {np.shape(n)[:2]}")
        sizes = [int(a.size) for *_, a in grids]
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        return cls(
            geo=np.array([g[:3] for g in grids], np.float64).reshape(-1, 3),
            dims=np.array(
                [(a.shape[0], a.shape[1], o) for (*_, a), o in zip(grids, offsets, strict=True)], np.int64
            ),
            normals=np.concatenate([np.asarray(n, np.float64).reshape(-1, 3) for _, _, _, n, _ in grids]),
            albedo=np.concatenate([np.asarray(a, np.float64).ravel() for *_, a in grids]),
        )

    def view(self, k: int) -> NDArray[np.float64]:
        """Grid ``k``'s normals (rows, cols, 3), a view into the packed array."""
        rows, cols, off = (int(v) for v in self.dims[k])
        return self.normals[off : off + rows * cols].reshape(rows, cols, 3)


@njit(cache=True)
def _slots(dist, slot):  # type: ignore[no-untyped-def]
    count = 0
    for k in range(dist.size):
        if math.isfinite(dist[k]):
            slot[k] = count
            count += 1
        else:
            slot[k] = -1
    return count


@njit(cache=True, inline="always")
def _lunar_lambert(nx, ny, nz, alb, dx, dy, dz, s):  # type: ignore[no-untyped-def]
    # mu: numpy's einsum("ij,ij->i") of three products sums them as (0 + 2) + 1; (-a) b = -(a b)
    mu = max(-((nx * dx + nz * dz) + ny * dy), 1e-6)
    mu0 = max((nx * s[0] + ny * s[1]) + nz * s[2], 0.0)
    cos_g = ((-dx) * s[0] + (-dy) * s[1]) + (-dz) * s[2]
    a = math.acos(min(max(cos_g, -1.0), 1.0)) * _DEG
    lw = ((1.0 - 0.019 * a) + 0.242e-3 * (a * a)) - 1.46e-6 * math.pow(a, 3.0)
    return np.float32(alb * ((2.0 * lw) * mu0 / (mu0 + mu) + (1.0 - lw) * mu0))


@njit(cache=True, parallel=True)
def _shade(origin, dirs, dist, slot, width, geo, dims, normals, albedo, eps, s, rays, rad, shadow, rng):  # type: ignore[no-untyped-def]
    for r in prange(dist.size // width):
        for k in range(r * width, (r + 1) * width):
            i = slot[k]
            shadow[k] = False
            if i < 0:
                rad[k], rng[k] = 0.0, np.nan
                continue
            t = dist[k]
            rng[k] = np.float32(t)
            dx, dy, dz = dirs[k, 0], dirs[k, 1], dirs[k, 2]
            px, py, pz = origin[0] + dx * t, origin[1] + dy * t, origin[2] + dz * t  # the hit point
            nx, ny, nz, alb = _surface_at(geo, dims, normals, albedo, px, py)
            rays[i, 0] = np.float32(px + nx * eps)  # towards the sun, eps off the surface
            rays[i, 1] = np.float32(py + ny * eps)
            rays[i, 2] = np.float32(pz + nz * eps)
            for j in range(3):
                rays[i, 3 + j] = np.float32(s[j])
            rad[k] = _lunar_lambert(nx, ny, nz, alb, dx, dy, dz, s)


def shade_hits(
    origin: NDArray[np.float64], dirs: NDArray[np.float64], dist: NDArray[np.float64], width: int,
    grids: PackedGrids, eps_m: float, sun: NDArray[np.float64],
) -> tuple[
    NDArray[np.int64], NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], NDArray[np.float32]
]:  # fmt: skip
    """A frame ``width`` wide (row-major rays ``dirs`` from ``origin``, hitting at ``dist``,
    finite where they hit) shaded as if nothing cast a shadow, one value per pixel.

    At each hit point ``origin + dirs * dist``: the normal (bilinear in the first of ``grids``
    that holds the point within its outer pixel centres, renormalised; (0, 0, 1) where none
    does), the albedo (bilinear; 0 where no grid holds it), the lunar-Lambert I/F (McEwen 1991;
    ``photometry.lunar_lambert`` with the ray's phase angle and emission cosine, clipped at
    1e-6), and the ray towards ``sun`` from ``eps_m`` off the surface along the normal.

    Returns each pixel's row among the hits (-1 where it missed), the hits' sun rays ((n, 6)
    float32, as open3d casts them), and the frame's I/F (0 where missed), shadow (all False:
    :func:`cast_shadows` sets it) and range (m, NaN where missed).

    The I/F of pixels in cast shadow, about a tenth of a low-sun frame, is computed and then
    dropped: cheaper than keeping every hit's normal and albedo for after the shadow cast."""
    slot = np.empty(dist.size, np.int64)
    rays = np.empty((_slots(dist, slot), 6), np.float32)
    rad = np.empty(dist.size, np.float32)
    shadow = np.empty(dist.size, np.bool_)
    rng = np.empty(dist.size, np.float32)
    _shade(np.asarray(origin, np.float64), dirs, dist, slot, int(width), grids.geo, grids.dims, grids.normals,
           grids.albedo, float(eps_m), np.asarray(sun, np.float64), rays, rad, shadow, rng)  # fmt: skip
    return slot, rays, rad, shadow, rng


@njit(cache=True, parallel=True)
def _cast_shadows(slot, shadowed, rad, shadow):  # type: ignore[no-untyped-def]
    for k in prange(slot.size):
        i = slot[k]
        if i >= 0 and shadowed[i]:
            rad[k] = 0.0
            shadow[k] = True


def cast_shadows(
    slot: NDArray[np.int64], shadowed: NDArray[np.bool_], rad: NDArray[np.float32], shadow: NDArray[np.bool_]
) -> None:
    """Black (I/F 0) and flagged in ``shadow``, in place: the pixels whose hit's sun ray hit
    terrain (``shadowed``, one per hit; ``slot`` as :func:`shade_hits` gives it)."""
    _cast_shadows(slot, shadowed, rad, shadow)
