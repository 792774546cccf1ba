"""The integrity of a suite on disk: ``suite.json`` against its own sha256, each scene's
``scene.json`` against the sha256 the suite records for it, each layer against the sha256
its ``scene.json`` records (``hdabench verify``; ``eval``, ``tiles`` and the leaderboard
check the first two before they use a scene).

A suite's sha256 is the sha256 of its scenes' ``scene.json`` hashes in order (and, for an
ingest split by fractions, of its split membership), so any edit of a scene's metadata
(its sun, pixel size, shape, ...) changes the scene's hash and is refused by name, and any
edit of the entries changes the suite's.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hdabench.io.manifest import scene_hash
from hdabench.io.manifest import suite_digest as manifest_digest
from hdabench.util.errors import IntegrityError
from hdabench.util.hashing import sha256_file


def suite_digest(meta: dict[str, Any]) -> str:
    """The sha256 a suite.json's entries give (:func:`hdabench.io.manifest.suite_digest`)."""
    return manifest_digest(list(meta.get("scenes", [])), meta.get("splits"), meta.get("split_fractions"))


def check_suite_meta(folder: Path, meta: dict[str, Any]) -> None:
    """Refuse a suite.json whose entries do not give its recorded sha256 (edited by hand)."""
    scenes = meta.get("scenes")
    if not isinstance(scenes, list) or not all(isinstance(e, dict) and "id" in e for e in scenes):
        raise IntegrityError(f"{folder / 'suite.json'}: 'scenes' is not a list of scene entries")
    digest = suite_digest(meta)
    if digest != meta.get("sha256"):
        raise IntegrityError(
            f"{folder / 'suite.json'}: its scene entries give sha256 {digest[:12]}..., not the "
            f"{str(meta.get('sha256'))[:12]}... it records (suite.json was edited); rebuild or re-ingest it"
        )
    of = {str(e["id"]): e.get("split") for e in scenes}
    for split, ids in (meta.get("splits") or {}).items():
        moved = [i for i in ids if of.get(i) != split]
        if moved:
            raise IntegrityError(
                f"{folder / 'suite.json'}: scene {moved[0]} is listed in split {split!r} but its entry "
                f"says {of.get(moved[0])!r} (suite.json was edited)"
            )


def scene_json_sha256(scene_dir: Path) -> str:
    """sha256 of a scene's scene.json (:func:`hdabench.io.manifest.scene_hash`)."""
    return scene_hash(scene_dir)


def check_scene_json(scene_dir: Path, expected: str | None) -> None:
    """Refuse a scene whose scene.json is missing or differs from the suite's record."""
    path = scene_dir / "scene.json"
    if not path.is_file():
        raise IntegrityError(f"scene {scene_dir.name}: {path} is missing")
    actual = scene_json_sha256(scene_dir)
    if actual != expected:
        raise IntegrityError(
            f"scene {scene_dir.name}: scene.json has sha256 {actual[:12]}..., not the "
            f"{str(expected)[:12]}... suite.json records (its metadata was edited: sun, pixel size, "
            "shape, ...); rebuild the suite or restore the scene"
        )


@dataclass
class VerifyReport:
    """What ``hdabench verify`` found: the scenes and files checked, and every difference."""

    suite: str
    folder: Path
    scenes: int = 0
    files: int = 0
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # worth saying, not a difference

    @property
    def ok(self) -> bool:
        return not self.problems


def verify_suite(folder: Path, meta: dict[str, Any]) -> VerifyReport:
    """Check everything of the suite in ``folder`` (its suite.json read as ``meta``): the
    suite's sha256, every scene's scene.json, every file a scene.json lists; and name the
    scene folders the suite does not hold. Collects every difference instead of stopping."""
    rep = VerifyReport(str(meta.get("name")), folder)
    try:
        check_suite_meta(folder, meta)
    except IntegrityError as err:
        rep.problems.append(str(err))
    entries = [e for e in meta.get("scenes", []) if isinstance(e, dict) and "id" in e]
    for e in entries:
        sd = folder / "scenes" / str(e["id"])
        rep.scenes += 1
        try:
            check_scene_json(sd, e.get("scene_sha256"))
        except IntegrityError as err:
            rep.problems.append(str(err))
            continue
        table = json.loads((sd / "scene.json").read_text(encoding="utf-8")).get("sha256", {})
        for rel, want in sorted(table.items()):
            rep.files += 1
            f = sd / rel
            if not f.is_file():
                rep.problems.append(f"scene {sd.name}: {rel} is missing")
            elif (got := sha256_file(f)) != want:
                rep.problems.append(
                    f"scene {sd.name}: {rel} has sha256 {got[:12]}..., not the {want[:12]}... "
                    "scene.json records"
                )
    known = {str(e["id"]) for e in entries}
    scenes_dir = folder / "scenes"
    extra = sorted(p.name for p in scenes_dir.iterdir() if p.is_dir() and p.name not in known) if (
        scenes_dir.is_dir()
    ) else []  # fmt: skip
    if extra:
        rep.notes.append(
            f"{scenes_dir}: {len(extra)} scene folder(s) not in the suite (e.g. {extra[0]}); "
            "they are never used"
        )
    return rep


def layer_differences(a: Path, b: Path) -> dict[str, str]:
    """How two builds of one suite differ, layer by layer: for every layer file whose sha256
    differs in some scene both hold, the number of such scenes and, for a raster, the largest
    absolute difference and the fraction of pixels that differ (e.g. ``image.tif``: "3 of 32
    scenes, max |diff| 0.000244, 1.2e-06 of pixels"). Empty when the layers are the same."""
    import numpy as np
    import rasterio

    def table(folder: Path) -> dict[str, dict[str, str]]:
        out = {}
        for sj in sorted(folder.glob("scenes/*/scene.json")):
            out[sj.parent.name] = json.loads(sj.read_text(encoding="utf-8")).get("sha256", {})
        return out

    ta, tb = table(a), table(b)
    common = sorted(set(ta) & set(tb))
    found: dict[str, list[tuple[float, float]]] = {}
    for sid in common:
        for rel, h in ta[sid].items():
            if tb[sid].get(rel) == h:
                continue
            stat = (float("nan"), float("nan"))
            if rel.endswith(".tif"):
                pa, pb = a / "scenes" / sid / rel, b / "scenes" / sid / rel
                with rasterio.open(pa) as fa, rasterio.open(pb) as fb:
                    xa, xb = fa.read().astype(np.float64), fb.read().astype(np.float64)
                if xa.shape == xb.shape:
                    d = np.abs(xa - xb)
                    both = np.isnan(xa) & np.isnan(xb)
                    d[both] = 0.0
                    stat = (float(np.nanmax(d)) if d.size else 0.0, float(np.mean(d != 0)))
            found.setdefault(rel, []).append(stat)
    out = {}
    for rel, stats in sorted(found.items()):
        text = f"{len(stats)} of {len(common)} scenes"
        if rel.endswith(".tif") and stats:
            text += (f", max |diff| {max(s[0] for s in stats):.3g}, "
                     f"{np.mean([s[1] for s in stats]):.2g} of pixels")  # fmt: skip
        out[rel] = text
    return out
