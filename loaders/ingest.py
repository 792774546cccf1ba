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
``hdabench eval METHOD --suite DIR`` runs on it. The tiles' scenes are made here, on a
local process pool or on a Dask cluster (:mod:`.ingest_scenes`), with the same result.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import rasterio

from hdabench import __version__
from hdabench.exec.procs import FolderLock, resolve_workers
from hdabench.io.manifest import FORMAT, SuiteManifest
from hdabench.loaders.dem import open_dem
from hdabench.loaders.grid import TileSpec
from hdabench.loaders.ingest_plan import (
    IngestOptions,
    ProductPlan,
    plan_product,
    source_files,
    sun_of,
    terrain_class,
)
from hdabench.loaders.ingest_scenes import (
    CACHE_MB,
    GENERATOR,
    Opened,
    ProductWork,
    TileResult,
    photometry_of,
    px,
    run_tiles,
    suite_entry,
)
from hdabench.loaders.ortho import Ortho, open_ortho
from hdabench.loaders.sequence import read_sequence
from hdabench.model.landers import get_lander
from hdabench.util.errors import InputError
from hdabench.util.hashing import sha256_file

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


@dataclass(frozen=True)
class IngestReport:
    """What an ingest produced."""

    folder: Path
    scenes: list[str]
    skipped_nodata: int


def ingest(
    products: list[str | Path],
    out: str | Path,
    image: str | Path | None = None,
    gsd_m: float | None = None,
    tile: int = 1024,
    overlap: int = 0,
    lander: str = "nova-c",
    definition: str = "pads-v2",
    sun_elevation_deg: float | None = None,
    sun_azimuth_deg: float | None = None,
    max_nodata: float = 0.5,
    target_gsd_m: float | None = None,
    augment: str | None = None,
    seed: int = 0,
    log: Callable[[str], None] = print,
    bbox: tuple[float, float, float, float] | None = None,
    name: str | None = None,
    splits: tuple[float, float, float] | None = None,
    split_seed: int = 0,
    frames_dir: str | Path | None = None,
    poses_dir: str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    body: str | None = None,
    image_band: str | None = None,
) -> IngestReport:
    """Ingest DEM ``products`` into a suite folder ``out`` (see the module docstring);
    ``bbox`` (west, south, east, north; deg) limits it to part of each product. ``name``
    names the suite (default ``ingest-<first product>``). ``splits`` (train, val, test
    fractions summing to 1) assigns scenes to splits by a permutation seeded with
    ``split_seed``; without it every scene is in the test split. ``frames_dir`` and
    ``poses_dir`` attach a descent sequence (:mod:`hdabench.loaders.sequence`) to every tile
    that at least two of its frames see (tiles no frame pair sees are left out).

    ``workers`` processes make the tiles' scenes (0: all CPUs), or the Dask cluster at
    ``scheduler`` does, whose workers must see the products and ``out`` at the same paths;
    the scenes are the same either way (:mod:`.ingest_scenes`). ``body`` (moon, mars or
    earth) is the body the products are on; by default their CRS's ellipsoid (or IAU code)
    or label says, and a product that says another body is refused. ``image_band`` picks
    the band(s) of a multi-band ``image`` (:func:`~hdabench.loaders.ortho.image_bands`)."""
    if (frames_dir is None) != (poses_dir is None):
        raise InputError("--frames and --poses go together: the frames and the COLMAP model of their poses")
    if frames_dir is not None and len(products) != 1:
        raise InputError(f"--frames: a descent sequence belongs to one DEM product, got {len(products)}")
    sequence = (
        read_sequence(frames_dir, poses_dir) if frames_dir is not None and poses_dir is not None else None
    )
    if splits is not None and (len(splits) != 3 or min(splits) < 0 or abs(sum(splits) - 1.0) > 1e-6):
        raise InputError(f"--splits needs three fractions train,val,test that sum to 1, got {splits}")
    if name is not None and not _NAME.match(name):
        raise InputError(f"--name {name!r}: use 1-64 of [A-Za-z0-9._-], starting alphanumeric")
    resolve_workers(workers, 1)  # refuses a bad count before anything is read
    if tile < 32:
        raise InputError(f"--tile must be at least 32 px, got {tile}")
    if not 0 <= overlap < tile:
        raise InputError(f"--overlap must be in [0, tile), got {overlap}")
    if not 0 <= max_nodata < 1:
        raise InputError(f"max no-data fraction must be in [0, 1), got {max_nodata}")
    if target_gsd_m is not None and not target_gsd_m > 0:
        raise InputError(f"--target-gsd must be > 0 m, got {target_gsd_m}")
    opts = IngestOptions(
        str(image) if image else None, gsd_m, tile, overlap, get_lander(lander), definition,
        sun_elevation_deg, sun_azimuth_deg, max_nodata, target_gsd_m,
        terrain_class(augment) if augment else None, seed, bbox, sequence, body,
        image_band,
    )  # fmt: skip
    # GDAL's block cache defaults to 5 % of RAM and would keep every block read: with it,
    # memory grows with the product. A few tiles' worth is all windowed reads need.
    with rasterio.Env(GDAL_CACHEMAX=CACHE_MB):
        return _ingest(
            [str(p) for p in products], Path(out), opts, log, _Naming(name, splits, split_seed),
            _Run(workers, scheduler),
        )  # fmt: skip


