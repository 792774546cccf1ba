"""Truth for DEM files of any size (``hdabench truth``): windowed reads with a halo,
windowed writes.

The DEM is opened through :mod:`hdabench.loaders.dem`, the same path ``ingest`` uses
(label parsers, mission quirk table, physical heights, one ground-spacing check), and is
never read whole: it is cut into tiles of ``tile`` x ``tile`` landing centres
(:func:`hdabench.util.windows.tile_windows`), each with a halo of the footprint radius
(no-data beyond the raster edge; a few neighbouring tiles are read in one call), its truth
computed in memory and written into a tiled GeoTIFF on the same grid and CRS. With ``bbox``
only that region is processed and the output covers it. The output is written to a
temporary file and renamed into place, so a failed run leaves no partial output.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import RasterioIOError
from rasterio.windows import Window

from hdabench.loaders.dem import (
    DemSource,
    check_true_scale,
    metric_spacing,
    open_dem,
    read_window,
    region_window,
)
from hdabench.model.landers import LanderProfile
from hdabench.truth.compute import (
    DEFAULT_STEP_DEG,
    DEFINITION_VERSIONS,
    footprint_grid,
    truth_padded,
)
from hdabench.util.atomic import atomic_path
from hdabench.util.errors import InputError
from hdabench.util.memory import release_freed_memory
from hdabench.util.windows import tile_windows

BANDS = ("slope_deg", "roughness_m", "safe", "valid")
# output codecs: zstd (level 1) with horizontal differencing (predictor 2, on the float32 words:
# lossless): 15 % larger than with the floating-point predictor, half its time (0.49 s against
# 0.97 s for the four bands of a 4096^2 truth; issue 27);
# deflate is what 0.1 wrote, for readers whose GDAL predates zstd (2.3); none is fastest, 3x larger
COMPRESSION: dict[str, dict[str, object]] = {
    "zstd": {"compress": "zstd", "zstd_level": 1, "predictor": 2},
    "deflate": {"compress": "deflate", "predictor": 3},
    "none": {},
}
# tiles read in one call: at most UNIT_TILES of a tile row, and UNIT_BYTES of padded heights
UNIT_TILES = 4
UNIT_BYTES = 256 * 2**20


@dataclass(frozen=True)
class TruthSummary:
    """What a truth run produced."""

    out: Path
    shape: tuple[int, int]
    gsd_m: float
    n_valid: int
    n_safe: int


def truth_file(
    dem_path: str | Path,
    out_path: str | Path,
    lander: LanderProfile,
    definition: str = "pads-v2",
    gsd_m: float | None = None,
    shadow_path: str | Path | None = None,
    step_deg: float = DEFAULT_STEP_DEG,
    tile: int = 1024,
    progress: Callable[[int, int], None] | None = None,
    bbox: tuple[float, float, float, float] | None = None,
    body: str | None = None,
    compress: str = "zstd",
) -> TruthSummary:
    """Compute truth for the DEM at ``dem_path`` and write a 4-band GeoTIFF to ``out_path``.

    Bands (float32, described): slope_deg, roughness_m (NaN where invalid), safe and
    valid (0/1). Heights are physical (the loaders' quirk table applied: a radius stored
    as the band offset is the reference, not a height); a datum shift changes no truth.
    ``shadow_path`` is a 0/1 raster on the DEM's grid; ``bbox`` (west, south, east, north;
    deg) limits the output to that region of the product; ``body`` (moon, mars, earth)
    is checked against the product's CRS and label (default: what they say); ``compress`` is
    the output codec (:data:`COMPRESSION`).
    """
    if tile < 16:
        raise InputError(f"tile must be at least 16 px, got {tile}")
    if compress not in COMPRESSION:
        raise InputError(f"unknown compression {compress!r}; use one of {', '.join(COMPRESSION)}")
    # GDAL's block cache defaults to 5 % of RAM; a unit at a time needs far less. No
    # GDAL_NUM_THREADS here: it also decodes the DEM's blocks on threads, which for a striped
    # GeoTIFF of one-line strips took twice as long (the writer's own NUM_THREADS compresses)
    env = rasterio.Env(GDAL_CACHEMAX=256)
    with env, open_dem(dem_path, gsd_m, bbox, body=body) as dem:
        return _truth_file(dem, out_path, lander, definition, shadow_path, step_deg, tile, progress, compress)


def _truth_file(
    dem: DemSource,
    out_path: str | Path,
    lander: LanderProfile,
    definition: str,
    shadow_path: str | Path | None,
    step_deg: float,
    tile: int,
    progress: Callable[[int, int], None] | None,
    compress: str = "zstd",
) -> TruthSummary:
    gsd = metric_spacing(dem)
    try:
        grid = footprint_grid(lander, gsd)
    except InputError as err:
        raise InputError(f"{dem.path}: {err}") from None
    check_true_scale(dem)
    halo = grid.halo
    row0, col0, height, width = region_window(dem)
    if min(height, width) < 2 * halo + 1:
        raise InputError(
            f"{dem.path}: DEM of {height}x{width} px is smaller than the "
            f"{2 * halo + 1} px footprint of {lander.name!r} at {gsd:g} m/px"
        )
    shadow_src = _open_shadow(shadow_path, dem.src) if shadow_path is not None else None
    # the output is on the product's own grid and CRS (the quirk-corrected one), cut to the region
    crs = CRS.from_wkt(dem.info.crs) if dem.info.crs else None
    transform = dem.src.transform @ Affine.translation(col0, row0)
    profile = {
        "driver": "GTiff", "width": width, "height": height, "count": len(BANDS), "dtype": "float32",
        "crs": crs, "transform": transform, "nodata": None,
        "tiled": True, "blockxsize": 256, "blockysize": 256, **COMPRESSION[compress],
        "interleave": "band", "BIGTIFF": "IF_SAFER", "num_threads": "ALL_CPUS",
    }  # fmt: skip
    n_valid = n_safe = 0
    windows = tile_windows(height, width, tile)
    units = _read_units(windows, halo)
    try:
        with atomic_path(out_path, suffix=".tif") as tmp:
            with rasterio.open(tmp, "w", **profile) as dst:
                for i, name in enumerate(BANDS, start=1):
                    dst.set_band_description(i, name)
                dst.update_tags(
                    hdabench_truth=DEFINITION_VERSIONS[definition],
                    lander=lander.name,
                    gsd_m=repr(gsd),
                    orientation_step_deg=repr(step_deg),
                )
                # reads and writes run between the kernels, not beside them: the kernels' threads
                # are statically scheduled over both cores, so a reader or writer thread beside
                # them stalled every parallel loop (the run took 2 s longer at 4096^2 on 2 cores)
                done = 0
                for unit in units:
                    z_unit, shade_unit = _read_unit(dem, shadow_src, unit, row0, col0, halo)
                    c_first = unit[0][1]
                    for r, c, h, w in unit:
                        cut = np.s_[:, c - c_first : c - c_first + w + 2 * halo]
                        shade = None if shade_unit is None else shade_unit[cut]
                        tm = truth_padded(z_unit[cut], lander, grid, definition, shade, step_deg)
                        # all bands of a window in one write: no block is compressed twice
                        bands = np.stack([tm.slope_deg, tm.roughness_m, tm.safe, tm.valid]).astype(np.float32)
                        dst.write(bands, window=Window(c, r, w, h))
                        n_valid += int(tm.valid.sum())
                        n_safe += int(tm.safe.sum())
                        del tm, bands
                        release_freed_memory()
                        done += 1
                        if progress is not None:
                            progress(done, len(windows))
                    del z_unit, shade_unit
            if n_valid == 0:
                raise InputError(
                    f"{dem.path}: no landing centre has a whole {lander.name!r} footprint of "
                    "valid data (all no-data, or holes everywhere)"
                )
    finally:
        if shadow_src is not None:
            shadow_src.close()
    return TruthSummary(Path(out_path), (height, width), gsd, n_valid, n_safe)


Window4 = tuple[int, int, int, int]


def _read_units(windows: list[Window4], halo: int) -> list[list[Window4]]:
    """Tiles grouped into read units: up to :data:`UNIT_TILES` neighbours of one tile row
    whose padded heights fit :data:`UNIT_BYTES` together. A unit is read in one call, so a
    product stored in whole lines (a striped GeoTIFF, a PDS image) has each line fetched
    once per unit, not once per tile (at 4096^2 with one-line strips: 0.3 s instead of
    0.95 s); memory stays a few tiles, whatever the DEM's width."""
    units: list[list[Window4]] = []
    for win in windows:
        r, c, _, w = win
        if units:
            last = units[-1]
            r0, c0, h0, _ = last[0]
            span = c + w - c0 + 2 * halo
            if r0 == r and len(last) < UNIT_TILES and (h0 + 2 * halo) * span * 8 <= UNIT_BYTES:
                last.append(win)
                continue
        units.append([win])
    return units


