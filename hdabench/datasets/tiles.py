"""Labelled training tiles: ``hdabench tiles SUITE --out DIR``, and :class:`TileDataset`.

Every scene of the chosen split is cut into ``size`` x ``size`` windows every ``stride``
pixels (whole windows only). Each tile holds the layers

* ``image`` (float32, the scene's nadir image), ``slope_deg`` and ``roughness_m`` (float32,
  NaN where invalid), ``safe``, ``valid``, ``shadow`` (uint8 0/1), and
* ``hazard`` (uint8): the class of each landing centre: 0 safe, 1 rock, 2 crater, 3 slope,
  4 roughness, 5 shadow, 255 invalid. An unsafe centre takes the first class that explains
  it, in this order: *rock* when its footprint reaches a rock (disc of the rock's
  diameter) and the roughness exceeds the lander's limit; *crater* when its footprint
  reaches inside a crater's rim and slope or roughness exceed the limits; then *slope*,
  *roughness*, and *shadow* (too much of the footprint in shadow, for landers that treat
  shadow as a hazard);

and the crater and rock tables clipped to the tile, positions in tile pixels.

Formats: ``geotiff`` (one single-band GeoTIFF per layer, in the scene's CRS with the tile's
own transform, so rasterio, GDAL and torchgeo's ``RasterDataset`` read them as they are) or
``npz`` (one uncompressed archive per tile, written with fixed zip timestamps so that the
bytes are deterministic). A scene's tiles are written into a temporary folder and renamed
into place once complete, with a ``tiles.json`` of their rows: a rerun reuses every scene
already done with the same settings. ``manifest.parquet`` and ``manifest.csv`` list every
tile; the output's ``tiles.json`` names the suite and its sha256. A tile never leaves its
scene's split.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from hdabench import __version__
from hdabench.datasets.suite_ref import SPLITS, open_suite
from hdabench.exec.map import map_scenes
from hdabench.exec.procs import FolderLock, resolve_workers
from hdabench.io.scene_io import read_scene
from hdabench.model.landers import get_lander
from hdabench.model.scene import FeatureTable, Scene
from hdabench.util.atomic import atomic_path, write_text_atomic
from hdabench.util.constants import TILE_FORMATS, TILE_LAYERS
from hdabench.util.errors import InputError
from hdabench.util.geotiff import write_geotiff
from hdabench.util.hashing import sha256_file
from hdabench.util.windows import tile_windows

FORMAT = "hdabench-tiles-1"
ROWS_VERSION = 2  # manifest columns; 2 added ``lander`` (a scene cached with 1 is written again)
LAYERS = TILE_LAYERS
HAZARD_CLASSES = {0: "safe", 1: "rock", 2: "crater", 3: "slope", 4: "roughness", 5: "shadow", 255: "invalid"}
FORMATS = TILE_FORMATS
_FLOAT_LAYERS = ("image", "slope_deg", "roughness_m")


def _disc_mask(shape: tuple[int, int], table: FeatureTable, grow_px: float) -> NDArray[np.bool_]:
    """Cells within ``grow_px`` of any feature's disc (radius diameter / 2 / gsd, px given)."""
    import cv2

    mask = np.zeros(shape, np.uint8)
    for x, y, r in zip(table.x, table.y, table.diameter_m, strict=True):
        cv2.circle(mask, (round(float(x)), round(float(y))), max(0, round(float(r) + grow_px)), 1, -1)
    return mask.astype(bool)


