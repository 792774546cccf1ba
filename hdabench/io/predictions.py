"""The predictions format ``hdabench-predictions-1``: what a method run anywhere writes back.

A predictions folder holds one ``method.json`` and one folder per scene::

    method.json            format, name, version, parameters, code, hardware; and the suite
                           (name, sha256), split and track the predictions are for
    <scene>/safety.tif     the safety map on the scene grid (1 = safe landing centre, 0 =
      or safety.png        hazard): float in [0, 1], or 8/16-bit integers scaled to [0, 1]
                           (value / 255 or / 65535); a GeoTIFF may be float32/64 or uint8/16
    <scene>/sites.csv      up to five ranked sites: a header ``rank,row,col,score``, ranks 1..n
                           (row, col: pixel centres, 0-based, row down from the top-left)
    <scene>/dem.tif        optional (sequence track): the reconstructed DEM (m, NaN = none)
    <scene>/runtime.txt    optional: the method's own measured seconds for the scene
    <scene>/failed.txt     instead of the maps: the method failed on this scene, and why

Reading checks every file and names it in the error (:class:`PredictionError`); the checks
on the maps and sites are the harness' own (:func:`hdabench.methods.contract.validate_detection`).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import platform
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import rasterio
from numpy.typing import NDArray
from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

from hdabench.methods.contract import Detection, MethodOutputError, Site, validate_detection
from hdabench.util.atomic import atomic_path, write_text_atomic
from hdabench.util.errors import InputError
from hdabench.util.geotiff import write_geotiff
from hdabench.util.jsonfile import read_json_object

FORMAT = "hdabench-predictions-1"
METHOD_FILE = "method.json"
SITE_HEADER = ("rank", "row", "col", "score")
MAX_SITES = 5
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
_INT_SCALE = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}


class PredictionError(InputError):
    """A predictions file that cannot be scored; the message names the scene and the file."""


@dataclass(frozen=True)
class MethodInfo:
    """``method.json``: who made the predictions and for what."""

    name: str
    version: str
    parameters: dict[str, Any]
    code: str
    hardware: str
    suite: str
    suite_sha256: str
    split: str
    track: str
    lidar: str | None = None
    hdabench_method: str | None = None  # the hdabench method spec, when eval --save-predictions wrote them

    def to_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, **self.__dict__}


@dataclass(frozen=True)
class ScenePrediction:
    """One scene's predictions: a :class:`Detection`, or the reason the method failed; and
    the seconds the method's authors measured (NaN: none reported)."""

    detection: Detection | None
    failed: str | None
    runtime_s: float


def read_method(folder: Path) -> MethodInfo:
    """``folder/method.json``, checked."""
    path = folder / METHOD_FILE
    if not path.is_file():
        raise PredictionError(f"{path}: missing; a predictions folder needs its method.json ({FORMAT})")
    d = read_json_object(path, "a JSON object", PredictionError)
    if d.get("format") != FORMAT:
        raise PredictionError(f"{path}: format is {d.get('format')!r}, this hdabench reads {FORMAT!r}")
    need = ("name", "suite", "suite_sha256", "split", "track")
    missing = [k for k in need if not isinstance(d.get(k), str) or not d.get(k)]
    if missing:
        raise PredictionError(
            f"{path}: needs the text field(s) {', '.join(missing)} (copy them from export.json)"
        )
    if not _NAME.match(d["name"]):
        raise PredictionError(
            f"{path}: name {d['name']!r} must be 1-64 of [A-Za-z0-9._-], starting alphanumeric"
        )
    params = d.get("parameters") or {}
    if not isinstance(params, dict):
        raise PredictionError(f"{path}: parameters must be a JSON object")
    return MethodInfo(
        d["name"], str(d.get("version") or "unversioned"), params, str(d.get("code") or ""),
        str(d.get("hardware") or ""), d["suite"], d["suite_sha256"], d["split"], d["track"],
        d.get("lidar") if isinstance(d.get("lidar"), str) else None,
        d.get("hdabench_method") if isinstance(d.get("hdabench_method"), str) else None,
    )  # fmt: skip


def write_method(folder: Path, info: MethodInfo) -> None:
    """``folder/method.json``, atomically."""
    write_text_atomic(folder / METHOD_FILE, json.dumps(info.to_dict(), indent=1))


