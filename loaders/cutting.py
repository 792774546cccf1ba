"""Cutting a product into scene tiles and reading one tile's DEM, with true ground scale.

Three ways, chosen per product by :func:`hdabench.loaders.ingest_plan.plan_product`:

* ``native``: the product's own posts (a metric projection with less than
  ``DISTORTION_TOL`` scale error over the product): windowed reads, nothing resampled.
* ``resample``: the same grid at another pixel size (``--target-gsd``): each tile's
  source window plus a margin is resampled (:func:`resample`).
* ``warp``: the projection's scale is not true over the product (equirectangular or
  simple-cylindrical maps away from their standard parallel, where one pixel spans
  cos(lat_ts)/cos(lat) of its nominal width east-west; geographic lon/lat grids; rotated
  grids). Each tile is reprojected (rasterio.warp) into its own local stereographic frame
  tangent at the tile centre (:func:`hdabench.model.crs.local_metric_crs`, conformal, scale
  error < 1e-6 over a few km), so slopes and footprints are in true metres. Tiles are
  ``tile`` px at the output GSD; their centres step by the true ground spacing of the
  source, so neighbours share about ``overlap`` px; they keep ``MARGIN_POSTS`` inside the
  product so that the cubic kernel never runs off it.

Ground spacing is in :mod:`.grid`; ortho images go onto tile grids in :mod:`.ortho`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from affine import Affine
from numpy.typing import NDArray
from rasterio.warp import Resampling, reproject, transform, transform_bounds
from rasterio.windows import Window, from_bounds
from scipy.interpolate import RegularGridInterpolator
from scipy.ndimage import map_coordinates

from hdabench.loaders.grid import Grid, Region, TileSpec, full_region, ground_spacing, map_xy
from hdabench.loaders.product import read_physical
from hdabench.model.crs import geographic_crs
from hdabench.util.errors import InputError
from hdabench.util.fixedfilters import gaussian_filter
from hdabench.util.windows import tile_windows

MARGIN_POSTS = 2  # source posts read beyond a tile for resampling


MAX_TILES = 10_000  # more is a mistake (a global map at lander scale): ask for --bbox


def _check_count(src: Any, n: float, tile: int, out_gsd: float) -> None:
    if n > MAX_TILES:
        raise InputError(
            f"{src.name}: {n:.0f} tiles of {tile} px at {out_gsd:g} m is more than {MAX_TILES}; "
            "choose a region with --bbox W S E N, or a larger --tile or --target-gsd"
        )


def grid_tiles(
    src: Any, grid: Grid, out_gsd: float, tile: int, overlap: int, region: Region | None = None
) -> list[TileSpec]:
    """Tiles on the product's own grid at ``out_gsd`` (modes ``native`` and ``resample``)."""
    box = region or full_region(src)
    ratio = grid.gsd_m / out_gsd  # output pixels per source post
    if math.isclose(ratio, 1.0, rel_tol=1e-12):
        # native posts: the whole posts around the box
        r0, c0 = math.floor(box.row), math.floor(box.col)
        reg = Region(r0, c0, math.ceil(box.row + box.height) - r0, math.ceil(box.col + box.width) - c0)
    else:
        # resampled: the box itself on the output grid (a 300 m box on 23 km posts is 300 m of
        # tiles, not two posts' worth); the posts read around each tile are read_tile's margin
        reg = box
    rows, cols = math.floor(reg.height * ratio + 1e-9), math.floor(reg.width * ratio + 1e-9)
    if min(rows, cols) < 32:
        raise InputError(f"{src.name}: only {rows} x {cols} px at {out_gsd:g} m; need 32 at least")
    step = tile - overlap
    _check_count(src, math.ceil(rows / step) * math.ceil(cols / step), tile, out_gsd)
    out = []
    for r, c, h, w in tile_windows(rows, cols, tile, overlap, cover=False):
        r_src, c_src = reg.row + r / ratio, reg.col + c / ratio
        tr = grid.transform @ Affine.translation(c_src, r_src) @ Affine.scale(1.0 / ratio)
        window = (r_src, c_src, h / ratio, w / ratio)
        out.append(TileSpec(round(r_src * ratio), round(c_src * ratio), grid.crs, tr, (h, w), window))
    return out


