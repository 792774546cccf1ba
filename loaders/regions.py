"""The part of a product to tile: the whole product, or the posts inside a latitude/longitude
box (``--bbox``), split at the seam of a global cylindrical map where the box crosses it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rasterio.warp import transform

from hdabench.loaders.grid import Grid, Region
from hdabench.model.crs import geographic_crs
from hdabench.util.errors import InputError


def bbox_regions(src: Any, grid: Grid, bbox: tuple[float, float, float, float]) -> list[Region]:
    """The product posts inside a latitude/longitude box (west, south, east, north; deg,
    planetocentric, east longitudes in either domain: -180..180 and 0..360 name the same
    places on any product). A box that crosses the seam of a global cylindrical map (0/360
    deg on a map centred on 180 E, or 180 W/E on one centred on 0) is split there: two
    regions, the part west of the seam first."""
    w, s, e, n = bbox
    if not grid.georeferenced:
        raise InputError(f"{src.name}: --bbox needs a georeferenced product (this one has no CRS)")
    if not all(math.isfinite(v) for v in bbox):
        raise InputError(f"--bbox W S E N must be finite numbers, got {list(bbox)}")
    if not (-90 <= s < n <= 90 and w < e and e - w <= 360):
        raise InputError(f"--bbox W S E N must have W < E and -90 <= S < N <= 90, got {list(bbox)}")
    t = np.linspace(0.0, 1.0, 21)
    lons = np.concatenate([w + (e - w) * t, np.full(21, e), e - (e - w) * t, np.full(21, w)])
    lats = np.concatenate([np.full(21, s), s + (n - s) * t, np.full(21, n), n - (n - s) * t])
    xs, ys = transform(geographic_crs(grid.body), grid.crs, lons, lats)
    inv = ~grid.transform
    cols_t, rows_t = zip(*(inv @ (x, y) for x, y in zip(xs, ys, strict=True)), strict=True)
    cols, period = _unwrap_columns(src, grid, np.asarray(cols_t, np.float64))
    rows = np.asarray(rows_t, np.float64)
    r0, r1 = max(float(rows.min()), 0.0), min(float(rows.max()), float(src.height))
    lo, hi = float(cols.min()), float(cols.max())
    spans = [(lo, hi)]
    if period is not None and abs(period - src.width) <= 1.0 and (lo < 0 or hi > src.width):
        # a global map in longitude: the part past its edge is the other end of the map
        spans = (
            [(lo + period, float(src.width)), (0.0, hi)]
            if lo < 0
            else [(lo, float(src.width)), (0.0, hi - period)]
        )
    out = []
    for a, b in spans:
        c0, c1 = max(a, 0.0), min(b, float(src.width))
        if c1 > c0 and r1 > r0:
            out.append(Region(r0, c0, r1 - r0, c1 - c0))
    if not out:
        raise InputError(f"{src.name}: --bbox {list(bbox)} does not overlap the product")
    return out


def bbox_region(src: Any, grid: Grid, bbox: tuple[float, float, float, float]) -> Region:
    """The one region of a box that does not cross the product's seam (:func:`bbox_regions`);
    for a box that does, an error saying where to split it."""
    regions = bbox_regions(src, grid, bbox)
    if len(regions) > 1:
        seam = _seam_lon(src, grid)
        w, s, e, n = bbox
        raise InputError(
            f"{src.name}: --bbox {list(bbox)} crosses the product's seam at {seam:g} deg E; this command "
            f"works on one window: run it twice, with --bbox {w:g} {s:g} {seam:g} {n:g} and "
            f"--bbox {seam:g} {s:g} {e:g} {n:g} (ingest splits such a box itself)"
        )
    return regions[0]


def _seam_lon(src: Any, grid: Grid) -> float:
    x, y = grid.transform @ (0.0, src.height / 2.0)
    lon = float(transform(grid.crs, geographic_crs(grid.body), [x], [y])[0][0])
    return round(lon, 3) + 0.0  # no -0


def _unwrap_columns(
    src: Any, grid: Grid, cols: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float | None]:
    """Columns of a ring of points on a cylindrical map (x linear in longitude), moved by whole
    turns of 360 deg onto the product: PROJ returns x within +-180 deg of the central
    meridian, but a 0-360 global map centred on 180 E (LOLA, GLD100 cubes) stores x from 0 to
    360 deg, so points east of its meridian would fall off it. Other projections: unchanged.
    Also returns the columns per 360 deg (None when the map is not cylindrical)."""
    t = grid.transform
    if t.b != 0 or t.d != 0 or not grid.crs.is_projected:
        return cols, None
    try:
        # around the projection's own meridian (x = 0), where nothing wraps
        lon_m = float(transform(grid.crs, geographic_crs(grid.body), [0.0], [0.0])[0][0])
        lon = [lon_m - 90.0, lon_m - 45.0, lon_m + 45.0, lon_m + 90.0]
        xs = np.asarray(transform(geographic_crs(grid.body), grid.crs, lon, [0.0] * 4)[0], np.float64)
    except Exception:  # PROJ cannot place the points: nothing to unwrap
        return cols, None
    half, quarter = xs[3] - xs[0], xs[2] - xs[1]
    if not (np.isfinite(half) and abs(half) > 0 and abs(half - 2 * quarter) < 1e-6 * abs(half)):
        return cols, None  # x is not linear in longitude: not cylindrical
    period = abs(2.0 * half / t.a)  # columns per 360 deg
    out = np.unwrap(cols, period=period)
    turns = np.round((src.width / 2.0 - (out.min() + out.max()) / 2.0) / period)
    return np.asarray(out + turns * period, np.float64), float(period)