def hazard_classes(scene: Scene) -> NDArray[np.uint8]:
    """The ``hazard`` layer of a scene (module docstring for the classes and their order)."""
    t = scene.truth
    lander = get_lander(scene.lander)
    gsd = scene.gsd_m
    r_fp = lander.footprint_diameter_m / 2.0 / gsd
    with np.errstate(invalid="ignore"):
        steep = t.slope_deg > lander.max_slope_deg
        rough = t.roughness_m > lander.max_roughness_m

    def radii(table: FeatureTable) -> FeatureTable:
        return FeatureTable(table.x, table.y, table.diameter_m / 2.0 / gsd, table.size_m)

    rock_near = _disc_mask(t.safe.shape, radii(scene.rocks), r_fp)
    crater_near = _disc_mask(t.safe.shape, radii(scene.craters), r_fp)
    out = np.full(t.safe.shape, 5, np.uint8)
    unsafe = t.valid & ~t.safe
    # assigned from the last class to the first, so the first that applies wins
    out[unsafe & rough] = 4
    out[unsafe & steep] = 3
    out[unsafe & crater_near & (steep | rough)] = 2
    out[unsafe & rock_near & rough] = 1
    out[t.safe] = 0
    out[~t.valid] = 255
    return out


def clip_features(table: FeatureTable, r0: int, c0: int, size: int) -> pd.DataFrame:
    """Features whose centre lies in the window, with tile-relative positions (px)."""
    x, y = table.x - c0, table.y - r0
    keep = (x >= -0.5) & (x < size - 0.5) & (y >= -0.5) & (y < size - 0.5)
    return pd.DataFrame(
        {"x": x[keep], "y": y[keep], "diameter_m": table.diameter_m[keep], "size_m": table.size_m[keep]}
    )


