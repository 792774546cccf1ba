"""A suite's method inputs as plain files any language reads (``hdabench export``).

Layout of an export folder (format ``hdabench-export-1``; ``README.txt`` in it says the same
for the people who read it)::

    export.json                  suite name and sha256, split, track, scene ids, formats
    README.txt                   formats, pixel conventions, what to write back
    scenes/<id>/scene.json       what a method may see: grid, CRS and transform, sun, lander
    scenes/<id>/image.tif        the nadir image, float32, bit for bit the method's input
    scenes/<id>/image.png        the same as 16-bit PNG (``scene.json`` says how to scale it)
    scenes/<id>/lidar_dem.tif    lidar track: the lidar DEM (m, float32, NaN = not observed)
    scenes/<id>/frames/          sequence track: 16-bit PNG frames and a COLMAP text model
                                 (cameras.txt PINHOLE, images.txt) of the navigation poses

Never truth: no DEM, slope, roughness, shadow, safe map, feature labels or true poses.
The lidar DEM is the one the harness gives a method on that track (simulated from the scene
and the lidar profile with the harness' seed), so an exported lidar input is the eval input.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench import __version__
from hdabench.datasets.suite_ref import open_suite
from hdabench.harness.tracks import Track, get_track, lidar_record
from hdabench.io.scene_io import read_scene, read_scene_input
from hdabench.lidar.profile import get_lidar
from hdabench.model.landers import get_lander
from hdabench.model.scene import SceneInput
from hdabench.util.atomic import atomic_path
from hdabench.util.constants import DEFAULT_LIDAR
from hdabench.util.errors import InputError
from hdabench.util.geotiff import write_geotiff

EXPORT_FORMAT = "hdabench-export-1"
EXPORT_FILE = "export.json"
PREDICTIONS_FORMAT = "hdabench-predictions-1"
README = Path(__file__).resolve().parents[1] / "data" / "export_readme.txt"


@dataclass(frozen=True)
class ExportResult:
    """Where an export went and what it holds."""

    folder: Path
    scenes: list[str]
    files: int


def png_encoding(image: NDArray[np.float32]) -> tuple[NDArray[np.uint16], dict[str, Any]]:
    """The 16-bit PNG of a float image and how to read it back.

    A sensor image holds DN / (2^b - 1) (:mod:`hdabench.render.sensor`); when ``image`` is
    exactly that for some b <= 16, the PNG holds the DN and ``value = png / (2^b - 1)`` gives
    the float32 image back bit for bit. Otherwise the PNG is ``image / scale`` quantised to
    65535 levels (scale = the image's maximum) and only ``image.tif`` is exact.
    """
    img = np.asarray(image, np.float32)
    finite = np.isfinite(img)
    if finite.all() and img.min() >= 0.0 and img.max() <= 1.0:
        for bits in range(1, 17):
            levels = 2**bits - 1
            dn = np.rint(img.astype(np.float64) * levels)
            if np.array_equal((dn / levels).astype(np.float32), img):
                return dn.astype(np.uint16), {"bits": bits, "divide_by": levels, "exact": True}
    top = float(np.nanmax(np.where(finite, img, np.nan))) if finite.any() else 0.0
    scale = top if top > 0 else 1.0
    dn = np.rint(np.clip(np.where(finite, img, 0.0) / scale, 0.0, 1.0) * 65535.0)
    return dn.astype(np.uint16), {"bits": 16, "divide_by": 65535 / scale, "exact": False}


def scene_record(si: SceneInput, track: Track, png: dict[str, Any]) -> dict[str, Any]:
    """``scene.json`` of one exported scene: only what a method may see."""
    lander = get_lander(si.lander)
    rec: dict[str, Any] = {
        "id": si.id,
        "body": si.body,
        "rows": si.shape[0],
        "cols": si.shape[1],
        "gsd_m": si.gsd_m,
        "crs_wkt": si.crs_wkt,
        "transform": list(si.transform),
        "sun": {
            "incidence_deg": si.sun.incidence_deg,
            "elevation_deg": si.sun.elevation_deg,
            "azimuth_deg": si.sun.azimuth_deg,
        },
        "lander": {k: v for k, v in lander.to_dict().items() if k != "sources"},
        "image": {"tif": "image.tif", "png": "image.png", "png_value": png},
    }
    if track.lidar:
        rec["lidar_dem"] = "lidar_dem.tif"
    if track.frames:
        rec["frames"] = {
            "folder": "frames",
            "count": len(si.frames),
            "model": "frames/cameras.txt, frames/images.txt (COLMAP text, navigation poses)",
        }
    return rec


def _write_scene(dst: Path, scene_dir: Path, track: Track, lidar: str | None) -> int:
    """One scene's input files into ``dst``; returns how many files were written."""
    if track.lidar:  # the lidar DEM is simulated from the truth DEM, as eval does
        given = track.method_input(
            read_scene(scene_dir, with_frames=False), False, get_lidar(lidar or DEFAULT_LIDAR)
        )
        if not isinstance(given, SceneInput):  # method_input gives the whole scene only to the oracle
            raise InputError(f"{scene_dir}: the {track.name} track gave no method input")
        si = given
    else:  # no truth file is opened
        si = read_scene_input(scene_dir, with_frames=track.frames)
    dst.mkdir(parents=True)
    crs, tr = si.crs_wkt or None, si.transform
    write_geotiff(dst / "image.tif", si.image, crs, tr, description="nadir image", units="DN / (2^bits - 1)")
    png, how = png_encoding(si.image)
    if not cv2.imwrite(str(dst / "image.png"), png):
        raise InputError(f"{dst / 'image.png'}: could not write the image")
    n = 3
    if track.lidar:
        if si.lidar_dem_m is None:
            raise InputError(f"scene {si.id}: the lidar track gave no lidar DEM")
        write_geotiff(dst / "lidar_dem.tif", si.lidar_dem_m, crs, tr, nodata=float("nan"),
                      description="lidar DEM", units="m")  # fmt: skip
        n += 1
    if track.frames:
        src = scene_dir / "frames"
        (dst / "frames").mkdir()
        for f in sorted(src.iterdir()):
            if f.is_file():
                shutil.copyfile(f, dst / "frames" / f.name)  # the stored navigation model, as it is
                n += 1
    (dst / "scene.json").write_text(json.dumps(scene_record(si, track, how), indent=1), encoding="utf-8")
    return n + 1


def export_suite(
    suite: str, out: str | Path, split: str = "test", track: str = "2d", lidar: str | None = None,
    log: Callable[[str], None] = print, progress: Callable[[int, int], None] | None = None,
) -> ExportResult:  # fmt: skip
    """Write the method inputs of ``suite``'s ``split`` for ``track`` into ``out`` (module
    docstring). The folder appears whole or not at all; an existing export there is replaced,
    any other non-empty folder is refused."""
    tr = get_track(track)
    if tr.flight:
        raise InputError(
            f"the {tr.name} track calls the method during the flown descent, with the guidance state "
            "of each decision point; its inputs cannot be exported as files (use hdabench eval)"
        )
    lidar = (lidar or DEFAULT_LIDAR) if tr.lidar else None
    ref = open_suite(suite)
    tr.check_suite(ref.name, ref.meta)
    ids = ref.scene_ids(ref.check_split(split))
    if not ids:
        raise InputError(f"suite {ref.name} has no scenes in split {split!r}")
    out = Path(out)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / EXPORT_FILE).exists())):
        raise InputError(f"{out} exists and is not an hdabench export; choose an empty or new --out")
    files = 0
    with atomic_path(out) as tmp:
        tmp.mkdir()
        for k, sid in enumerate(ids):
            files += _write_scene(tmp / "scenes" / sid, ref.scene_dir(sid), tr, lidar)
            if progress:
                progress(k + 1, len(ids))
        meta = {
            "format": EXPORT_FORMAT,
            "suite": ref.name,
            "suite_sha256": ref.meta["sha256"],
            "split": split,
            "track": track,
            "lidar": lidar_record(lidar) | {"name": lidar} if lidar else None,
            "scenes": ids,
            "predictions_format": PREDICTIONS_FORMAT,
            "hdabench_version": __version__,
        }
        (tmp / EXPORT_FILE).write_text(json.dumps(meta, indent=1), encoding="utf-8")
        shutil.copyfile(README, tmp / "README.txt")
    return ExportResult(out, ids, files + 2)