@dataclass(frozen=True)
class _Run:
    """Who makes the scenes (never part of what they are)."""

    workers: int
    scheduler: str | None


@dataclass(frozen=True)
class _Naming:
    """What only the suite.json gets: its name and the split of every scene."""

    name: str | None
    splits: tuple[float, float, float] | None
    split_seed: int

    def assign(self, ids: list[str]) -> dict[str, list[str]]:
        """train / val / test ids: all test, or a seeded permutation cut by the fractions."""
        if self.splits is None:
            return {"train": [], "val": [], "test": list(ids)}
        order = np.random.default_rng(self.split_seed).permutation(len(ids))
        n_train = round(self.splits[0] * len(ids))
        n_val = round(self.splits[1] * len(ids))
        of = {ids[i]: ("train" if k < n_train else "val" if k < n_train + n_val else "test")
              for k, i in enumerate(order)}  # fmt: skip
        return {s: [i for i in ids if of[i] == s] for s in ("train", "val", "test")}


def _ingest(
    products: list[str], folder: Path, opts: IngestOptions, log: Callable[[str], None], naming: _Naming,
    run: _Run,
) -> IngestReport:  # fmt: skip
    if (folder / "suite.json").exists():
        meta = json.loads((folder / "suite.json").read_text(encoding="utf-8"))
        if meta.get("generator") != GENERATOR:
            raise InputError(f"{folder} holds a built suite ({meta.get('name')}); choose another --out")
    # every product is opened and planned before anything is written: a bad one fails the
    # ingest with its own message and leaves the folder as it was
    plans = [plan_product(p, opts) for p in products]
    for plan in plans:
        if opts.target_gsd_m is not None and plan.source_gsd / opts.target_gsd_m > 10:
            log(
                f"warning: {plan.product}: --target-gsd {opts.target_gsd_m:g} m upsamples its "
                f"{plan.source_gsd:.3g} m posts {plan.source_gsd / opts.target_gsd_m:.0f}x: the terrain "
                "between posts is interpolated (and, with --augment, synthetic), not measured"
            )
    ortho = open_ortho(opts.image, opts.image_band) if opts.image else None
    if ortho is not None:
        log(f"{opts.image}: the image is {ortho.used}")
    try:
        with FolderLock(folder, "suite"):  # one writer per suite folder
            return _write_suite(products, folder, plans, opts, ortho, log, naming, run)
    finally:
        if ortho is not None:
            ortho.src.close()


def _write_suite(
    products: list[str], folder: Path, plans: list[ProductPlan], opts: IngestOptions, ortho: Ortho | None,
    log: Callable[[str], None], naming: _Naming, run: _Run,
) -> IngestReport:  # fmt: skip
    """Write every product's scenes and the suite.json (all checks done)."""
    image_sha = sha256_file(Path(opts.image)) if opts.image else None
    scenes_dir = folder / "scenes"
    scenes_dir.mkdir(parents=True, exist_ok=True)
    entries: list[dict[str, Any]] = []
    skipped = resumed = 0
    stems: set[str] = set()
    features = 0  # craters and rocks added by --augment, over all scenes
    for n_product, plan in enumerate(plans):
        stem = Path(plan.product).stem.lower().replace("_", "-").replace(".", "-")[:40]
        if stem in stems:  # two products of the same name: keep their scene ids apart
            stem = f"{stem}-{n_product}"
        stems.add(stem)
        got, n_skipped, n_resumed, n_feat = _product_scenes(
            plan, n_product, stem, opts, ortho, image_sha, scenes_dir, log, run
        )
        entries += got
        skipped += n_skipped
        resumed += n_resumed
        features += n_feat
    if not entries and opts.sequence is not None:
        raise InputError(
            f"no tile of {', '.join(products)} is seen by two frames of the sequence: are the poses in "
            "the DEM's CRS (x east and y north in its metres, z its heights; x_cam = R X + t)?"
        )
    if not entries:
        raise InputError(f"no tile with at most {opts.max_nodata:.0%} no-data in {', '.join(products)}")
    ids = [str(e["id"]) for e in entries]
    split_ids = naming.assign(ids)
    of = {i: s for s, members in split_ids.items() for i in members}
    for e in entries:
        e["split"] = of[str(e["id"])]
    if opts.terrain is not None and features == 0:
        log(f"warning: --augment {opts.terrain.name} added no crater or rock to any scene "
            "(the DEM's posts are already finer than its features)")  # fmt: skip
    head = {
        "format": FORMAT,
        "name": naming.name or f"ingest-{Path(products[0]).stem.lower()}",
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": opts.seed if opts.terrain is not None else None,
        "lander": opts.lander.name,
        "truth_definition": opts.definition,
        "target_gsd_m": opts.target_gsd_m,
        "augment": opts.terrain.name if opts.terrain is not None else None,
    }
    tail = {
        "skipped_nodata_tiles": skipped,
        **({"frames": len(opts.sequence.frames), "frame_px": list(opts.sequence.frames[0].image.shape)}
           if opts.sequence is not None else {}),
    }  # fmt: skip
    fractions = list(naming.splits) if naming.splits is not None else None
    SuiteManifest(
        head, entries, split_ids, tail, by_fractions=True, split_fractions=fractions,
        split_seed=naming.split_seed if naming.splits is not None else None,
    ).write(folder)  # fmt: skip
    stale = sorted({p.name for p in scenes_dir.iterdir() if p.is_dir()} - set(ids))
    log(
        f"{folder}: {len(entries)} scenes ({resumed} already done), {skipped} tiles skipped "
        f"(no-data > {opts.max_nodata:.0%})"
        + (f"; {len(stale)} scene folders from an earlier ingest are not in this suite" if stale else "")
    )
    return IngestReport(folder, ids, skipped)


