"""A product's grid (CRS, transform, post spacing, body) and its true ground scale: the
geodesic distance on the CRS's own ellipsoid or sphere between the map positions of
neighbouring pixel edges. Regions of a product are :mod:`.regions`; cutting it into scene
tiles is :mod:`.cutting`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import pyproj
from affine import Affine
from numpy.typing import NDArray
from pyproj import Geod, Transformer
from rasterio.crs import CRS

from hdabench.loaders.product import ProductInfo
from hdabench.model.crs import body_of_crs, get_body, local_metric_crs
from hdabench.util.errors import InputError

DISTORTION_TOL = 0.01  # largest scale error (fraction) kept on the native grid


@dataclass(frozen=True)
class Region:
    """The part of a product to tile, in source posts (fractional: a box on the ground)."""

    row: float
    col: float
    height: float
    width: float


def full_region(src: Any) -> Region:
    """The whole product."""
    return Region(0, 0, src.height, src.width)


@dataclass(frozen=True)
class Grid:
    """A product's grid: CRS, transform of its posts, nominal post spacing (m)."""

    crs: CRS
    transform: Affine
    gsd_m: float
    georeferenced: bool
    body: str


@dataclass(frozen=True)
class TileSpec:
    """One scene tile: output grid (CRS, transform, shape) and the source window it covers.

    A tile on the product's grid carries that CRS; a warped tile carries the centre of its
    local frame (body, lat, lon), built when first asked for (planning 10^4 tiles stays fast).
    """

    row: int  # output-pixel offsets, for scene ids
    col: int
    grid_crs: CRS | None
    transform: Affine
    shape: tuple[int, int]
    window: tuple[float, float, float, float]  # row, col, height, width in source posts
    local_frame: tuple[str, float, float] | None = None

    @property
    def crs(self) -> CRS:
        if self.grid_crs is not None:
            return self.grid_crs
        if self.local_frame is None:
            raise ValueError("a TileSpec needs grid_crs or local_frame")
        return local_metric_crs(*self.local_frame)


def product_body(info: ProductInfo, product: str, body: str | None = None) -> str:
    """The body a product is on: ``body`` as the user names it (``--body``), checked against
    what the product's CRS (its ellipsoid or IAU code) or label says; else what they say;
    else the Moon (a raster with neither)."""
    if body is None:
        return info.body or "moon"
    asked = get_body(body).name
    if info.body is not None and info.body != asked:
        where = "CRS" if info.crs and body_of_crs(CRS.from_wkt(info.crs)) else "label"
        raise InputError(
            f"{product}: --body {asked}, but the product's {where} is on the {info.body}"
            f"{f' ({_crs_name(info.crs)})' if info.crs else ''}; give --body {info.body} or leave it out"
        )
    return asked


def _crs_name(wkt: str) -> str:
    crs = CRS.from_wkt(wkt)
    code = crs.to_epsg()
    return f"EPSG:{code}" if code else pyproj.CRS.from_wkt(wkt).name


def product_grid(
    src: Any, info: ProductInfo, product: str, gsd_m: float | None, body: str | None = None
) -> Grid:
    """The grid of a product on its body (:func:`product_body`): its CRS (projected or
    geographic), or, for a product without one or with ``gsd_m`` given, a local metric
    frame with posts of ``gsd_m``."""
    body = product_body(info, product, body)
    crs = CRS.from_wkt(info.crs) if info.crs else None
    if crs is not None and gsd_m is None:
        if crs.is_projected and info.gsd_m:
            return Grid(crs, src.transform, float(info.gsd_m), True, body)
        dx, dy = ground_spacing(crs, src.transform, body, src.width / 2.0, src.height / 2.0)
        return Grid(crs, src.transform, float(min(dx[0], dy[0])), True, body)
    gsd = gsd_m or info.gsd_m
    if gsd is None:
        raise InputError(f"{product}: pixel size in metres unknown (no CRS, no map scale); pass --gsd METRES")
    return Grid(local_metric_crs(body, 0.0, 0.0), Affine(gsd, 0, 0, 0, -gsd, 0), float(gsd), False, body)


