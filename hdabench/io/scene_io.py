"""Scenes on disk: ``<root>/<id>/scene.json`` + GeoTIFF layers + CSV feature tables.

Every file's sha256 is recorded in ``scene.json``; reading verifies each file it
loads and fails with :class:`IntegrityError` naming the file that does not match.
A scene directory is written to a temporary folder and renamed into place, so a
half-written scene never exists under its final name.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import rasterio
from affine import Affine
from numpy.typing import NDArray
from rasterio.crs import CRS
from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

from hdabench.model.scene import (
    DescentFrame,
    FeatureTable,
    FramePose,
    Provenance,
    Scene,
    SceneInput,
    Sun,
    TruthLayers,
)
from hdabench.util.atomic import atomic_path
from hdabench.util.errors import InputError, IntegrityError
from hdabench.util.geotiff import write_geotiff
from hdabench.util.hashing import sha256_file

FORMAT = "hdabench-scene-1"
_TRUTH_FLOAT = ("dem_m", "slope_deg", "roughness_m")
_TRUTH_MASK = ("shadow", "valid", "safe")
_FEATURE_SIZE = {"craters": "depth_m", "rocks": "height_m"}


def _write_features(path: Path, table: FeatureTable, size_name: str) -> None:
    df = pd.DataFrame({"x": table.x, "y": table.y, "diameter_m": table.diameter_m, size_name: table.size_m})
    df.to_csv(path, index=False, float_format="%.17g")


def _to_dn(image: NDArray[Any], bits: int, what: str) -> NDArray[np.uint16]:
    """``image`` (float32 DN / (2^bits - 1)) as its uint16 DN, refused unless reading it back
    (:func:`_from_dn`) gives ``image`` value for value (a -0.0 of the sensor's rounding reads
    back as 0.0: equal, not the same bytes)."""
    levels = 2**bits - 1
    if not np.isfinite(image).all():
        raise InputError(f"{what}: has NaN or infinite values, which a {bits}-bit sensor's DN cannot hold")
    dn = np.clip(np.rint(np.asarray(image, dtype=np.float64) * levels), 0, levels).astype(np.uint16)
    if not (1 <= bits <= 16 and np.array_equal(_from_dn(dn, bits), image)):
        raise InputError(
            f"{what}: values are not DN / {levels} of a {bits}-bit sensor; the 16-bit file would change them"
        )
    return dn


def _from_dn(dn: NDArray[Any], bits: int) -> NDArray[np.float32]:
    """The float32 image of sensor DN ``dn`` (the inverse of :func:`_to_dn`)."""
    return (dn.astype(np.float64) / (2**bits - 1)).astype(np.float32)


def write_scene(scene: Scene, root: str | Path, image_bits: int | None = None) -> Path:
    """Write ``scene`` to ``root/<id>/`` atomically and return that directory.

    ``image_bits``: store the nadir image as the uint16 DN of a sensor of that bit depth
    (half the disk of float32; read back value for value, else refused) instead of float32."""
    final = Path(root) / scene.id
    crs = CRS.from_wkt(scene.crs_wkt)
    transform = Affine(*scene.transform)
    truth = scene.truth
    with atomic_path(final) as tmp:
        tmp.mkdir()
        files: list[str] = []

        def layer(name: str, arr: NDArray[Any], georef: bool = True) -> None:
            rel = f"{name}.tif"
            write_geotiff(tmp / rel, arr, crs if georef else None, transform if georef else None)
            files.append(rel)

        if image_bits is None:
            layer("image", scene.image)
        else:
            layer("image", _to_dn(scene.image, image_bits, f"scene {scene.id} image"))
        for name in _TRUTH_FLOAT + _TRUTH_MASK:
            layer(name, getattr(truth, name))
        if scene.lidar_dem_m is not None:
            layer("lidar_dem_m", scene.lidar_dem_m)
        frames_meta = _write_frames(tmp, scene)
        files.extend(frames_meta["files"])
        for name, size_name in _FEATURE_SIZE.items():
            _write_features(tmp / f"{name}.csv", getattr(scene, name), size_name)
            files.append(f"{name}.csv")
        meta = {
            "format": FORMAT,
            "id": scene.id,
            "body": scene.body,
            "gsd_m": scene.gsd_m,
            "crs_wkt": scene.crs_wkt,
            "transform": list(scene.transform),
            "sun": {"incidence_deg": scene.sun.incidence_deg, "azimuth_deg": scene.sun.azimuth_deg},
            "shape": list(scene.shape),
            "truth": {"lander": truth.lander, "definition": truth.definition},
            "has_lidar": scene.lidar_dem_m is not None,
            "frames": frames_meta["meta"],
            **({} if image_bits is None else {"image_bits": image_bits}),
            "provenance": {
                "generator": scene.provenance.generator,
                "generator_version": scene.provenance.generator_version,
                "seed": scene.provenance.seed,
                "sources": list(scene.provenance.sources),
                "params": scene.provenance.params,
            },
            "sha256": {rel: sha256_file(tmp / rel) for rel in sorted(files)},
        }
        (tmp / "scene.json").write_text(json.dumps(meta, indent=1, sort_keys=True), encoding="utf-8")
    return final


def _load_meta(scene_dir: Path) -> dict[str, Any]:
    path = scene_dir / "scene.json"
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: missing; {scene_dir} is not a scene directory") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise InputError(f"{path}: not an {FORMAT} scene file (format={meta.get('format')!r})")
    for key in ("id", "body", "gsd_m", "crs_wkt", "transform", "sun", "truth", "sha256"):
        if key not in meta:
            raise InputError(f"{path}: missing field {key!r}")
    shape = meta.get("shape")
    if shape is not None and not (
        isinstance(shape, list) and len(shape) == 2
        and all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_SIDE for v in shape)
    ):  # fmt: skip
        raise InputError(f"{path}: shape must be [rows, cols] of 1..{MAX_SIDE} px, got {shape!r}")
    sun = meta["sun"]
    if not (isinstance(sun, dict) and _number(sun.get("incidence_deg"), 0.0, 90.0)
            and _number(sun.get("azimuth_deg"), -360.0, 360.0)):  # fmt: skip
        raise InputError(f"{path}: sun must hold incidence_deg in [0, 90] and azimuth_deg, got {sun!r}")
    return meta


MAX_SIDE = 100_000  # px: a scene side beyond this is no scene


def _number(v: Any, lo: float, hi: float) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and lo <= float(v) <= hi


def _verified(scene_dir: Path, meta: dict[str, Any], rel: str) -> Path:
    path = scene_dir / rel
    expected = meta["sha256"].get(rel)
    if expected is None:
        raise IntegrityError(f"{path}: not listed in scene.json's sha256 table")
    if not path.exists():
        raise IntegrityError(f"{path}: missing file of scene {meta['id']}")
    actual = sha256_file(path)
    if actual != expected:
        raise IntegrityError(
            f"{path}: sha256 {actual[:12]}... does not match {expected[:12]}... recorded in scene.json "
            "(file changed or corrupted; rebuild the scene)"
        )
    return path


def _read_tif(path: Path) -> NDArray[Any]:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            with rasterio.open(path) as src:
                return src.read(1)
    except RasterioIOError as err:
        raise InputError(f"{path}: unreadable layer ({err})") from None


def _read_image(scene_dir: Path, meta: dict[str, Any]) -> NDArray[np.float32]:
    """The nadir image: float32 as stored, or from the uint16 DN of an ``image_bits`` scene."""
    path = _verified(scene_dir, meta, "image.tif")
    raw = _read_tif(path)
    bits = meta.get("image_bits")
    if bits is None:
        return raw
    if not (isinstance(bits, int) and 1 <= bits <= 16 and raw.dtype == np.uint16):
        raise InputError(
            f"{path}: scene.json's image_bits={bits!r} needs a uint16 layer of 1..16 bits, got {raw.dtype}"
        )
    return _from_dn(raw, bits)


def _read_features(path: Path, size_name: str) -> FeatureTable:
    try:
        df = pd.read_csv(path, dtype=np.float64)
    except (ValueError, pd.errors.ParserError) as err:
        raise InputError(f"{path}: bad feature table ({err})") from None
    need = ["x", "y", "diameter_m", size_name]
    if list(df.columns) != need:
        raise InputError(f"{path}: columns {list(df.columns)}, expected {need}")
    return FeatureTable(*(df[c].to_numpy() for c in need))


def _write_frames(tmp: Path, scene: Scene) -> dict[str, Any]:
    """Frames as 16-bit PNG (sensor DN) plus COLMAP text models of the navigation poses
    (``frames/``) and, when known, the true poses (``truth_poses/``)."""
    if not scene.frames:
        return {"files": [], "meta": []}  # what scenes without frames have always recorded
    import cv2

    from hdabench.io.colmap_text import write_model
    from hdabench.render.camera import PinholeCamera

    first = scene.frames[0]
    h, w = first.image.shape
    if any(
        fr.image.shape != (h, w) or not np.array_equal(fr.K, first.K) or fr.bits != first.bits
        for fr in scene.frames
    ):
        raise InputError(f"scene {scene.id}: descent frames must share one camera, size and bit depth")
    cam = PinholeCamera.from_matrix(first.K, w, h)
    names = [f"frame_{i:03d}.png" for i in range(len(scene.frames))]
    (tmp / "frames").mkdir()
    for fr, name in zip(scene.frames, names, strict=False):
        dn = _to_dn(fr.image, first.bits, f"scene {scene.id} {name}")
        if not cv2.imwrite(str(tmp / "frames" / name), dn):
            raise InputError(f"{tmp / 'frames' / name}: could not write the frame")
    write_model(tmp / "frames", cam, [(fr.R, fr.t) for fr in scene.frames], names)
    files = [f"frames/{n}" for n in names] + [
        f"frames/{n}" for n in ("cameras.txt", "images.txt", "points3D.txt")
    ]
    if scene.true_poses:
        write_model(tmp / "truth_poses", cam, [(p.R, p.t) for p in scene.true_poses], names)
        files += [f"truth_poses/{n}" for n in ("cameras.txt", "images.txt", "points3D.txt")]
    meta: dict[str, Any] = {"count": len(names), "bits": first.bits, "true_poses": bool(scene.true_poses)}
    times = [fr.time_s for fr in scene.frames]
    if any(t is not None for t in times):  # scenes whose frames carry no times record what they always did
        if any(t is None for t in times):
            raise InputError(f"scene {scene.id}: some descent frames carry a time and some do not")
        meta["times_s"] = times
    return {"files": files, "meta": meta}


def _read_model(scene_dir: Path, meta: dict[str, Any], sub: str) -> list[Any]:
    from hdabench.io.colmap_text import read_cameras, read_images

    cams = read_cameras(_verified(scene_dir, meta, f"{sub}/cameras.txt"))
    images = read_images(_verified(scene_dir, meta, f"{sub}/images.txt"))
    for im in images:
        if im.camera_id not in cams:
            raise InputError(
                f"{scene_dir / sub / 'images.txt'}: image {im.name} names camera {im.camera_id}, "
                "which cameras.txt does not have"
            )
    return [(im, cams[im.camera_id]) for im in images]


def _read_frames(scene_dir: Path, meta: dict[str, Any]) -> tuple[DescentFrame, ...]:
    fm = meta.get("frames") or {}
    if not fm:
        return ()
    import cv2

    bits = int(fm["bits"])
    model = _read_model(scene_dir, meta, "frames")
    times = fm.get("times_s")
    ok = isinstance(times, list) and all(type(t) in (int, float) for t in times)  # bool is not a time
    if times is not None and (not ok or len(times) != len(model)):
        raise InputError(
            f"{scene_dir / 'scene.json'}: frames.times_s must list one time (s) per frame ({len(model)})"
        )
    frames = []
    for k, (im, cam) in enumerate(model):
        path = _verified(scene_dir, meta, f"frames/{im.name}")
        dn = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if dn is None or dn.ndim != 2 or dn.shape != (cam.height, cam.width):
            raise InputError(f"{path}: not a single-band {cam.width}x{cam.height} frame")
        image = _from_dn(dn, bits)
        t = None if times is None else times[k]
        frames.append(DescentFrame(image=image, K=cam.K, R=im.R, t=im.t, bits=bits, time_s=t))
    return tuple(frames)


def _input_fields(scene_dir: Path, meta: dict[str, Any], with_frames: bool = True) -> dict[str, Any]:
    frames = _read_frames(scene_dir, meta) if with_frames else ()
    lidar = _read_tif(_verified(scene_dir, meta, "lidar_dem_m.tif")) if meta.get("has_lidar") else None
    return {
        "id": meta["id"],
        "body": meta["body"],
        "gsd_m": float(meta["gsd_m"]),
        "crs_wkt": meta["crs_wkt"],
        "transform": tuple(meta["transform"]),
        "sun": Sun(**meta["sun"]),
        "image": _read_image(scene_dir, meta),
        "frames": frames,
        "lidar_dem_m": lidar,
        "lander": meta["truth"]["lander"],
    }


def read_scene_input(scene_dir: str | Path, with_frames: bool = True) -> SceneInput:
    """Read only what a method may see (no truth files are opened); ``with_frames=False``
    leaves the descent frames out (the ``2d`` track)."""
    d = Path(scene_dir)
    meta = _load_meta(d)
    return _shaped(d, meta, SceneInput(**_input_fields(d, meta, with_frames)))


def scene_shape(scene_dir: str | Path) -> tuple[int, int]:
    """(rows, cols) of a scene: scene.json's ``shape``, or, where an older scene.json has none,
    its image's (only then is a layer read)."""
    d = Path(scene_dir)
    shape = _load_meta(d).get("shape")
    if shape is not None:
        return int(shape[0]), int(shape[1])
    return read_scene_input(d, with_frames=False).shape