def scene_folders(folder: Path) -> list[str]:
    """The scene folders a predictions folder holds (sorted)."""
    return sorted(p.name for p in folder.iterdir() if p.is_dir() and not p.name.startswith("."))


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_shape(path: Path) -> tuple[int, int]:
    """(rows, cols) of a PNG from its IHDR chunk (the first 24 bytes), without decoding it."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError as err:
        raise PredictionError(f"{path}: cannot read ({err.strerror})") from None
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        raise PredictionError(f"{path}: not a readable PNG (no PNG header)")
    return int.from_bytes(head[20:24], "big"), int.from_bytes(head[16:20], "big")


def _check_shape(path: Path, what: str, got: tuple[int, int], shape: tuple[int, int] | None) -> None:
    if shape is not None and got != tuple(shape):
        raise PredictionError(
            f"{path}: the {what} is {got[0]} x {got[1]} px, the scene's grid is {shape[0]} x {shape[1]} "
            "(rows x cols); not decoded"
        )


def _read_map(path: Path, what: str, shape: tuple[int, int] | None = None) -> NDArray[np.float32]:
    """A map of ``shape`` (rows, cols) from a PNG or GeoTIFF; the size is read from the header
    and checked before the pixels are decoded, so an oversized file is refused at once."""
    if path.suffix.lower() == ".png":
        _check_shape(path, what, png_shape(path), shape)
        arr = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if arr is None:
            raise PredictionError(f"{path}: not a readable PNG")
        if arr.ndim != 2:
            raise PredictionError(f"{path}: the {what} must be one grey band, got shape {arr.shape}")
    else:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                with rasterio.open(path) as src:
                    if src.count != 1:
                        raise PredictionError(f"{path}: the {what} must have one band, got {src.count}")
                    _check_shape(path, what, (src.height, src.width), shape)
                    arr = src.read(1)
        except RasterioIOError as err:
            raise PredictionError(f"{path}: not a readable GeoTIFF ({err})") from None
    if arr.dtype in _INT_SCALE:
        return (arr.astype(np.float64) / _INT_SCALE[arr.dtype]).astype(np.float32)
    if arr.dtype.kind != "f":
        raise PredictionError(f"{path}: the {what} must be float, uint8 or uint16, got {arr.dtype}")
    return np.asarray(arr, np.float32)


def _read_sites(path: Path) -> list[Site]:
    if not path.is_file():
        return []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise PredictionError(f"{path}: not a readable CSV ({err})") from None
    if not rows or tuple(c.strip() for c in rows[0]) != SITE_HEADER:
        raise PredictionError(f"{path}: the first line must be {','.join(SITE_HEADER)}")
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    if len(body) > MAX_SITES:
        raise PredictionError(f"{path}: {len(body)} sites, at most {MAX_SITES}")
    sites: dict[int, Site] = {}
    for n, r in enumerate(body, 2):
        try:
            rank, row, col, score = int(r[0]), float(r[1]), float(r[2]), float(r[3])
        except (ValueError, IndexError):
            raise PredictionError(
                f"{path} line {n}: need rank,row,col,score numbers, got {','.join(r)}"
            ) from None
        if rank in sites or not 1 <= rank <= len(body):
            raise PredictionError(f"{path} line {n}: ranks must be 1..{len(body)}, each once (got {rank})")
        sites[rank] = Site(row, col, score)
    return [sites[k] for k in sorted(sites)]


def _one_of(d: Path, stem: str, scene: str) -> Path | None:
    found = [d / f"{stem}{ext}" for ext in (".tif", ".tiff", ".png") if (d / f"{stem}{ext}").is_file()]
    if len(found) > 1:
        raise PredictionError(f"scene {scene}: {d} holds {' and '.join(p.name for p in found)}; keep one")
    return found[0] if found else None


def read_prediction(folder: Path, scene: str, shape: tuple[int, int]) -> ScenePrediction:
    """Scene ``scene``'s predictions in ``folder/scene``, checked against its grid ``shape``."""
    d = folder / scene
    runtime = float("nan")
    rt = d / "runtime.txt"
    if rt.is_file():
        try:
            runtime = float(rt.read_text(encoding="utf-8").strip())
        except ValueError:
            raise PredictionError(f"scene {scene}: {rt}: must hold one number (seconds)") from None
        if not (math.isfinite(runtime) and runtime >= 0):
            raise PredictionError(f"scene {scene}: {rt}: seconds must be finite and >= 0, got {runtime}")
    if (d / "failed.txt").is_file():
        reason = (d / "failed.txt").read_text(encoding="utf-8").rstrip("\r\n") or "failed (no reason given)"
        return ScenePrediction(None, reason, runtime)
    safety_path = _one_of(d, "safety", scene)
    if safety_path is None:
        raise PredictionError(f"scene {scene}: {d}: no safety.tif or safety.png (or failed.txt)")
    try:
        safety = _read_map(safety_path, "safety map", shape)
        dem_path = _one_of(d, "dem", scene)
        dem = _read_map(dem_path, "DEM", shape) if dem_path is not None else None
    except PredictionError as err:
        text = str(err)  # _one_of's message names the scene already
        raise PredictionError(text if text.startswith(f"scene {scene}:") else f"scene {scene}: {text}") \
            from None
    sites = _read_sites(d / "sites.csv")
    try:
        det = validate_detection(Detection(safety=safety, sites=tuple(sites), dem=dem), shape)
    except MethodOutputError as err:
        where = dem_path if "dem" in str(err) and dem_path is not None else safety_path
        if str(err).startswith("site"):
            where = d / "sites.csv"
        raise PredictionError(f"scene {scene}: {where}: {err}") from None
    return ScenePrediction(det, None, runtime)