@lru_cache(maxsize=32)
def _geodesy(wkt: str) -> tuple[Transformer, Geod]:
    """The map -> (lon, lat) transformer of a projected CRS onto its own geodetic CRS, and the
    geodesic of that CRS's ellipsoid or sphere (cached per CRS)."""
    crs = pyproj.CRS.from_wkt(wkt)
    geodetic = crs.geodetic_crs
    geod = geodetic.get_geod() if geodetic is not None else None
    if geodetic is None or geod is None:
        raise ValueError("the CRS has no geodetic CRS (no ellipsoid)")
    return Transformer.from_crs(crs, geodetic, always_xy=True), geod


def map_xy(
    tr: Affine, cols: NDArray[np.float64], rows: NDArray[np.float64]
) -> tuple[list[float], list[float]]:
    """Map coordinates of pixel positions (arrays), as lists for rasterio.warp.transform."""
    return (tr.a * cols + tr.b * rows + tr.c).tolist(), (tr.d * cols + tr.e * rows + tr.f).tolist()


def ground_spacing(
    crs: CRS, tr: Affine, body: str, col: NDArray[np.floating] | float, row: NDArray[np.floating] | float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """True ground distance (m) of one pixel step along a row and along a column at pixel
    positions (col, row), arrays or scalars: geodesics (Karney 2013, J. Geodesy 87, 43, as
    pyproj.Geod computes them) on the CRS's own ellipsoid or sphere (WGS 84 for a UTM zone,
    the IAU 2015 sphere for a lunar map), never another body's; one PROJ call for all of
    them. ``body`` names the body in errors."""
    c, r = np.broadcast_arrays(
        np.atleast_1d(np.asarray(col, np.float64)), np.atleast_1d(np.asarray(row, np.float64))
    )
    cols = np.concatenate([c - 0.5, c + 0.5, c, c])
    rows = np.concatenate([r, r, r - 0.5, r + 0.5])
    try:
        to_lonlat, geod = _geodesy(crs.to_wkt())
        x, y = map_xy(tr, cols, rows)
        lon, lat = (np.asarray(v, np.float64).reshape(4, -1) for v in to_lonlat.transform(x, y))
    except Exception as err:  # PROJ cannot invert the projection or read the CRS
        raise InputError(
            f"cannot place the product's CRS ({crs.to_string()[:80]}) on its {body} ellipsoid: {err}"
        ) from None

    def dist(i: int, j: int) -> NDArray[np.float64]:
        return np.asarray(geod.inv(lon[i], lat[i], lon[j], lat[j])[2], np.float64)

    return dist(0, 1), dist(2, 3)


def scale_distortion(src: Any, grid: Grid, region: Region | None = None) -> float:
    """Largest relative error of the nominal post spacing against the true ground spacing,
    over the corners, edge midpoints and centre of ``region`` (default: the product; inf
    for a rotated or geographic grid)."""
    t = grid.transform
    if not grid.georeferenced:
        return 0.0
    if t.b != 0 or t.d != 0 or not grid.crs.is_projected:
        return math.inf
    reg = region or full_region(src)
    nominal_x, nominal_y = grid.gsd_m, grid.gsd_m * abs(t.e) / abs(t.a)
    f = np.array([0.0, 0.5, 1.0])
    cols = np.clip(reg.col + np.repeat(f, 3) * reg.width, 0.5, src.width - 0.5)
    rows = np.clip(reg.row + np.tile(f, 3) * reg.height, 0.5, src.height - 0.5)
    try:
        dx, dy = ground_spacing(grid.crs, t, grid.body, cols, rows)
    except Exception:  # a point PROJ cannot place (off the body): warp decides per tile
        return math.inf
    worst = max(np.max(np.abs(dx / nominal_x - 1.0)), np.max(np.abs(dy / nominal_y - 1.0)))
    return float(worst) if np.isfinite(worst) else math.inf


def true_spacing(src: Any, grid: Grid, region: Region | None = None) -> float:
    """The finer true ground spacing (m) of the source posts at the centre of ``region``
    (default: the product)."""
    if not grid.georeferenced:
        return grid.gsd_m
    reg = region or full_region(src)
    col, row = reg.col + reg.width / 2.0, reg.row + reg.height / 2.0
    dx, dy = ground_spacing(grid.crs, grid.transform, grid.body, col, row)
    return float(min(dx[0], dy[0]))
