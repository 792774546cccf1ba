"""``hdabench ingest``: real DEM products -> a suite of tiled, labelled scenes.

The DEM is read tile by tile (windowed reads; never whole), in physical metres
(:mod:`.product`, quirks applied). Tiles are laid on the output grid: the DEM's own
posts, or ``target_gsd_m`` pixels, in which case each tile's source window (plus a
2-post margin) is resampled onto the tile grid with :func:`rasterio.warp.reproject`
(cubic when upsampling, average when downsampling). Each tile of ``tile`` x ``tile`` px
(``overlap`` px shared with its neighbours) whose no-data fraction is at most
``max_nodata`` becomes a scene; the others are skipped and counted. With ``augment``
(a terrain class name) the tile gets the sub-resolution craters and rocks of that class
(:mod:`hdabench.synth.augment`), recorded as the scene's labels. Truth (``pads`` by
default) and cast shadow come from the final DEM; the image is the given ortho image
resampled onto the tile grid (through the loaders, so its label and quirks count), or,
without one, rendered from the DEM (lunar-Lambert, cast shadows) with the product's sun
geometry when the label has it, else the ``--sun-*`` options. Provenance records the
product ids, the sha256 of every source file, the window and the tile's centre
latitude/longitude. The folder gets a ``suite.json`` like a built suite, so
``hdabench eval METHOD --suite DIR`` runs on it.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
from affine import Affine
from hdabench.loaders.product import ProductInfo, lat_lon, open_product, read_physical
from numpy.typing import NDArray
from rasterio.crs import CRS
from rasterio.warp import Resampling, reproject, transform_bounds
from rasterio.windows import Window, from_bounds
from scipy.ndimage import gaussian_filter, map_coordinates

from hdabench import __version__
from hdabench.atomic import write_text_atomic
from hdabench.crs import local_metric_crs
from hdabench.errors import InputError, did_you_mean
from hdabench.landers import get_lander
from hdabench.render.photometry import reflectance
from hdabench.render.shadows import cast_shadows
from hdabench.scene import FeatureTable, Provenance, Scene, Sun, TruthLayers
from hdabench.scene_io import sha256_file, write_scene
from hdabench.suites import MOON_CLASSES
from hdabench.synth.augment import augment_dem
from hdabench.synth.terrain import TerrainClass
from hdabench.truth import compute_truth
from hdabench.truth.compute import DEFINITION_VERSIONS

GENERATOR = "hdabench.loaders.ingest"
MARGIN_POSTS = 2  # source posts read beyond a tile for resampling
CACHE_MB = 64  # GDAL block cache during an ingest


@dataclass(frozen=True)
class IngestReport:
    """What an ingest produced."""

    folder: Path
    scenes: list[str]
    skipped_nodata: int


@dataclass(frozen=True)
class _Grid:
    """A product's metric grid: CRS, transform of its posts, post spacing (m)."""

    crs: CRS
    transform: Affine
    gsd_m: float
    georeferenced: bool


def _tiles(rows: int, cols: int, tile: int, overlap: int) -> list[Window]:
    step = tile - overlap
    starts_r = list(range(0, max(rows - tile, 0) + 1, step)) or [0]
    starts_c = list(range(0, max(cols - tile, 0) + 1, step)) or [0]
    return [Window(c, r, min(tile, cols - c), min(tile, rows - r)) for r in starts_r for c in starts_c]


def terrain_class(name: str) -> TerrainClass:
    """A synthetic terrain class by name (those of synth-moon-v1)."""
    by_name = {tc.name: tc for tc in MOON_CLASSES}
    if name not in by_name:
        raise InputError(f"unknown terrain class {name!r} for --augment{did_you_mean(name, list(by_name))}")
    return by_name[name]