class _Spacing:
    """True ground spacing (m) over a region, interpolated (bilinear) from a grid of
    samples measured in one PROJ call; the scale of a map projection varies smoothly, so
    17 x 17 samples are exact to far below the 1 % that matters here."""

    def __init__(self, src: Any, grid: Grid, reg: Region, n: int = 17) -> None:
        self.cols = np.linspace(max(reg.col, 0.5), min(reg.col + reg.width, src.width - 0.5), n)
        self.rows = np.linspace(max(reg.row, 0.5), min(reg.row + reg.height, src.height - 0.5), n)
        cc, rr = np.meshgrid(self.cols, self.rows)
        dx, dy = ground_spacing(grid.crs, grid.transform, grid.body, cc.ravel(), rr.ravel())
        self.dx = RegularGridInterpolator(
            (self.rows, self.cols), dx.reshape(n, n), bounds_error=False, fill_value=None
        )
        self.dy = RegularGridInterpolator(
            (self.rows, self.cols), dy.reshape(n, n), bounds_error=False, fill_value=None
        )

    def __call__(self, col: float, row: float) -> tuple[float, float]:
        p = np.array([[row, col]])
        return float(self.dx(p)[0]), float(self.dy(p)[0])


def warp_tiles(
    src: Any, grid: Grid, out_gsd: float, tile: int, overlap: int, region: Region | None = None
) -> list[TileSpec]:
    """Tiles in local stereographic frames at true scale (mode ``warp``)."""
    reg = region or full_region(src)
    step_m, step_px = (tile - overlap) * out_gsd, tile - overlap
    spacing = _Spacing(src, grid, reg)
    dx0, dy0 = spacing(reg.col + reg.width / 2, reg.row + reg.height / 2)
    _check_count(src, (reg.height * dy0 / step_m + 1) * (reg.width * dx0 / step_m + 1), tile, out_gsd)
    # tiles stay MARGIN_POSTS inside the product, so the resampling kernel never runs off it
    m = float(MARGIN_POSTS)
    H, W = min(reg.row + reg.height, src.height - m), min(reg.col + reg.width, src.width - m)
    c_start = max(float(reg.col), m)
    laid: list[tuple[int, int, Affine, tuple[int, int], tuple[float, float, float, float]]] = []
    r = max(float(reg.row), m)
    band = 0
    while r < H:
        _, dy = spacing(reg.col + reg.width / 2.0, r + 0.5)
        h_px = min(tile, math.floor((H - r) * dy / out_gsd))
        if h_px < 32 or (laid and h_px < tile):
            break
        src_h = h_px * out_gsd / dy
        c, k = c_start, 0
        while c < W:
            dx, _ = spacing(c + 0.5, r + src_h / 2)
            w_px = min(tile, math.floor((W - c) * dx / out_gsd))
            if w_px < 32 or (c > c_start and w_px < tile):
                break
            src_w = w_px * out_gsd / dx
            tr = Affine(out_gsd, 0, -w_px * out_gsd / 2.0, 0, -out_gsd, h_px * out_gsd / 2.0)
            # ids: output-pixel offsets of the tile from the region's corner (unique per product)
            laid.append((band * step_px, k * step_px, tr, (h_px, w_px), (r, c, src_h, src_w)))
            c += step_m / dx
            k += 1
        r += step_m / dy
        band += 1
    if not laid:
        raise InputError(f"{src.name}: smaller than 32 px at {out_gsd:g} m; nothing to tile")
    # tile centres to latitude/longitude in one PROJ call
    xs, ys = map_xy(
        grid.transform,
        np.array([w[1] + w[3] / 2.0 for *_, w in laid]),
        np.array([w[0] + w[2] / 2.0 for *_, w in laid]),
    )
    lons, lats = transform(grid.crs, geographic_crs(grid.body), xs, ys)
    return [
        TileSpec(
            row, col, None, tr, shape, win, (grid.body, float(lat), float(((lon + 180.0) % 360.0) - 180.0))
        )
        for (row, col, tr, shape, win), lon, lat in zip(laid, lons, lats, strict=True)
    ]