def _product_scenes(
    plan: ProductPlan, n_product: int, stem: str, opts: IngestOptions, ortho: Ortho | None,
    image_sha: str | None, scenes_dir: Path, log: Callable[[str], None], run: _Run,
) -> tuple[list[dict[str, Any]], int, int, int]:  # fmt: skip
    """Write the scenes of one product (:mod:`.ingest_scenes`); returns their suite entries in
    tile order and the counts of no-data tiles skipped, of scenes an earlier run had already
    made, and of the craters and rocks ``--augment`` added to them."""
    with open_dem(plan.product, opts.gsd_m, kind=None, body=opts.body) as source:
        image_info = ortho.info if ortho is not None else None
        elev, az, sun_source = sun_of(source.info, image_info, opts.sun_elevation_deg, opts.sun_azimuth_deg)
        defaults = [f"{what} {v:g} deg" for what, v in (("elevation", elev), ("azimuth", az))
                    if sun_source[what] == "default"]  # fmt: skip
        if defaults:
            log(f"{plan.product}: no sun geometry in the label(s); using the default sun "
                f"{', '.join(defaults)} (set --sun-elevation / --sun-azimuth)")  # fmt: skip
        if ortho is None:
            log(
                f"{plan.product}: the image is rendered from the DEM on the {plan.grid.body} with "
                f"{photometry_of(plan.grid.body)} photometry, sun elevation {elev:g} deg, azimuth {az:g} deg"
            )
        hashes = {Path(f).name: sha256_file(Path(f)) for f in source_files(source.src, plan.product)}
        work = ProductWork(
            plan, n_product, stem, opts, opts.key(hashes, n_product, (elev, az), image_sha), hashes,
            (elev, az), sun_source, tuple(s for s in (source.info.product_id, Path(plan.product).name) if s),
            str(scenes_dir),
        )  # fmt: skip
        results: dict[int, TileResult] = {}
        for k, spec in enumerate(plan.tiles):
            done = _done_entry(scenes_dir / work.scene_id(spec), work.key, spec, elev)
            if done is not None:
                results[k] = (k, "done", done[0], done[1])
        todo = [k for k in range(len(plan.tiles)) if k not in results]
        opened = Opened(source.src, source.phys, ortho)
        for result in run_tiles(work, todo, opened, run.workers, run.scheduler, log):
            results[result[0]] = result
    entries = [r[2] for _, r in sorted(results.items()) if r[2] is not None]
    count = {what: sum(r[1] == what for r in results.values()) for what in ("done", "nodata", "unseen")}
    if count["unseen"]:
        log(f"{plan.product}: {count['unseen']} tiles left out: fewer than two frames of the sequence "
            "see them")  # fmt: skip
    return entries, count["nodata"], count["done"], sum(r[3] for r in results.values())


def _done_entry(d: Path, key: str, spec: TileSpec, elev: float) -> tuple[dict[str, Any], int] | None:
    """The entry of a scene an earlier run of the same ingest finished and the number of
    craters and rocks it was augmented with, else None (a scene is written atomically, so
    one that exists is whole; its files are verified on read)."""
    try:
        meta = json.loads((d / "scene.json").read_text(encoding="utf-8"))
        params = meta["provenance"]["params"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if params.get("ingest_key") != key or params.get("window") != [px(v) for v in spec.window]:
        return None
    aug = params.get("augment")
    if not isinstance(aug, dict):
        return suite_entry(d, "real", elev), 0
    n = int(aug.get("n_craters", 0)) + int(aug.get("n_rocks", 0))
    return suite_entry(d, f"real+{aug['terrain_class']}", elev), n
