"""Laying scene tiles over a product and reading one tile's DEM, with true ground scale.

Three ways, chosen per product by :func:`tiling_mode`:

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

Ground spacing is the geodesic distance on the CRS's own ellipsoid or sphere between the
map positions of neighbouring pixel edges. Ortho images go onto tile grids in
:mod:`.ortho`.
"""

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
from rasterio.warp import Resampling, reproject, transform, transform_bounds
from rasterio.windows import Window, from_bounds
from scipy.interpolate import RegularGridInterpolator
from scipy.ndimage import gaussian_filter, map_coordinates

from hdabench.loaders.product import ProductInfo, read_physical
from hdabench.model.crs import body_of_crs, geographic_crs, get_body, local_metric_crs
from hdabench.util.errors import InputError

MARGIN_POSTS = 2  # source posts read beyond a tile for resampling
DISTORTION_TOL = 0.01  # largest scale error (fraction) kept on the native grid
MAX_TILES = 10_000  # more is a mistake (a global map at lander scale): ask for --bbox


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


def _check_count(src: Any, n: float, tile: int, out_gsd: float) -> None:
    if n > MAX_TILES:
        raise InputError(
            f"{src.name}: {n:.0f} tiles of {tile} px at {out_gsd:g} m is more than {MAX_TILES}; "
            "choose a region with --bbox W S E N, or a larger --tile or --target-gsd"
        )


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


def _map_xy(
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
        x, y = _map_xy(tr, cols, rows)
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


def tile_windows(
    rows: int, cols: int, tile: int, overlap: int = 0, cover: bool = True
) -> list[tuple[int, int, int, int]]:
    """The one tile iterator: (row, col, height, width) of every tile over a rows x cols grid,
    row-major, stepping by ``tile - overlap``. ``cover=True`` (``truth``): tiles cover the
    grid, the last of a row or column cut at the edge; ``cover=False`` (``ingest``: scenes
    of one size): only tiles that fit whole, or one cut tile where the grid is smaller."""
    step = tile - overlap
    if step < 1:
        raise InputError(f"overlap {overlap} must be smaller than the tile ({tile} px)")

    def starts(n: int) -> list[int]:
        return list(range(0, n if cover else max(n - tile, 0) + 1, step)) or [0]

    return [(r, c, min(tile, rows - r), min(tile, cols - c)) for r in starts(rows) for c in starts(cols)]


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
    xs, ys = _map_xy(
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
