"""Planning an ingest before anything is written: the options that decide its scenes (and
the key that finds them done on a rerun), the sun geometry, and each product's tile layout."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdabench import __version__
from hdabench.loaders.cutting import grid_tiles, warp_tiles
from hdabench.loaders.dem import open_dem
from hdabench.loaders.grid import DISTORTION_TOL, Grid, Region, TileSpec, true_spacing
from hdabench.loaders.product import ProductInfo
from hdabench.loaders.sequence import Sequence
from hdabench.model.landers import LanderProfile
from hdabench.render.nadir import RENDERER_VERSION
from hdabench.synth.classes import TERRAIN_CLASSES
from hdabench.synth.terrain import TerrainClass
from hdabench.truth.compute import footprint_grid
from hdabench.util.errors import InputError, did_you_mean


def terrain_class(name: str) -> TerrainClass:
    """A synthetic terrain class by name (those of synth-moon-v1, and the Mars classes)."""
    by_name = {tc.name: tc for tc in TERRAIN_CLASSES}
    if name not in by_name:
        raise InputError(f"unknown terrain class {name!r} for --augment{did_you_mean(name, list(by_name))}")
    return by_name[name]


@dataclass(frozen=True)
class IngestOptions:
    """Everything but the products that decides an ingest's scenes (see :func:`ingest`)."""

    image: str | None
    gsd_m: float | None
    tile: int
    overlap: int
    lander: LanderProfile
    definition: str
    sun_elevation_deg: float | None
    sun_azimuth_deg: float | None
    max_nodata: float
    target_gsd_m: float | None
    terrain: TerrainClass | None
    seed: int
    bbox: tuple[float, float, float, float] | None
    sequence: Sequence | None = None
    body: str | None = None  # --body; None: the product's CRS or label says
    image_band: str | None = None  # --image-band; None: the only band, or luminance of RGB(A)

    def key(
        self, sources: dict[str, str], n_product: int, sun: tuple[float, float], image_sha: str | None
    ) -> str:
        """What makes a product's scenes: a rerun with the same key finds them done."""
        return hashlib.sha256(json.dumps({
            "version": __version__, "renderer": RENDERER_VERSION, "sources": sources,
            "lander": _lander_key(self.lander),
            "definition": self.definition, "tile": self.tile, "overlap": self.overlap,
            "target_gsd_m": self.target_gsd_m, "gsd_m": self.gsd_m, "seed": self.seed,
            "augment": self.terrain.name if self.terrain else None, "n_product": n_product, "sun": sun,
            "image": image_sha, "max_nodata": self.max_nodata,
            "bbox": list(self.bbox) if self.bbox else None,
            **({"sequence": self.sequence.key()} if self.sequence is not None else {}),
            **({"body": self.body} if self.body is not None else {}),
            **({"image_band": self.image_band} if self.image_band is not None else {}),
        }, sort_keys=True).encode()).hexdigest()  # fmt: skip


def sun_of(
    dem: ProductInfo, image: ProductInfo | None, elevation_deg: float | None, azimuth_deg: float | None
) -> tuple[float, float, dict[str, str]]:
    """Sun elevation and azimuth (deg from north) and where each came from: the options,
    else the ortho image's label (the image shows that illumination, so its shadows must be
    the truth's), else the DEM's label, else 10 deg elevation from the west."""
    elev_from = az_from = "default"
    elev, az = 10.0, 270.0
    for name, info in (("dem label", dem), ("image label", image)):
        if info is not None and info.incidence_deg is not None:
            elev, elev_from = 90.0 - info.incidence_deg, name
        if info is not None and info.sun_azimuth_deg is not None:
            az, az_from = info.sun_azimuth_deg, name
    if elevation_deg is not None:
        elev, elev_from = elevation_deg, "option"
    if azimuth_deg is not None:
        az, az_from = azimuth_deg, "option"
    return elev, az, {"elevation": elev_from, "azimuth": az_from}


def source_files(src: Any, product: str | Path) -> list[str]:
    """The files GDAL reads for a product (label and data), else the product itself."""
    files = [f for f in (getattr(src, "files", None) or []) if Path(f).is_file()]
    return files or [str(product)]


@dataclass(frozen=True)
class ProductPlan:
    """How one product is tiled."""

    product: str
    grid: Grid
    mode: str
    out_gsd: float
    source_gsd: float  # true ground spacing of the source posts (m)
    tiles: list[TileSpec]


def plan_product(product: str, opts: IngestOptions) -> ProductPlan:
    """Open a product, check it is a DEM fit for the options, and lay its tiles (nothing is
    read but the label)."""
    with open_dem(product, opts.gsd_m, opts.bbox, split_at_seam=True, body=opts.body) as dem:
        src, grid = dem.src, dem.grid
        regions: list[Region | None] = list(dem.regions) if opts.bbox else [None]
        warp = dem.scale_error > DISTORTION_TOL  # over the region used: a --bbox near the standard
        # parallel of a global map stays on its own grid
        source_gsd = true_spacing(src, grid, regions[0]) if warp else grid.gsd_m
        out_gsd = opts.target_gsd_m or source_gsd
        if opts.terrain is not None and opts.terrain.craters.body != grid.body:
            same = [tc.name for tc in TERRAIN_CLASSES if tc.craters.body == grid.body]
            raise InputError(
                f"{product}: terrain class {opts.terrain.name!r} is for the {opts.terrain.craters.body}, "
                f"the product is on {grid.body}; "
                + (f"choose one of {', '.join(same)}" if same else f"no terrain class is for the {grid.body}")
            )
        if opts.terrain is not None and out_gsd > source_gsd:
            raise InputError(
                f"{product}: --augment needs --target-gsd finer than the DEM's {source_gsd:g} m posts"
            )
        try:
            footprint_grid(opts.lander, out_gsd)
        except InputError as err:
            raise InputError(f"{product}: {err} (use --target-gsd)") from None
        mode = "warp" if warp else "native" if out_gsd == grid.gsd_m else "resample"
        lay = warp_tiles if warp else grid_tiles
        tiles: list[TileSpec] = []
        for region in regions:  # a box split at a global map's seam: its two parts
            part = lay(src, grid, out_gsd, opts.tile, opts.overlap, region)
            taken = {(t.row, t.col) for t in tiles}
            if any((t.row, t.col) in taken for t in part):
                # warped tiles' ids are offsets from their region's corner: keep the parts apart
                shift = max(t.col + t.shape[1] for t in tiles) + opts.tile
                part = [dataclasses.replace(t, col=t.col + shift) for t in part]
            tiles.extend(part)
        return ProductPlan(product, grid, mode, out_gsd, source_gsd, tiles)


_NOT_SCENE_BITS = ("divert_m", "divert_accel_m_s2", "divert_dv_m_s")  # the lander's reach: no scene bit


def _lander_key(lander: LanderProfile) -> dict[str, Any]:
    """What of a lander profile makes an ingested scene: everything but its reach, so a profile that
    gains a reach field keeps finding its scenes done (the ``landing`` track's divert fields and
    their notes were added after ``divert_m``, whose note stays, as it always was)."""
    d = {k: v for k, v in lander.to_dict().items() if k not in _NOT_SCENE_BITS}
    d["sources"] = {k: v for k, v in d["sources"].items() if k not in _NOT_SCENE_BITS[1:]}
    return d