def _write_npz(path: Path, arrays: dict[str, NDArray[Any]]) -> None:
    """An ``.npz`` numpy reads, with fixed timestamps (np.savez stamps the time of writing)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED) as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
            zf.writestr(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), buf.getvalue())


@dataclass(frozen=True)
class TileSettings:
    """What decides the tiles of a scene (a rerun with the same settings reuses them)."""

    size: int
    stride: int
    fmt: str
    layers: tuple[str, ...]
    suite_sha256: str

    def key(self) -> str:
        return hashlib.sha256(
            json.dumps(
                {**self.__dict__, "layers": list(self.layers), "format": FORMAT, "rows": ROWS_VERSION},
                sort_keys=True,
            ).encode()
        ).hexdigest()


def _scene_rows(
    scene_dir: Path, out: Path, split: str, terrain: str, st: TileSettings
) -> tuple[list[dict[str, Any]], bool]:
    """Write one scene's tiles (atomically, as one folder); their manifest rows, and whether
    an earlier run had already written them with the same settings."""
    final = out / "scenes" / scene_dir.name
    marker = final / "tiles.json"
    if marker.exists():
        try:
            done = json.loads(marker.read_text(encoding="utf-8"))
            if done.get("key") == st.key():
                return list(done["rows"]), True
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError):
            pass
    scene = read_scene(scene_dir)
    h, w = scene.shape
    if h < st.size or w < st.size:
        return [], False
    layers: dict[str, NDArray[Any]] = {}
    t = scene.truth
    full: dict[str, Callable[[], NDArray[Any]]] = {
        "image": lambda: scene.image.astype(np.float32),
        "safe": lambda: t.safe.astype(np.uint8),
        "valid": lambda: t.valid.astype(np.uint8),
        "slope_deg": lambda: t.slope_deg.astype(np.float32),
        "roughness_m": lambda: t.roughness_m.astype(np.float32),
        "shadow": lambda: t.shadow.astype(np.uint8),
        "hazard": lambda: hazard_classes(scene),
    }
    for name in st.layers:
        layers[name] = full[name]()
    tmp = out / "scenes" / f".{scene_dir.name}.partial"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    a, b, c, d, e, f = scene.transform
    rows = []
    # whole windows only, stepping by the stride (the one window iterator, as truth and ingest)
    windows = tile_windows(h, w, st.size, st.size - st.stride, cover=False)
    for r0, c0 in ((r, c) for r, c, hh, ww in windows if (hh, ww) == (st.size, st.size)):
        tid = f"{scene.id}-r{r0:05d}-c{c0:05d}"
        win = (slice(r0, r0 + st.size), slice(c0, c0 + st.size))
        tr = (a, b, c + a * c0 + b * r0, d, e, f + d * c0 + e * r0)
        craters = clip_features(scene.craters, r0, c0, st.size)
        rocks = clip_features(scene.rocks, r0, c0, st.size)
        files: dict[str, str] = {}
        if st.fmt == "npz":
            arrays = {n: layers[n][win] for n in st.layers}
            for kind, df in (("craters", craters), ("rocks", rocks)):
                arrays[kind] = df.to_numpy(np.float64).reshape(-1, 4)
            _write_npz(tmp / f"{tid}.npz", arrays)
            files["npz"] = f"{tid}.npz"
        else:
            (tmp / tid).mkdir()
            for n in st.layers:
                write_geotiff(
                    tmp / tid / f"{n}.tif", np.ascontiguousarray(layers[n][win]), scene.crs_wkt, tr
                )
                files[n] = f"{tid}/{n}.tif"
            for kind, df in (("craters", craters), ("rocks", rocks)):
                df.to_csv(tmp / tid / f"{kind}.csv", index=False, float_format="%.17g")
                files[kind] = f"{tid}/{kind}.csv"
        valid = t.valid[win]
        rows.append({
            "tile": tid, "scene": scene.id, "split": split, "row": r0, "col": c0, "size": st.size,
            "gsd_m": scene.gsd_m, "body": scene.body, "terrain": terrain, "lander": scene.lander,
            "sun_elevation_deg": 90.0 - scene.sun.incidence_deg, "sun_azimuth_deg": scene.sun.azimuth_deg,
            "safe_fraction": float(t.safe[win][valid].mean()) if valid.any() else 0.0,
            "n_craters": len(craters), "n_rocks": len(rocks),
            "transform": json.dumps(tr),
            "files": json.dumps({k: f"scenes/{scene.id}/{v}" for k, v in files.items()}),
            "sha256": json.dumps({k: sha256_file(tmp / v) for k, v in files.items()}),
        })  # fmt: skip
    write_text_atomic(tmp / "tiles.json", json.dumps({"key": st.key(), "rows": rows}, indent=1))
    shutil.rmtree(final, ignore_errors=True)
    tmp.rename(final)
    return rows, False


@dataclass(frozen=True)
class TilesReport:
    """What ``write_tiles`` produced."""

    folder: Path
    n_tiles: int
    n_scenes: int
    reused: int = 0


def write_tiles(
    suite: str,
    out: str | Path,
    split: str = "all",
    size: int = 256,
    stride: int = 256,
    fmt: str = "geotiff",
    layers: tuple[str, ...] = LAYERS,
    workers: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> TilesReport:
    """Tiles of a built or ingested suite (module docstring); ``workers`` 0 = all CPUs."""

    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}; use one of {SPLITS}")
    if size < 8 or stride < 1:
        raise InputError(f"--size must be >= 8 and --stride >= 1, got {size} and {stride}")
    if fmt not in FORMATS:
        raise InputError(f"unknown tile format {fmt!r}; use one of {', '.join(FORMATS)}")
    bad = [n for n in layers if n not in LAYERS]
    if bad or not layers:
        raise InputError(f"unknown layer(s) {', '.join(bad) or '(none given)'}; known: {', '.join(LAYERS)}")
    resolve_workers(workers, 1)
    ref = open_suite(suite)
    ids = ref.scene_ids(split)
    if not ids:
        raise InputError(f"suite {ref.name} has no scenes in split {split!r}")
    out = Path(out)
    head = out / "tiles.json"
    if head.exists():
        try:
            old = json.loads(head.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            old = {}
        if old.get("format") != FORMAT:
            raise InputError(f"{out} holds something else than hdabench tiles; choose another --out")
    ref.check_scenes(ids)  # a scene whose metadata was edited is refused by name
    st = TileSettings(size, stride, fmt, tuple(layers), ref.meta["sha256"])
    entry = {s["id"]: s for s in ref.meta["scenes"]}
    jobs = [
        (ref.folder / "scenes" / sid, out, entry[sid]["split"], str(entry[sid].get("terrain", "")), st)
        for sid in ids
    ]
    with FolderLock(out, "tiles folder"):  # one writer at a time
        (out / "scenes").mkdir(parents=True, exist_ok=True)
        rows_by: dict[str, list[dict[str, Any]]] = {}
        reused = 0
        if progress:
            progress(0, len(jobs))
        for i, (scene_rows, was) in map_scenes(_scene_rows, jobs, workers, prefer="fork"):
            rows_by[jobs[i][0].name] = scene_rows
            reused += was
            if progress:
                progress(len(rows_by), len(jobs))
        rows = [r for sid in ids for r in rows_by[sid]]
        if not rows:
            raise InputError(f"no scene of {ref.name} [{split}] holds a whole {size} px tile")
        table = pd.DataFrame(rows)
        with atomic_path(out / "manifest.parquet") as tmp:
            table.to_parquet(tmp, index=False)
        with atomic_path(out / "manifest.csv") as tmp:
            table.to_csv(tmp, index=False, float_format="%.17g")
        digest = hashlib.sha256("".join(r["sha256"] for r in rows).encode()).hexdigest()
        write_text_atomic(head, json.dumps({
            "format": FORMAT, "hdabench_version": __version__, "suite": ref.name,
            "suite_sha256": ref.meta["sha256"], "split": split, "size": size, "stride": stride,
            "tile_format": fmt, "layers": list(layers), "n_tiles": len(rows), "sha256": digest,
            "hazard_classes": {str(k): v for k, v in HAZARD_CLASSES.items()},
        }, indent=1))  # fmt: skip
        return TilesReport(out, len(rows), len(ids), reused)


@dataclass
class Tile:
    """One tile: its layers (numpy arrays by name), crater and rock tables, and its manifest row."""

    id: str
    arrays: dict[str, NDArray[Any]]
    craters: pd.DataFrame
    rocks: pd.DataFrame
    meta: dict[str, Any] = field(default_factory=dict)


class TileDataset:
    """The tiles of ``hdabench tiles`` output ``folder``, optionally of one split."""

    def __init__(self, folder: str | Path, split: str | None = None) -> None:
        self.folder = Path(folder)
        manifest = self.folder / "manifest.parquet"
        if not manifest.exists():
            raise InputError(f"{self.folder}: no manifest.parquet (run hdabench tiles first)")
        table = pd.read_parquet(manifest)
        if split is not None and split != "all":
            table = table[table["split"] == split]
        self.table = table.reset_index(drop=True)

    def __len__(self) -> int:
        return len(self.table)

    def __getitem__(self, i: int) -> Tile:
        if not -len(self) <= i < len(self):
            raise IndexError(f"tile {i} of {len(self)}")
        row = self.table.iloc[i].to_dict()
        files = json.loads(row["files"])
        cols = ["x", "y", "diameter_m", "size_m"]
        if "npz" in files:
            with np.load(self.folder / files["npz"]) as z:
                arrays = {k: z[k] for k in z.files}
            craters = pd.DataFrame(arrays.pop("craters"), columns=cols)
            rocks = pd.DataFrame(arrays.pop("rocks"), columns=cols)
        else:
            import rasterio

            arrays = {}
            for name in LAYERS:
                if name in files:
                    with rasterio.open(self.folder / files[name]) as src:
                        arrays[name] = src.read(1)
            craters = pd.read_csv(self.folder / files["craters"])
            rocks = pd.read_csv(self.folder / files["rocks"])
        return Tile(str(row["tile"]), arrays, craters, rocks, row)

    def torch(self, layers: tuple[str, ...] = ("image",), target: str = "safe") -> Any:
        """A ``torch.utils.data.Dataset`` of (input C x H x W float tensor, target H x W tensor)."""
        try:
            import torch
            from torch.utils.data import Dataset
        except ImportError:
            raise InputError("TileDataset.torch() needs PyTorch (pip install torch)") from None
        outer = self

        class _Torch(Dataset[Any]):
            def __len__(self) -> int:
                return len(outer)

            def __getitem__(self, i: int) -> Any:
                t = outer[i]
                x = torch.from_numpy(np.stack([t.arrays[n].astype(np.float32) for n in layers]))
                return x, torch.from_numpy(np.asarray(t.arrays[target]))

        return _Torch()