def _read_unit(
    dem: DemSource,
    shadow_src: rasterio.DatasetReader | None,
    unit: list[Window4],
    row0: int,
    col0: int,
    halo: int,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The padded heights (and shadow mask) of one read unit, its first tile's left halo
    at column 0."""
    r, c, h, _ = unit[0]
    span = unit[-1][1] + unit[-1][3] - c
    z = read_window(dem, row0 + r, col0 + c, h, span, halo)
    shade = None
    if shadow_src is not None:
        shade = _read_mask(shadow_src, row0 + r, col0 + c, h, span, halo) > 0.5
    return z, shade


def _read_mask(src: rasterio.DatasetReader, row: int, col: int, h: int, w: int, halo: int) -> np.ndarray:
    """A 0/1 mask window grown by ``halo`` (0 off the raster and at no-data)."""
    out = np.zeros((h + 2 * halo, w + 2 * halo), np.float64)
    r0, c0 = row - halo, col - halo
    rr0, cc0 = max(r0, 0), max(c0, 0)
    rr1, cc1 = min(r0 + out.shape[0], src.height), min(c0 + out.shape[1], src.width)
    if rr1 > rr0 and cc1 > cc0:
        data = src.read(1, window=Window(cc0, rr0, cc1 - cc0, rr1 - rr0), masked=True)
        out[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0] = np.ma.filled(data.astype(np.float64), 0.0)
    return out


def _open_shadow(path: str | Path, dem: rasterio.DatasetReader) -> rasterio.DatasetReader:
    try:
        s = rasterio.open(path)
    except RasterioIOError as err:
        raise InputError(f"{path}: cannot read shadow mask ({err})") from None
    if (s.height, s.width) != (dem.height, dem.width) or not s.transform.almost_equals(dem.transform):
        s.close()
        raise InputError(f"{path}: shadow mask is not on the DEM's grid (shape and transform must match)")
    return s