def _shaped(d: Path, meta: dict[str, Any], si: SceneInput) -> SceneInput:
    """``si``, refused when scene.json's shape is not its image's."""
    if meta.get("shape") is not None and tuple(meta["shape"]) != si.shape:
        raise InputError(f"{d / 'scene.json'}: shape {meta['shape']} but image.tif is {list(si.shape)}")
    return si


def read_scene(scene_dir: str | Path, with_frames: bool = True) -> Scene:
    """Read a whole scene, verifying the sha256 of every file it loads; ``with_frames=False``
    leaves the descent frames and their true poses out (every track but ``sequence``)."""
    d = Path(scene_dir)
    meta = _load_meta(d)
    fields_ = _input_fields(d, meta, with_frames)
    layers = {name: _read_tif(_verified(d, meta, f"{name}.tif")) for name in _TRUTH_FLOAT + _TRUTH_MASK}
    truth = TruthLayers(
        **{k: v for k, v in layers.items()},
        lander=meta["truth"]["lander"],
        definition=meta["truth"]["definition"],
    )
    prov = meta.get("provenance", {})
    true_poses: tuple[FramePose, ...] = ()
    if with_frames and (meta.get("frames") or {}).get("true_poses"):
        true_poses = tuple(FramePose(im.R, im.t) for im, _ in _read_model(d, meta, "truth_poses"))
    return Scene(
        true_poses=true_poses,
        input=_shaped(d, meta, SceneInput(**fields_)),
        truth=truth,
        craters=_read_features(_verified(d, meta, "craters.csv"), "depth_m"),
        rocks=_read_features(_verified(d, meta, "rocks.csv"), "height_m"),
        provenance=Provenance(
            generator=prov.get("generator", "unknown"),
            generator_version=prov.get("generator_version", "0"),
            seed=prov.get("seed"),
            sources=tuple(prov.get("sources", ())),
            params=prov.get("params", {}),
        ),
    )