def ingest(
    products: list[str | Path],
    out: str | Path,
    image: str | Path | None = None,
    gsd_m: float | None = None,
    tile: int = 1024,
    overlap: int = 0,
    lander: str = "nova-c",
    definition: str = "pads",
    sun_elevation_deg: float | None = None,
    sun_azimuth_deg: float | None = None,
    max_nodata: float = 0.5,
    target_gsd_m: float | None = None,
    augment: str | None = None,
    seed: int = 0,
    log: Callable[[str], None] = print,
) -> IngestReport:
    """Ingest DEM ``products`` into a suite folder ``out`` (see the module docstring)."""
    # GDAL's block cache defaults to 5 % of RAM and would keep every block read: with it,
    # memory grows with the product. A few tiles' worth is all windowed reads need.
    with rasterio.Env(GDAL_CACHEMAX=CACHE_MB):
        return _ingest(
            products, Path(out), image, gsd_m, tile, overlap, lander, definition, sun_elevation_deg,
            sun_azimuth_deg, max_nodata, target_gsd_m, augment, seed, log,
        )  # fmt: skip


def _ingest(
    products: list[str | Path], folder: Path, image: str | Path | None, gsd_m: float | None, tile: int,
    overlap: int, lander: str, definition: str, sun_elevation_deg: float | None,
    sun_azimuth_deg: float | None, max_nodata: float, target_gsd_m: float | None, augment: str | None,
    seed: int, log: Callable[[str], None],
) -> IngestReport:  # fmt: skip
    if tile < 32:
        raise InputError(f"--tile must be at least 32 px, got {tile}")
    if not 0 <= overlap < tile:
        raise InputError(f"--overlap must be in [0, tile), got {overlap}")
    if not 0 <= max_nodata < 1:
        raise InputError(f"max no-data fraction must be in [0, 1), got {max_nodata}")
    if target_gsd_m is not None and not target_gsd_m > 0:
        raise InputError(f"--target-gsd must be > 0 m, got {target_gsd_m}")
    tc = terrain_class(augment) if augment else None
    prof = get_lander(lander)
    if (folder / "suite.json").exists():
        meta = json.loads((folder / "suite.json").read_text(encoding="utf-8"))
        if meta.get("generator") != GENERATOR:
            raise InputError(f"{folder} holds a built suite ({meta.get('name')}); choose another --out")
    scenes_dir = folder / "scenes"
    scenes_dir.mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    skipped = 0
    for n_product, product in enumerate(products):
        src, info, phys = open_product(product)
        with src:
            if info.kind != "dem" and (info.format != "raster" or info.dtype in ("uint8", "int8")):
                # a label that says image, or 8-bit pixels, is no DEM; an unlabelled raster of
                # heights (a GeoTIFF DEM of any name) is taken as the user says
                raise InputError(f"{product}: is an {info.kind}, not a DEM; pass it with --image")
            grid = _grid(src, info, product, gsd_m)
            out_gsd = target_gsd_m or grid.gsd_m
            if tc is not None and out_gsd > grid.gsd_m:
                raise InputError(
                    f"{product}: --augment needs --target-gsd finer than the DEM's {grid.gsd_m:g} m posts"
                )
            ratio = grid.gsd_m / out_gsd  # output pixels per source post
            rows, cols = math.floor(src.height * ratio + 1e-9), math.floor(src.width * ratio + 1e-9)
            if min(rows, cols) < 32:
                raise InputError(f"{product}: only {rows} x {cols} px at {out_gsd:g} m; need 32 at least")
            elev = (
                sun_elevation_deg
                if sun_elevation_deg is not None
                else (90.0 - info.incidence_deg if info.incidence_deg is not None else 10.0)
            )
            az = (
                sun_azimuth_deg
                if sun_azimuth_deg is not None
                else (info.sun_azimuth_deg if info.sun_azimuth_deg is not None else 270.0)
            )
            hashes = {Path(f).name: sha256_file(Path(f)) for f in _source_files(src, product)}
            stem = Path(product).stem.lower().replace("_", "-").replace(".", "-")[:40]
            for k, win in enumerate(_tiles(rows, cols, tile, overlap)):
                tr = grid.transform @ Affine.translation(win.col_off / ratio, win.row_off / ratio)
                tr = tr @ Affine.scale(1.0 / ratio)
                read = _read_tile(src, phys, grid, win, ratio, tr)
                if float(np.mean(~np.isfinite(read))) > max_nodata:
                    skipped += 1
                    continue
                craters, rocks, aug = FeatureTable.empty(), FeatureTable.empty(), None
                dem = read.astype(np.float32)
                if tc is not None:
                    rng = np.random.default_rng([seed, n_product, k])
                    terrain, ranges = augment_dem(read, out_gsd, grid.gsd_m, tc, rng)
                    dem, craters, rocks = terrain.dem_m, terrain.craters, terrain.rocks
                    aug = {
                        "terrain_class": tc.name, "crater_d_m": ranges.crater_d_m,
                        "rock_d_m": ranges.rock_d_m, "n_craters": len(craters.x), "n_rocks": len(rocks.x),
                    }  # fmt: skip
                t = compute_truth(dem, out_gsd, prof, definition)
                filled = np.where(np.isfinite(dem), dem, np.nanmedian(dem)).astype(np.float64)
                shadow = cast_shadows(filled, out_gsd, 90.0 - elev, az) & np.isfinite(dem)
                img = (
                    _tile_image(image, tr, grid.crs, dem.shape)
                    if image
                    else _render(filled, out_gsd, elev, az, shadow)
                )
                cx, cy = tr @ (win.width / 2.0, win.height / 2.0)
                lat, lon = lat_lon(grid.crs, info.body, cx, cy) if grid.georeferenced else (None, None)
                sid = f"{stem}-r{int(win.row_off):05d}-c{int(win.col_off):05d}"
                params = {
                    "source_sha256": hashes,
                    "window": [_px(win.row_off / ratio), _px(win.col_off / ratio), _px(win.height / ratio),
                               _px(win.width / ratio)],
                    "source_gsd_m": grid.gsd_m, "center_lat_deg": lat, "center_lon_deg": lon,
                    "image": str(image) if image else None, "augment": aug,
                }  # fmt: skip
                scene = Scene(
                    id=sid, body=info.body or "moon", gsd_m=float(out_gsd), crs_wkt=grid.crs.to_wkt(),
                    transform=tuple(tr)[:6], sun=Sun(90.0 - elev, az), image=img, lander=prof.name,
                    truth=TruthLayers(dem, t.slope_deg, t.roughness_m, shadow, t.valid, t.safe, prof.name,
                                      DEFINITION_VERSIONS[definition]),
                    craters=craters, rocks=rocks,
                    provenance=Provenance(
                        GENERATOR, __version__, seed if tc is not None else None,
                        sources=tuple(s for s in (info.product_id, Path(product).name) if s), params=params,
                    ),
                )  # fmt: skip
                d = write_scene(scene, scenes_dir)
                entries.append(
                    {
                        "id": sid,
                        "split": "test",
                        "terrain": f"real+{tc.name}" if tc is not None else "real",
                        "sun_elevation_deg": elev,
                        "scene_sha256": hashlib.sha256((d / "scene.json").read_bytes()).hexdigest(),
                    }
                )
    if not entries:
        raise InputError(f"no tile with at most {max_nodata:.0%} no-data in {', '.join(map(str, products))}")
    ids = [str(e["id"]) for e in entries]
    digest = hashlib.sha256("".join(str(e["scene_sha256"]) for e in entries).encode()).hexdigest()
    meta = {
        "format": "hdabench-suite-1",
        "name": f"ingest-{Path(products[0]).stem.lower()}",
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": seed if tc is not None else None,
        "lander": prof.name,
        "truth_definition": definition,
        "target_gsd_m": target_gsd_m,
        "augment": tc.name if tc is not None else None,
        "complete": True,
        "scenes": entries,
        "splits": {"train": [], "val": [], "test": ids},
        "sha256": digest,
        "skipped_nodata_tiles": skipped,
    }
    write_text_atomic(folder / "suite.json", json.dumps(meta, indent=1))
    log(f"{folder}: {len(entries)} scenes, {skipped} tiles skipped (no-data > {max_nodata:.0%})")
    return IngestReport(folder, ids, skipped)


