"""Named, versioned suites of scenes, and building them (``hdabench build``).

A suite folder holds ``suite.json`` and ``scenes/<id>/``. ``suite.json`` names the
suite, its generator version, seed, lander and truth definition, the split of every
scene and the sha256 of every scene's files; ``complete`` turns true only when every
scene is built and verified. Building resumes: scenes already on disk that verify
(every file's hash) and match their spec are skipped; corrupted ones are rebuilt.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hdabench import __version__
from hdabench.exec.map import map_scenes
from hdabench.exec.procs import FolderLock, resolve_workers
from hdabench.io.manifest import FORMAT, SuiteManifest, scene_hash, splits_of, write_incomplete
from hdabench.io.scene_io import read_scene
from hdabench.render.trajectory import GlideApproach
from hdabench.synth.craters import CraterPopulation
from hdabench.synth.descent import DescentSpec
from hdabench.synth.scene_gen import GENERATOR, SceneSpec, generate_scene
from hdabench.synth.terrain import TerrainClass
from hdabench.util.errors import HdabenchError, InputError, did_you_mean
from hdabench.util.paths import suite_dir

MOON_CLASSES = (
    TerrainClass(
        "smooth-mare", rms_slope_deg=2.5, hurst=0.85,
        craters=CraterPopulation(0.12, 3.5, 0.5, 40.0, fresh_fraction=0.05, degradation_range=(0.1, 0.3)),
        rock_k=0.003,
    ),
    TerrainClass(
        "rocky-mare", rms_slope_deg=3.5, hurst=0.8,
        craters=CraterPopulation(0.25, 3.5, 0.5, 40.0, fresh_fraction=0.1, degradation_range=(0.05, 0.3)),
        rock_k=0.02,
    ),
    TerrainClass(
        "cratered-highland", rms_slope_deg=5.0, hurst=0.75,
        craters=CraterPopulation(0.6, 4.0, 0.5, 40.0, fresh_fraction=0.1, degradation_range=(0.05, 0.3)),
        rock_k=0.008,
    ),
    TerrainClass(
        "fresh-ejecta", rms_slope_deg=3.0, hurst=0.8,
        craters=CraterPopulation(0.2, 3.5, 0.5, 40.0, fresh_fraction=0.1, degradation_range=(0.05, 0.3)),
        rock_k=0.01, ejecta_crater_d_m=(50.0, 90.0), ejecta_rock_k=0.15,
    ),
)  # fmt: skip

# Mars classes, for augmenting Mars DEMs (hdabench ingest --augment): craters from the Martian
# production function (Ivanov 2001) on Hesperian-age plains, rocks from the Golombek & Rapp
# (1997) model at a moderate and a high abundance k (both assumed, bracketing the Viking and
# Pathfinder landing sites that model was fitted to); few small craters survive eolian infill,
# hence small equilibrium fractions (assumed).
MARS_CLASSES = (
    TerrainClass(
        "mars-plains", rms_slope_deg=3.0, hurst=0.8,
        craters=CraterPopulation(0.05, 3.5, 0.5, 40.0, fresh_fraction=0.05, degradation_range=(0.1, 0.3),
                                 body="mars"),
        rock_k=0.07,
    ),
    TerrainClass(
        "mars-rocky", rms_slope_deg=4.0, hurst=0.8,
        craters=CraterPopulation(0.1, 3.5, 0.5, 40.0, fresh_fraction=0.1, degradation_range=(0.05, 0.3),
                                 body="mars"),
        rock_k=0.15,
    ),
)  # fmt: skip
TERRAIN_CLASSES = (*MOON_CLASSES, *MARS_CLASSES)  # every class, for --augment and `list terrains`


@dataclass(frozen=True)
class SuiteDef:
    """A named suite: terrain classes x sun elevations x replicates, with split rules."""

    name: str
    description: str
    classes: tuple[TerrainClass, ...]
    sun_elevations_deg: tuple[float, ...]
    replicates: int
    size: int
    gsd_m: float
    seed: int
    lander: str = "nova-c"
    definition: str = "pads"
    frames: int = 0  # descent frames per scene (the sequence track); 0: none
    frame_px: int = 1024
    approach: GlideApproach | None = None  # None: the default glide of hdabench.render.trajectory

    def specs(self, seed: int | None = None) -> list[tuple[SceneSpec | DescentSpec, str]]:
        """Every scene spec with its split (train / val / test), in build order.

        Replicate 0 of every (class, sun) cell is train; replicate 1 is test or val
        alternating over the cells; further replicates are train. With one replicate, the
        cells cycle test, val, train, train along each class's sun elevations (shifted by
        one per class), so every class and every sun elevation has one test scene.
        """
        s = self.seed if seed is None else seed
        out: list[tuple[SceneSpec | DescentSpec, str]] = []
        index = 0
        for ci, tc in enumerate(self.classes):
            for ei, elev in enumerate(self.sun_elevations_deg):
                for rep in range(self.replicates):
                    if self.replicates == 1:  # one scene per cell: each class has a test and a val scene
                        split = ("test", "val", "train", "train")[(ci + ei) % 4]
                    else:
                        split = "train" if rep != 1 else ("test" if (ci + ei) % 2 == 0 else "val")
                    spec = SceneSpec(
                        self.name,
                        index,
                        tc,
                        elev,
                        self.size,
                        self.gsd_m,
                        s,
                        self.lander,
                        self.definition,
                        site_lat_deg=-8.0 + 4.0 * ci,
                        site_lon_deg=20.0 + 3.0 * ei,
                    )
                    if self.frames:
                        out.append(
                            (
                                DescentSpec(
                                    spec,
                                    self.frames,
                                    self.frame_px,
                                    approach=self.approach or GlideApproach(),
                                ),
                                split,
                            )
                        )
                    else:
                        out.append((spec, split))
                    index += 1
        return out


SUITES = {
    "synth-moon-v1": SuiteDef(
        name="synth-moon-v1",
        description="32 lunar scenes, 1024x1024 at 0.1 m/px: 4 terrain classes x sun elevation 5-20 deg x 2",
        classes=MOON_CLASSES,
        sun_elevations_deg=(5.0, 10.0, 15.0, 20.0),
        replicates=2,
        size=1024,
        gsd_m=0.1,
        seed=2026,
    ),
    "synth-moon-tiny": SuiteDef(
        name="synth-moon-tiny",
        description="4 small lunar scenes, 256x256 at 0.1 m/px: smoke tests of an install, not for ranking",
        classes=MOON_CLASSES[1:2],
        sun_elevations_deg=(10.0, 20.0),
        replicates=2,
        size=256,
        gsd_m=0.1,
        seed=2026,
    ),
    "synth-moon-descent-v1": SuiteDef(
        name="synth-moon-descent-v1",
        description=(
            "16 lunar descent scenes: 4 terrain classes x sun elevation 5-20 deg, 1024x1024 landing areas "
            "at 0.1 m/px, each with 20 perspective frames of 1024x1024 from 400 m to 150 m (sequence track)"
        ),
        classes=MOON_CLASSES,
        sun_elevations_deg=(5.0, 10.0, 15.0, 20.0),
        replicates=1,
        size=1024,
        gsd_m=0.1,
        seed=2027,
        frames=20,
    ),
}


def get_suite(name: str) -> SuiteDef:
    """A registered suite by name, with "did you mean" on a typo."""
    if name not in SUITES:
        raise InputError(f"unknown suite {name!r}{did_you_mean(name, list(SUITES))}")
    return SUITES[name]


def _suite_header(d: SuiteDef, seed: int, name: str | None = None) -> dict[str, Any]:
    """suite.json's fixed part; ``name`` (default the definition's) differs for a build with
    another seed or frame count, which is another suite (``built_from`` names the definition)."""
    return {
        "format": FORMAT,
        "name": name or d.name,
        "built_from": d.name,
        "description": d.description,
        "generator": GENERATOR,
        "generator_version": __version__,
        "seed": seed,
        "lander": d.lander,
        "truth_definition": d.definition,
        "size": d.size,
        "gsd_m": d.gsd_m,
        **({"frames": d.frames, "frame_px": d.frame_px} if d.frames else {}),
    }


def _check_out_dir(out: Path, header: dict[str, Any]) -> None:
    meta_path = out / "suite.json"
    if meta_path.exists():
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise InputError(f"{meta_path}: not valid JSON ({err}); use another --out") from None
        # not generator_version: the scenes an older version made are rebuilt (_scene_ok)
        keys = ("format", "name", "seed", "size", "gsd_m", "lander", "truth_definition", "frames", "frame_px")
        diff = [k for k in keys if meta.get(k) != header.get(k)]
        if diff:
            got = ", ".join(f"{k}={meta.get(k)!r}" for k in diff)
            raise InputError(f"{out} holds a different suite ({got}); choose another --out or delete it")
    elif out.exists() and any(p for p in out.iterdir() if not p.name.startswith(".")):
        raise InputError(f"{out} is not empty and holds no suite.json; choose an empty --out")


STALE = "built by another generator version or spec"


def _scene_ok(scene_dir: Path, spec: SceneSpec | DescentSpec) -> str | None:
    """None if the scene on disk verifies and matches ``spec``, else the reason."""
    if not (scene_dir / "scene.json").exists():
        return "missing"
    try:
        scene = read_scene(scene_dir)
    except HdabenchError as err:
        return str(err)
    p = scene.provenance
    want = spec.params()
    have = {k: p.params.get(k) for k in want}
    seed = spec.scene.seed if isinstance(spec, DescentSpec) else spec.seed
    if p.generator_version != __version__ or p.seed != seed or have != want:
        return STALE
    return None


def _build_one(spec: SceneSpec | DescentSpec, scenes_dir: str) -> str:
    from hdabench.io.scene_io import write_scene

    if isinstance(spec, DescentSpec):
        from hdabench.synth.descent import generate_descent_scene

        write_scene(generate_descent_scene(spec), scenes_dir)
    else:
        write_scene(generate_scene(spec), scenes_dir)
    return spec.scene_id


def build_suite(
    name: str,
    out: str | Path | None = None,
    workers: int = 1,
    seed: int | None = None,
    log: Callable[[str], None] = print,
    progress: Callable[[int, int], None] | None = None,
    _override: dict[str, Any] | None = None,
    frames: int | None = None,
    scheduler: str | None = None,
) -> Path:
    """Build (or resume) suite ``name`` into ``out`` (default: the data dir); return its folder.

    ``workers``: 0 = all CPUs, capped at the CPUs and the scenes to build. One process at a
    time builds a folder (:class:`~hdabench.exec.procs.FolderLock`); workers die with it.
    ``scheduler``: build the scenes on that Dask cluster, whose workers write them into the
    suite folder (which they must see: the same machine or a shared file system); a scene
    is a pure function of its spec, so the suite's sha256 is the local build's.

    ``frames`` changes the descent frames per scene of a sequence suite (its folder in the
    data dir is then ``NAME-framesN``). ``_override`` replaces SuiteDef fields (tests build
    small variants with it).
    """
    d = get_suite(name)
    if _override:
        d = replace(d, **_override)
    suffix = ""
    if frames is not None and frames != d.frames:
        if not d.frames:
            raise InputError(f"suite {name!r} has no descent frames; --frames applies to sequence suites")
        if not 2 <= frames <= 50:
            raise InputError(f"--frames must be in 2..50, got {frames}")
        d = replace(d, frames=frames)
        suffix = f"-frames{frames}"
    resolve_workers(workers, 1)  # refuses a bad count before anything is written
    s = d.seed if seed is None else seed
    own_name = (name if seed is None or s == d.seed else f"{name}-seed{s}") + suffix
    folder = Path(out) if out is not None else suite_dir(own_name)
    header = _suite_header(d, s, own_name)
    _check_out_dir(folder, header)
    with FolderLock(folder, "suite"):  # one builder per suite folder
        scenes_dir = folder / "scenes"
        scenes_dir.mkdir(parents=True, exist_ok=True)
        specs = d.specs(s)
        write_incomplete(folder, header)

        todo = []
        stale: list[str] = []
        for spec, _ in specs:
            reason = _scene_ok(scenes_dir / spec.scene_id, spec)
            if reason is None:
                continue
            if reason == STALE:
                stale.append(spec.scene_id)
            elif reason != "missing":
                log(f"rebuilding scene {spec.scene_id}: {reason}")
            todo.append(spec)
        if stale:
            log(f"rebuilding {len(stale)} scene(s) {STALE} (e.g. {stale[0]})")
        done = len(specs) - len(todo)
        if progress:
            progress(done, len(specs))
        jobs = [(spec, str(scenes_dir)) for spec in todo]
        for _ in map_scenes(_build_one, jobs, workers, scheduler, log):
            done += 1
            if progress:
                progress(done, len(specs))

        entries = []
        built = {spec.scene_id for spec in todo}
        for spec, split in specs:
            sd = scenes_dir / spec.scene_id
            reason = _scene_ok(sd, spec) if spec.scene_id in built else None  # others verified above
            if reason is not None:
                raise HdabenchError(f"scene {spec.scene_id} failed verification after building: {reason}")
            base = spec.scene if isinstance(spec, DescentSpec) else spec
            entries.append({
                "id": spec.scene_id,
                "split": split,
                "terrain": base.terrain.name,
                "sun_elevation_deg": base.sun_elevation_deg,
                "scene_sha256": scene_hash(sd),
            })  # fmt: skip
        SuiteManifest(header, entries, splits_of(entries)).write(folder)
        return folder


def find_scene(ref: str) -> Path:
    """A scene folder from a path, or from a scene id in a suite of the data dir."""
    p = Path(ref)
    if (p / "scene.json").exists():
        return p
    from hdabench.util.paths import data_dir

    root = data_dir() / "suites"
    if root.is_dir():
        for suite in sorted(root.iterdir()):
            cand = suite / "scenes" / ref
            if (cand / "scene.json").exists():
                return cand
    raise InputError(f"scene {ref!r} not found (give a scene folder, or build a suite with 'hdabench build')")


def cpu_workers() -> int:
    """Default worker count: the CPUs this process may use."""
    from hdabench.exec.procs import cpu_count

    return cpu_count()
