"""The one way hdabench reads a DEM (or an image raster) from a file.

Every command that reads heights from a product (``truth``, ``ingest``, ``show`` of an
image raster) opens it here: :func:`hdabench.loaders.product.open_product` applies the
label parsers and the mission quirk table (physical heights, extra no-data, corrected
CRS, raw layouts), :func:`hdabench.loaders.grid.product_grid` gives its grid and post
spacing, and :func:`grid_scale_error` is the one check of whether that nominal spacing is
the true ground spacing (projection scale error over the region used, pixel anisotropy,
rotation). :func:`read_window` reads any window with a halo, NaN off the grid, so truth
never reads a product whole.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rasterio.windows import Window

from hdabench.loaders.grid import DISTORTION_TOL, Grid, Region, full_region, product_grid, scale_distortion
from hdabench.loaders.product import ProductInfo, open_product, read_physical
from hdabench.loaders.quirks import Physical
from hdabench.loaders.regions import bbox_region, bbox_regions
from hdabench.util.errors import InputError


@dataclass
class DemSource:
    """An opened product (close it, or use it as a context manager) with its grid.

    ``region`` is the part to use (the whole product, or a ``--bbox``); ``scale_error``
    the largest relative error of the nominal post spacing over it (see
    :func:`grid_scale_error`).
    """

    path: str
    src: Any
    info: ProductInfo
    phys: Physical
    grid: Grid
    region: Region
    scale_error: float
    more_regions: tuple[Region, ...] = ()  # a --bbox split at a global map's seam (ingest)

    @property
    def regions(self) -> tuple[Region, ...]:
        """Every region to use: ``region``, then the rest of a box split at the seam."""
        return (self.region, *self.more_regions)

    def close(self) -> None:
        self.src.close()

    def __enter__(self) -> DemSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def grid_scale_error(src: Any, grid: Grid, region: Region | None = None) -> float:
    """Largest relative error of the product's nominal post spacing as a ground distance
    over ``region``: projection scale error (:func:`~hdabench.loaders.grid.scale_distortion`),
    or inf for non-square pixels, a rotated grid or a geographic CRS."""
    t = grid.transform
    if not math.isclose(abs(t.a), abs(t.e), rel_tol=1e-6) and t.b == 0 and t.d == 0:
        return math.inf
    return scale_distortion(src, grid, region)


def open_dem(
    path: str | Path,
    gsd_m: float | None = None,
    bbox: tuple[float, float, float, float] | None = None,
    kind: str | None = "dem",
    split_at_seam: bool = False,
    body: str | None = None,
) -> DemSource:
    """Open a product through the loaders. ``gsd_m`` (m) replaces the grid's spacing (a product
    without a metric CRS); ``bbox`` (west, south, east, north; deg) selects a region;
    ``kind="dem"`` refuses a product whose label says it is an image. A box crossing a
    global map's seam is refused, or with ``split_at_seam`` given as two regions. ``body``
    (``--body``) names the body, refused where the product's CRS or label says another."""
    if gsd_m is not None and not (math.isfinite(gsd_m) and gsd_m > 0):
        raise InputError(f"--gsd must be a positive number of metres, got {gsd_m}")
    src, info, phys = open_product(path)
    try:
        image_like = info.format != "raster" or info.dtype in ("uint8", "int8")
        if kind == "dem" and info.kind != "dem" and image_like:
            # a label that says image, or 8-bit pixels, is no DEM; an unlabelled raster of
            # heights (a GeoTIFF DEM of any name) is taken as the user says
            raise InputError(f"{path}: is an {info.kind}, not a DEM; pass it with --image")
        grid = product_grid(src, info, str(path), gsd_m, body)
        if bbox and split_at_seam:
            regions = bbox_regions(src, grid, bbox)
        else:
            regions = [bbox_region(src, grid, bbox) if bbox else full_region(src)]
        error = max(grid_scale_error(src, grid, r) for r in regions)
    except BaseException:
        src.close()
        raise
    return DemSource(str(path), src, info, phys, grid, regions[0], error, tuple(regions[1:]))


def metric_spacing(dem: DemSource) -> float:
    """The DEM's nominal post spacing (m) for computations on its own grid, or a clear error
    naming the fix for a geographic, rotated or non-square grid (then see
    :func:`check_true_scale`)."""
    t = dem.grid.transform
    if dem.grid.georeferenced and dem.grid.crs.is_geographic:
        raise InputError(
            f"{dem.path}: geographic CRS (pixel size in degrees); pass --gsd METRES or reproject "
            "to a metric projection"
        )
    if t.b != 0 or t.d != 0:
        raise InputError(
            f"{dem.path}: rotated or sheared grid (transform {tuple(t)[:6]}); reproject it first"
        )
    if not math.isclose(abs(t.a), abs(t.e), rel_tol=1e-6):
        raise InputError(
            f"{dem.path}: pixels are not square ({abs(t.a):g} x {abs(t.e):g}); "
            "resample to square pixels (e.g. gdalwarp -tr)"
        )
    return dem.grid.gsd_m


def check_true_scale(dem: DemSource) -> None:
    """Refuse a DEM whose nominal post spacing is not its ground spacing (more than
    ``DISTORTION_TOL`` off anywhere in the region used), naming the fixes."""
    if dem.scale_error > DISTORTION_TOL:
        raise InputError(
            f"{dem.path}: the projection's scale is off by {dem.scale_error:.1%} over the "
            f"{'region' if dem.region != full_region(dem.src) else 'product'} (e.g. an equirectangular map "
            "away from its standard parallel), so slopes on its grid would be wrong; choose a smaller "
            "--bbox, use 'hdabench ingest' (it reprojects each tile to true scale), or gdalwarp to a "
            "local projection"
        )


def region_window(dem: DemSource) -> tuple[int, int, int, int]:
    """The region as whole posts: (row, col, height, width)."""
    r = dem.region
    r0, c0 = math.floor(r.row), math.floor(r.col)
    return r0, c0, math.ceil(r.row + r.height) - r0, math.ceil(r.col + r.width) - c0


def read_window(
    dem: DemSource, row: int, col: int, height: int, width: int, halo: int = 0
) -> NDArray[np.float64]:
    """Physical values (m for a DEM; NaN at no-data and off the product) of a window grown by
    ``halo`` posts on every side."""
    src = dem.src
    r0, c0 = row - halo, col - halo
    h, w = height + 2 * halo, width + 2 * halo
    out = np.full((h, w), np.nan, np.float64)
    rr0, cc0 = max(r0, 0), max(c0, 0)
    rr1, cc1 = min(r0 + h, src.height), min(c0 + w, src.width)
    if rr1 > rr0 and cc1 > cc0:
        inner = read_physical(src, dem.phys, Window(cc0, rr0, cc1 - cc0, rr1 - rr0))
        out[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0] = inner
    return out


def read_image(path: str | Path, gsd_m: float | None = None) -> tuple[NDArray[np.float32], float]:
    """Band 1 of an image raster in physical units (float32, no-data -> NaN) and its pixel
    size in metres, from a metric CRS or the label's map scale, else ``gsd_m`` (required
    for a level-1 camera frame, which has neither)."""
    with open_dem(path, gsd_m, kind=None) as dem:
        if gsd_m is None and (not dem.grid.georeferenced or not dem.grid.crs.is_projected):
            raise InputError(f"{path}: pixel size in metres unknown (no metric CRS); pass --gsd METRES")
        r0, c0, h, w = region_window(dem)
        img = read_window(dem, r0, c0, h, w)
        return img.astype(np.float32), float(gsd_m if gsd_m is not None else dem.grid.gsd_m)