def _px(v: float) -> float | int:
    """A window coordinate in source posts: an int when whole."""
    return round(v) if abs(v - round(v)) < 1e-9 else round(v, 6)


def _source_files(src: Any, product: str | Path) -> list[str]:
    """The files GDAL reads for a product (label and data), else the product itself."""
    files = [f for f in (getattr(src, "files", None) or []) if Path(f).is_file()]
    return files or [str(product)]


def _grid(src: Any, info: ProductInfo, product: str | Path, gsd_m: float | None) -> _Grid:
    """The metric grid of a product: its projected CRS, or a local frame with ``gsd_m``."""
    crs = CRS.from_wkt(info.crs) if info.crs else None
    if crs is not None and crs.is_projected and gsd_m is None and info.gsd_m:
        return _Grid(crs, src.transform, float(info.gsd_m), True)
    gsd = gsd_m or (info.gsd_m if crs is None else None)
    if gsd is None:
        raise InputError(f"{product}: pixel size in metres unknown (no metric CRS); pass --gsd METRES")
    return _Grid(local_metric_crs(info.body or "moon", 0.0, 0.0), Affine(gsd, 0, 0, 0, -gsd, 0), gsd, False)


def _read_tile(
    src: Any, phys: Any, grid: _Grid, win: Window, ratio: float, tr: Affine
) -> NDArray[np.float64]:
    """The DEM (m, NaN = no data) on the tile grid: a direct windowed read at the source
    posts, else the source window plus a margin resampled onto the tile grid."""
    if ratio == 1.0:
        return read_physical(src, phys, win)
    c0 = max(math.floor(win.col_off / ratio) - MARGIN_POSTS, 0)
    r0 = max(math.floor(win.row_off / ratio) - MARGIN_POSTS, 0)
    c1 = min(math.ceil((win.col_off + win.width) / ratio) + MARGIN_POSTS, src.width)
    r1 = min(math.ceil((win.row_off + win.height) / ratio) + MARGIN_POSTS, src.height)
    arr = read_physical(src, phys, Window(c0, r0, c1 - c0, r1 - r0))
    # centre of output pixel i in source post coordinates of the window read
    rows = (win.row_off + np.arange(int(win.height)) + 0.5) / ratio - 0.5 - r0
    cols = (win.col_off + np.arange(int(win.width)) + 0.5) / ratio - 0.5 - c0
    return resample(arr, rows, cols, ratio)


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