def write_prediction(folder: Path, scene: str, det: Detection | None, runtime_s: float,
                     failed: str | None = None) -> None:  # fmt: skip
    """Scene ``scene``'s predictions (a validated detection, or why it failed) into
    ``folder/scene``, whole or not at all: float32 maps, sites with every digit."""
    with atomic_path(folder / scene) as tmp:
        tmp.mkdir()
        (tmp / "runtime.txt").write_text(f"{float(runtime_s)!r}\n", encoding="utf-8")
        if det is None:
            (tmp / "failed.txt").write_text(f"{failed or 'failed'}\n", encoding="utf-8")
            return
        write_geotiff(tmp / "safety.tif", det.safety.astype(np.float32), description="safety")
        if det.dem is not None:
            write_geotiff(tmp / "dem.tif", det.dem.astype(np.float32), nodata=float("nan"), units="m")
        lines = [",".join(SITE_HEADER)]
        lines += [f"{k},{s.row!r},{s.col!r},{s.score!r}" for k, s in enumerate(det.sites, 1)]
        (tmp / "sites.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")


def predictions_sha256(folder: Path, scenes: list[str]) -> str:
    """One sha256 over ``method.json`` and every file of the ``scenes``' folders, by name."""
    h = hashlib.sha256()
    for rel in [
        Path(METHOD_FILE),
        *(p.relative_to(folder) for s in scenes for p in sorted((folder / s).rglob("*"))),
    ]:
        path = folder / rel
        if path.is_file():
            h.update(str(rel).encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def hardware() -> str:
    """This machine in one line: CPU, cores, OS (what ``method.json`` records)."""
    cpu = platform.processor() or platform.machine()
    return f"{cpu}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()}"


@dataclass
class PredictionSaver:
    """Writes a run's answers as predictions (``hdabench eval --save-predictions``)."""

    folder: Path
    info: MethodInfo

    @classmethod
    def start(cls, folder: str | Path, info: MethodInfo) -> PredictionSaver:
        """Open ``folder`` for ``info``'s predictions: new, empty, or holding predictions of the
        same method, suite, split and track (their scenes are rewritten as they run)."""
        f = Path(folder)
        if f.exists() and (not f.is_dir() or any(f.iterdir())):
            if not (f / METHOD_FILE).is_file():
                raise InputError(
                    f"{f} exists and is not a predictions folder; choose a new --save-predictions"
                )
            old = read_method(f)
            same = (old.name, old.suite_sha256, old.split, old.track, old.parameters)
            if same != (info.name, info.suite_sha256, info.split, info.track, info.parameters):
                raise InputError(
                    f"{f} holds predictions of {old.name} on {old.suite} [{old.split}, {old.track}]; "
                    "predictions never mix: choose another --save-predictions"
                )
        f.mkdir(parents=True, exist_ok=True)
        write_method(f, info)
        return cls(f, info)

    def save(self, scene: str, outcome: Any, scored: dict[str, Any], shape: tuple[int, int]) -> None:
        """One scene's answer (``outcome``, a :class:`~hdabench.exec.worker.SceneOutcome`) as
        its row ``scored`` saw it: the validated detection, or the reason it failed."""
        if scored["status"] == "ok":
            write_prediction(self.folder, scene, validate_detection(outcome.payload, shape), outcome.seconds)
        else:
            write_prediction(self.folder, scene, None, outcome.seconds, failed=str(scored["reason"]))

    def report(self, ids: list[str], log: Any) -> None:
        """Say where the predictions are, and which scenes they lack (resumed ones)."""
        missing = [s for s in ids if not (self.folder / s).is_dir()]
        note = (
            f"; {len(missing)} scene(s) finished earlier have none (rerun with a new --run)"
            if missing
            else ""
        )
        log(f"predictions: {self.folder}{note}")