def read_tile(src: Any, phys: Any, grid: Grid, spec: TileSpec, mode: str) -> NDArray[np.float64]:
    """The DEM (m, NaN = no data) on the tile's grid."""
    r, c, h, w = spec.window
    if mode == "native":
        return read_physical(src, phys, Window(int(c), int(r), spec.shape[1], spec.shape[0]))
    if mode == "resample":
        ratio = spec.shape[0] / h
        c0, r0 = max(math.floor(c) - MARGIN_POSTS, 0), max(math.floor(r) - MARGIN_POSTS, 0)
        c1 = min(math.ceil(c + w) + MARGIN_POSTS, src.width)
        r1 = min(math.ceil(r + h) + MARGIN_POSTS, src.height)
        arr = read_physical(src, phys, Window(c0, r0, c1 - c0, r1 - r0))
        # centre of output pixel i in source post coordinates of the window read
        rows = np.asarray(r + (np.arange(spec.shape[0]) + 0.5) / ratio - 0.5 - r0, np.float64)
        cols = np.asarray(c + (np.arange(spec.shape[1]) + 0.5) / ratio - 0.5 - c0, np.float64)
        return resample(arr, rows, cols, ratio)
    return _warp(src, phys, grid, spec)


def _warp(src: Any, phys: Any, grid: Grid, spec: TileSpec) -> NDArray[np.float64]:
    hh, ww = spec.shape
    left, top = spec.transform @ (0, 0)
    right, bottom = spec.transform @ (ww, hh)
    bounds = transform_bounds(spec.crs, grid.crs, left, bottom, right, top, densify_pts=21)
    win = from_bounds(*bounds, transform=grid.transform)
    c0 = max(math.floor(min(win.col_off, win.col_off + win.width)) - MARGIN_POSTS, 0)
    r0 = max(math.floor(min(win.row_off, win.row_off + win.height)) - MARGIN_POSTS, 0)
    c1 = min(math.ceil(max(win.col_off, win.col_off + win.width)) + MARGIN_POSTS, src.width)
    r1 = min(math.ceil(max(win.row_off, win.row_off + win.height)) + MARGIN_POSTS, src.height)
    dst = np.full((hh, ww), np.nan, np.float64)
    if c1 <= c0 or r1 <= r0:
        return dst
    arr = read_physical(src, phys, Window(c0, r0, c1 - c0, r1 - r0))
    up = spec.window[2] < hh  # more output pixels than source posts: upsampling
    reproject(
        source=arr, destination=dst, src_transform=grid.transform @ Affine.translation(c0, r0),
        src_crs=grid.crs, dst_transform=spec.transform, dst_crs=spec.crs, src_nodata=np.nan,
        dst_nodata=np.nan, resampling=Resampling.cubic if up else Resampling.average,
    )  # fmt: skip
    return dst


def resample(
    arr: NDArray[np.float64], rows: NDArray[np.float64], cols: NDArray[np.float64], ratio: float
) -> NDArray[np.float64]:
    """``arr`` sampled at the grid ``rows`` x ``cols`` (fractional post coordinates).

    Upsampling (``ratio`` > 1 output pixels per post) is a cubic B-spline
    (scipy.ndimage.map_coordinates, order 3: exact on planes and quadratics away from the
    edges); downsampling first low-passes with a Gaussian of sigma = 0.5 / ratio posts
    (anti-aliasing), then interpolates linearly. A pixel is no data when any of the four
    posts around it is; no-data posts are filled with the median before filtering so
    they do not spread.
    """
    pad = 4  # odd reflection beyond the edges keeps planes exact up to the product's border
    valid = np.pad(np.isfinite(arr), pad, mode="edge")
    filled = np.where(np.isfinite(arr), arr, np.nanmedian(arr) if np.isfinite(arr).any() else 0.0)
    filled = np.pad(filled, pad, mode="reflect", reflect_type="odd")
    if ratio < 1.0:
        filled = gaussian_filter(filled, 0.5 / ratio, mode="nearest")
    rr, cc = np.meshgrid(rows + pad, cols + pad, indexing="ij")
    out = map_coordinates(filled, [rr, cc], order=3 if ratio > 1.0 else 1, mode="nearest", prefilter=True)
    hole = map_coordinates((~valid).astype(np.float64), [rr, cc], order=1, mode="nearest") > 1e-6
    out[hole] = np.nan
    return out