def _render(dem: np.ndarray, gsd: float, elev: float, az: float, shadow: np.ndarray) -> np.ndarray:
    img = reflectance(dem, gsd, 90.0 - elev, az, "lunar-lambert", 0.12)
    img[shadow] = 0.0
    return np.clip(img / 0.25, 0.0, 1.0).astype(np.float32)


def _tile_image(path: str | Path, transform: Affine, crs: CRS, shape: tuple[int, int]) -> np.ndarray:
    """The ortho image resampled (bilinear) onto a tile grid, read through the loaders (label,
    quirks, no-data) in a window around the tile only; outside it, NaN -> 0; stretched to
    0..1 between its 0.1 and 99.9 percentiles."""
    src, info, phys = open_product(path)
    with src:
        if info.crs is None:
            raise InputError(f"{path}: the ortho image has no CRS, so it cannot be placed on the DEM grid")
        icrs = CRS.from_wkt(info.crs)
        h, w = shape
        left, top = transform @ (0, 0)
        right, bottom = transform @ (w, h)
        bounds = transform_bounds(
            crs, icrs, min(left, right), min(top, bottom), max(left, right), max(top, bottom)
        )
        win = from_bounds(*bounds, transform=src.transform)
        c0, r0 = max(math.floor(win.col_off) - 2, 0), max(math.floor(win.row_off) - 2, 0)
        c1 = min(math.ceil(win.col_off + win.width) + 2, src.width)
        r1 = min(math.ceil(win.row_off + win.height) + 2, src.height)
        if c1 <= c0 or r1 <= r0:
            raise InputError(f"{path}: the ortho image does not overlap the DEM tile")
        arr = read_physical(src, phys, Window(c0, r0, c1 - c0, r1 - r0))
        dst = np.full(shape, np.nan, np.float64)
        reproject(
            source=arr, destination=dst, src_transform=src.transform @ Affine.translation(c0, r0),
            src_crs=icrs, dst_transform=transform, dst_crs=crs, src_nodata=np.nan, dst_nodata=np.nan,
            resampling=Resampling.bilinear,
        )  # fmt: skip
    finite = np.isfinite(dst)
    if not finite.any():
        raise InputError(f"{path}: the ortho image does not overlap the DEM tile")
    lo, hi = np.percentile(dst[finite], [0.1, 99.9])
    out = np.clip((dst - lo) / (hi - lo), 0, 1) if hi > lo else np.zeros(shape)
    return np.where(finite, out, 0.0).astype(np.float32)
