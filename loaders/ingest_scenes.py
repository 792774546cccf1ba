"""The tiles of an ingest, one scene each: in this process, on a local process pool
(``--workers N``) or on a Dask cluster (``--scheduler tcp://HOST:PORT``).

A tile's scene is a pure function of the product, the options and the tile's index (its
augmentation and rendering noise are seeded with ``[seed, product number, tile index]``),
so the scenes, and the suite's sha256, are the same whichever executor makes them (the
tests compare them). A worker opens the DEM and the ortho image itself, once per product,
reads its tiles' windows with GDAL's block cache capped as in this process, and writes
its scenes into the suite folder (atomically), so the workers must see the products and
the folder at the paths given: the same machine or a shared file system. What every tile
of a product shares (the plan, the options, a descent sequence's frames) is sent to each
worker once: as the pool's initializer argument, or broadcast on the cluster. The main
process gathers each tile's entry and puts them in tile order.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
from numpy.typing import NDArray

from hdabench import __version__
from hdabench.exec.map import map_scenes
from hdabench.exec.procs import resolve_workers
from hdabench.io.manifest import scene_hash
from hdabench.io.scene_io import write_scene
from hdabench.loaders.cutting import read_tile
from hdabench.loaders.dem import open_dem
from hdabench.loaders.grid import TileSpec
from hdabench.loaders.ingest_plan import IngestOptions, ProductPlan
from hdabench.loaders.ortho import Ortho, open_ortho, ortho_tile
from hdabench.loaders.product import lat_lon
from hdabench.loaders.sequence import frames_seeing
from hdabench.model.scene import FeatureTable, Provenance, Scene, SceneInput, Sun, TruthLayers
from hdabench.render.nadir import RENDERER_VERSION
from hdabench.render.shadows import cast_shadows
from hdabench.synth.albedo import render_nadir
from hdabench.synth.augment import augment_dem
from hdabench.truth import compute_truth
from hdabench.truth.compute import DEFINITION_VERSIONS
from hdabench.util import interrupts
from hdabench.util.memory import release_freed_memory

GENERATOR = "hdabench.loaders.ingest"
CACHE_MB = 16  # GDAL block cache during an ingest: a few blocks around one tile window

# (tile index, "scene" | "nodata" | "unseen", suite entry or None, craters + rocks added)
TileResult = tuple[int, str, "dict[str, Any] | None", int]


@dataclass(frozen=True)
class ProductWork:
    """What every tile of one product shares."""

    plan: ProductPlan
    n_product: int
    stem: str
    opts: IngestOptions
    key: str  # the ingest key (IngestOptions.key): a rerun with the same key finds the scenes done
    hashes: dict[str, str]  # sha256 of every source file, by name
    sun: tuple[float, float]  # elevation, azimuth (deg)
    sun_source: dict[str, str]
    sources: tuple[str, ...]  # product ids
    scenes_dir: str

    @property
    def terrain(self) -> str:
        """The terrain class the suite entries name."""
        return "real" if self.opts.terrain is None else f"real+{self.opts.terrain.name}"

    def scene_id(self, spec: TileSpec) -> str:
        return f"{self.stem}-r{spec.row:05d}-c{spec.col:05d}"


@dataclass(frozen=True)
class Opened:
    """A product opened for reading tiles: the dataset, its value mapping, the ortho image."""

    src: Any
    phys: Any
    ortho: Ortho | None


def make_tile(work: ProductWork, k: int, opened: Opened) -> TileResult:
    """Read tile ``k`` of the product and, unless it is mostly no-data (or no two frames of
    the sequence see it), write its scene; what the suite needs of it."""
    plan, opts = work.plan, work.opts
    spec = plan.tiles[k]
    dem = read_tile(opened.src, opened.phys, plan.grid, spec, plan.mode)
    if float(np.mean(~np.isfinite(dem))) > opts.max_nodata:
        return k, "nodata", None, 0
    if opts.sequence is not None:
        cx, cy = spec.transform @ (spec.shape[1] / 2.0, spec.shape[0] / 2.0)
        if frames_seeing(opts.sequence, cx, cy, float(np.nanmedian(dem))) < 2:
            return k, "unseen", None, 0
    params = {
        "ingest_key": work.key, "source_sha256": work.hashes, "window": [px(v) for v in spec.window],
        "tiling": plan.mode, "source_gsd_m": plan.source_gsd, "image": opts.image,
        "renderer": None if opened.ortho is not None else RENDERER_VERSION,
        "photometry": None if opened.ortho is not None else photometry_of(plan.grid.body),
        "sun_source": work.sun_source,
    }  # fmt: skip
    rng = np.random.default_rng([opts.seed, work.n_product, k])
    scene = _tile_scene(work.scene_id(spec), dem, spec, work, opened.ortho, params, rng)
    entry = suite_entry(write_scene(scene, Path(work.scenes_dir)), work.terrain, work.sun[0])
    n_features = len(scene.craters) + len(scene.rocks)
    del scene, dem
    release_freed_memory()
    return k, "scene", entry, n_features


def run_tiles(
    work: ProductWork,
    todo: list[int],
    opened: Opened,
    workers: int,
    scheduler: str | None,
    log: Callable[[str], None],
) -> Iterator[TileResult]:
    """:func:`make_tile` for every tile index in ``todo``, results as they finish: here
    (``workers`` 1), on a local pool (``workers`` > 1; 0 = all CPUs) or on the Dask
    cluster at ``scheduler``."""
    if scheduler:  # the cluster's workers open the product themselves
        for _, result in map_scenes(_worker_tile, [(k,) for k in todo], 1, scheduler, log, shared=work):
            yield result
        return
    if resolve_workers(workers, len(todo), log) == 1:  # here, with the product this process opened
        for k in todo:
            yield make_tile(work, k, opened)
            interrupts.check()  # a Ctrl-C swallowed while a tile was made (hdabench.util.interrupts)
        return
    for _, result in map_scenes(_worker_tile, [(k,) for k in todo], workers, None, None, shared=work):
        yield result


_OPEN: dict[tuple[str, float | None, str | None, str], Opened] = {}  # a worker's open product


def _worker_tile(work: ProductWork, k: int) -> TileResult:
    """One tile on a worker, which keeps the product it last opened open."""
    with rasterio.Env(GDAL_CACHEMAX=CACHE_MB):
        # the ingest key holds the source files' sha256: a product rewritten at the same path
        # on a long-lived cluster worker is opened again
        which = (work.plan.product, work.opts.gsd_m, work.opts.image, work.key)
        if which not in _OPEN:
            for old in _OPEN.values():  # one product open per worker
                _close(old)
            _OPEN.clear()
            dem = open_dem(work.plan.product, work.opts.gsd_m, kind=None, body=work.opts.body)
            try:
                ortho = open_ortho(work.opts.image, work.opts.image_band) if work.opts.image else None
            except BaseException:
                dem.close()
                raise
            _OPEN[which] = Opened(dem.src, dem.phys, ortho)
        return make_tile(work, k, _OPEN[which])


def _close(opened: Opened) -> None:
    with contextlib.suppress(Exception):
        opened.src.close()
    if opened.ortho is not None:
        with contextlib.suppress(Exception):
            opened.ortho.src.close()


def _tile_scene(
    sid: str, read: NDArray[np.float64], spec: TileSpec, work: ProductWork, ortho: Ortho | None,
    params: dict[str, Any], rng: np.random.Generator,
) -> Scene:  # fmt: skip
    """One tile's scene: augmented DEM and labels, truth, cast shadow, image, position."""
    plan, opts = work.plan, work.opts
    elev, az = work.sun
    gsd = plan.out_gsd
    craters, rocks, aug = FeatureTable.empty(), FeatureTable.empty(), None
    dem = read.astype(np.float32)
    if opts.terrain is not None:
        terrain, ranges = augment_dem(read, gsd, plan.source_gsd, opts.terrain, rng)
        dem, craters, rocks = terrain.dem_m, terrain.craters, terrain.rocks
        aug = {
            "terrain_class": opts.terrain.name, "crater_d_m": ranges.crater_d_m,
            "rock_d_m": ranges.rock_d_m, "n_craters": len(craters.x), "n_rocks": len(rocks.x),
        }  # fmt: skip
    t = compute_truth(dem, gsd, opts.lander, opts.definition)
    filled = np.where(np.isfinite(dem), dem, np.nanmedian(dem)).astype(np.float64)
    shadow = cast_shadows(filled, gsd, 90.0 - elev, az) & np.isfinite(dem)
    img = (
        ortho_tile(ortho, spec.transform, spec.crs, dem.shape)
        if ortho is not None
        else render_nadir(filled, gsd, 90.0 - elev, az, shadow, rng, photometry=photometry_of(plan.grid.body))
    )
    cx, cy = spec.transform @ (spec.shape[1] / 2.0, spec.shape[0] / 2.0)
    lat, lon = lat_lon(spec.crs, plan.grid.body, cx, cy) if plan.grid.georeferenced else (None, None)
    return Scene(
        input=SceneInput(
            id=sid, body=plan.grid.body, gsd_m=float(gsd), crs_wkt=spec.crs.to_wkt(),
            transform=tuple(spec.transform)[:6], sun=Sun(90.0 - elev, az), image=img, lander=opts.lander.name,
            frames=opts.sequence.frames if opts.sequence is not None else (),
        ),
        truth=TruthLayers(dem, t.slope_deg, t.roughness_m, shadow, t.valid, t.safe, opts.lander.name,
                          DEFINITION_VERSIONS[opts.definition]),
        craters=craters, rocks=rocks,
        provenance=Provenance(
            GENERATOR, __version__, opts.seed if opts.terrain is not None else None, sources=work.sources,
            params={**params, "center_lat_deg": lat, "center_lon_deg": lon, "augment": aug},
        ),
    )  # fmt: skip


def photometry_of(body: str) -> str:
    """The photometric law a rendered image of a DEM on ``body`` uses: lunar-Lambert
    (McEwen 1991) for regolith-covered bodies, the Moon and Mars; Lambert for the Earth,
    whose analogue sites (vegetation, soil, lidar test fields) lunar photometry does not
    describe."""
    return "lambert" if body == "earth" else "lunar-lambert"


def px(v: float) -> float | int:
    """A window coordinate in source posts: an int when whole."""
    return round(v) if abs(v - round(v)) < 1e-9 else round(v, 6)


def suite_entry(d: Path, terrain: str, elev: float) -> dict[str, Any]:
    """The suite.json entry of a written scene folder."""
    return {
        "id": d.name,
        "split": "test",
        "terrain": terrain,
        "sun_elevation_deg": elev,
        "scene_sha256": scene_hash(d),
    }
