"""Fitting a method before evaluation, and keeping the fitted model with its results.

A method with ``fit`` is trained once per run on the suite's train split, in the main
process, before any scene runs. What ``fit`` receives depends on the method's ``fit_on``:

* ``"scenes"`` (the default): the list of train-split :class:`~hdabench.model.scene.Scene`
  objects, truth included;
* ``"tiles"``: a :class:`~hdabench.datasets.tiles.TileDataset` of the train split, made by
  ``hdabench tiles`` (npz format, all layers, ``fit_tile_size`` px windows every
  ``fit_tile_size`` px, default 256) into ``<data dir>/tiles/<suite>-<sha256[:12]>-<size>``
  and reused by every later fit on the same suite.

The fitted method is pickled to ``model.pkl`` in the run folder, and ``run.json`` records
its sha256, size, the fit time and what it was fitted on (``model``), and the suite it was
fitted on (``fitted_on``: name, sha256, split, tiles sha256) beside the suite it scored.
Running the same run again (to resume it or to score it once more) loads that file instead
of fitting again, when its sha256 is the recorded one, and keeps the model record.

The transfer protocol: a method fitted on one suite's train split may be scored on any suite.

* ``--model PATH`` (a run folder or its ``model.pkl``) reuses the model of another run of
  the same method, version, parameters and source, on any suite.
* ``--fit-suite A`` fits on A's train split.

Every fit is cached in ``<data dir>/models/<method>-<key>`` (key: method, version,
parameters, source, the hdabench version, the fit suite's sha256), so a method is fitted
once per suite: a run on A's test split, a later ``--fit-suite A`` run and every sweep
variant scored with it share one model.

Validation: a method whose ``fit`` takes a ``val`` keyword gets the val split in the same
form (``fit(train, val=...)``: scenes, or tiles of ``<...>-<size>-val``), or ``val=None``
when the fit suite has none. It may select its settings on it (``unet`` picks its epoch and
calibrates on it); it never sees a test split.

Tracks: on the ``lidar`` track a method fitted on scenes gets train (and val) scenes whose
input holds the lidar DEM of the run's profile (``SceneInput.lidar_dem_m``), simulated by
the track's own simulation and seed (:meth:`hdabench.harness.tracks.Track.method_input`);
the profile joins the model's cache key. Tiles hold no lidar DEM.

Either way a suite with no train split (an ingested product) can be scored. A run fitted on
another suite than it scores lies in ``<run>-fit-<A>``. A model file is a pickle: load only
your own.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import pickle
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hdabench import __version__
from hdabench.datasets.suite_ref import SuiteRef, open_suite
from hdabench.datasets.tiles import TileDataset, write_tiles
from hdabench.exec.procs import FolderLock
from hdabench.harness.record import RunRecord, without_own_version
from hdabench.harness.tracks import get_track
from hdabench.io.scene_io import read_scene
from hdabench.lidar.profile import get_lidar
from hdabench.model.scene import Scene, SceneInput
from hdabench.util.atomic import atomic_path, write_text_atomic
from hdabench.util.errors import InputError
from hdabench.util.hashing import sha256_bytes
from hdabench.util.paths import data_dir

MODEL_FILE = "model.pkl"
FIT_ON = ("scenes", "tiles")


def _load(path: Path, want_sha: str | None, lm: Any) -> tuple[bytes, Any]:
    blob = path.read_bytes()
    got = sha256_bytes(blob)
    if want_sha is not None and got != want_sha:
        raise InputError(
            f"{path}: sha256 {got[:12]}... is not the {want_sha[:12]}... its run.json records; "
            "the model file was changed: delete it to fit again, or use another --run"
        )
    try:
        method = pickle.loads(blob)
    except Exception as err:  # a damaged pickle can raise almost anything
        raise InputError(
            f"{path}: cannot be loaded as a fitted {lm.name} model ({type(err).__name__}: {err})"
        ) from None
    if type(method) is not type(lm.method):
        raise InputError(
            f"{path}: holds a {type(method).__name__}, not a fitted {lm.name} ({type(lm.method).__name__})"
        )
    return blob, method


def other_run_model(path: Path, lm: Any) -> tuple[Path, RunRecord]:
    """The model file of ``--model PATH`` and its run's record, checked against this run's
    method (name, version, parameters, source); the suite it was fitted on may be any."""
    file = path / MODEL_FILE if path.is_dir() else path
    if not file.is_file():
        raise InputError(f"--model {path}: no {MODEL_FILE} there (give a run folder of a fitted method)")
    try:
        rec = RunRecord.read(file.parent)
    except InputError:
        rec = None
    if rec is None or not rec.model:
        raise InputError(f"--model {path}: {file.parent / 'run.json'} records no fitted model")
    checks = {
        "method": (rec.method.name, lm.name),
        "method version": (rec.method.version, lm.version),
        "method params": (
            without_own_version(rec.method.params, rec.method.version),
            without_own_version(lm.params, lm.version),
        ),
        "method source": (rec.method.source_sha256, lm.source_sha256),
    }
    for what, (a, b) in checks.items():
        if a != b:
            raise InputError(f"--model {path}: fitted with another {what} ({a!r} != {b!r})")
    return file, rec


def fit_plan(
    lm: Any, scored: SuiteRef, model: str | Path | None, fit_suite: str | None
) -> tuple[dict[str, Any], SuiteRef | None]:
    """Where a fitted method's model comes from, checked before anything is written: the
    ``fitted_on`` record, and the suite to fit on (None: ``model`` gives it)."""
    if model is not None and fit_suite is not None:
        raise InputError("give --model (a fitted run) or --fit-suite (a suite to fit on), not both")
    if not hasattr(lm.method, "fit"):
        if model is not None or fit_suite is not None:
            flag = "--model" if model is not None else "--fit-suite"
            raise InputError(f"{flag}: method {lm.name} is not fitted (it has no fit()), so it has no model")
        return {}, None
    if model is not None:
        _, rec = other_run_model(Path(model), lm)
        return rec.fitted_suite(), None
    ref = open_suite(fit_suite) if fit_suite is not None else scored
    if not ref.scene_ids("train"):
        hint = (
            ""
            if fit_suite is not None
            else "; score it with a model fitted elsewhere: --fit-suite SUITE or --model RUN"
        )
        raise InputError(f"suite {ref.name} has no train scenes to fit {lm.name} on{hint}")
    return {"name": ref.name, "sha256": ref.meta["sha256"], "split": "train", "tiles_sha256": None}, ref


def _fit_input(
    lm: Any, suite_ref: SuiteRef, log: Callable[[str], None], split: str = "train", lidar: str | None = None
) -> tuple[Any, dict[str, Any]]:
    """What ``fit`` is given for ``split`` (module docstring), and how results describe it."""

    fit_on = str(getattr(lm.method, "fit_on", "scenes"))
    if fit_on not in FIT_ON:
        raise InputError(f"method {lm.name}: fit_on must be one of {FIT_ON}, got {fit_on!r}")
    ids = suite_ref.scene_ids(split)
    if not ids:
        raise InputError(f"suite {suite_ref.name} has no {split} scenes to fit {lm.name} on")
    if fit_on == "scenes":
        seen = f", with the lidar DEMs of {lidar}" if lidar else ""
        log(f"fitting {lm.name} on {len(ids)} {split} scenes{seen}")
        suite_ref.check_scenes(ids)
        scenes = [_track_scene(read_scene(suite_ref.scene_dir(s)), lidar) for s in ids]
        return scenes, {"fit_on": "scenes", "n_scenes": len(ids)} | ({"lidar": lidar} if lidar else {})
    size = getattr(lm.method, "fit_tile_size", 256)
    if not (isinstance(size, int) and size >= 8):
        raise InputError(f"method {lm.name}: fit_tile_size must be an integer >= 8, got {size!r}")
    sha = suite_ref.meta["sha256"]
    suffix = "" if split == "train" else f"-{split}"
    out = data_dir() / "tiles" / f"{suite_ref.name}-{sha[:12]}-{size}{suffix}"
    rep = write_tiles(str(suite_ref.folder), out, split=split, size=size, stride=size, fmt="npz")
    head = json.loads((out / "tiles.json").read_text(encoding="utf-8"))
    log(f"fitting {lm.name} on {rep.n_tiles} {split} tiles of {size} px from {rep.n_scenes} scenes ({out})")
    desc = {"fit_on": "tiles", "tiles": str(out), "tiles_sha256": head["sha256"], "n_tiles": rep.n_tiles,
            "tile_size": size, "n_scenes": rep.n_scenes}  # fmt: skip
    return TileDataset(out, split=split), desc


def _track_scene(scene: Scene, lidar: str | None) -> Scene:
    """``scene`` as a fit on the track sees it: with the lidar DEM of profile ``lidar``."""
    if lidar is None:
        return scene
    seen = get_track("lidar").method_input(scene, False, get_lidar(lidar))
    if not isinstance(seen, SceneInput):
        raise InputError(f"scene {scene.id}: lidar track gave a fit a {type(seen).__name__}, not an input")
    return dataclasses.replace(scene, input=seen)


def takes_val(method: Any) -> bool:
    """Whether ``method.fit`` takes the val split (a ``val`` keyword)."""
    try:
        return "val" in inspect.signature(method.fit).parameters
    except (TypeError, ValueError):
        return False


def fitted_model(
    lm: Any,
    fit_ref: SuiteRef | None,
    folder: Path,
    reuse: str | Path | None,
    log: Callable[[str], None],
    resuming: bool,
    recorded: dict[str, Any],
    lidar: str | None = None,
) -> tuple[bytes, dict[str, Any]]:
    """The pickled fitted method for a run, and the ``model`` record of its run.json: loaded
    from ``reuse``, or from this run's own ``model.pkl`` when ``recorded`` (the run's earlier
    record) gives its sha256, else from the model cache of ``fit_ref``, fitting on its train
    split (once per cache key) when the cache has none; ``lidar``: the run's lidar profile
    on the lidar track (module docstring)."""
    own = folder / MODEL_FILE
    if reuse is not None:
        file, run_rec = other_run_model(Path(reuse), lm)
        rec = dict(run_rec.model or {})
        blob, _ = _load(file, rec.get("sha256"), lm)
        log(f"using the fitted model of {file.parent} (sha256 {rec['sha256'][:12]}...)")
        _copy(blob, file, own)
        return blob, {**rec, "copied_from": str(file)}
    rec = recorded
    if own.is_file() and rec.get("sha256"):
        blob, _ = _load(own, rec["sha256"], lm)
        log(f"using this run's fitted model {own} (sha256 {rec['sha256'][:12]}...)")
        return blob, rec
    if fit_ref is None:
        raise InputError(f"method {lm.name}: no suite to fit on and no --model")
    if resuming:
        log(f"run {folder} has results but no fitted model: taking it from the model cache or fitting again")
    blob, meta = _cached_fit(lm, fit_ref, own, log, _fit_lidar(lm, lidar))
    log(f"model saved to {own}")
    return blob, meta


def _copy(blob: bytes, src: Path | None, own: Path) -> None:
    if src is None or src.resolve() != own.resolve():
        with atomic_path(own) as tmp:
            tmp.write_bytes(blob)


def _fit_lidar(lm: Any, lidar: str | None) -> str | None:
    """The lidar profile a fit sees: the run's, for a method fitted on scenes (tiles hold none)."""
    return lidar if str(getattr(lm.method, "fit_on", "scenes")) == "scenes" else None


def _fit(
    lm: Any, fit_ref: SuiteRef, log: Callable[[str], None], lidar: str | None = None
) -> tuple[bytes, dict[str, Any]]:
    """Fit now (on train, with val where ``fit`` takes it): the pickled method and its model record."""
    fit_arg, desc = _fit_input(lm, fit_ref, log, "train", lidar)
    kwargs: dict[str, Any] = {}
    if takes_val(lm.method):
        has_val = bool(fit_ref.scene_ids("val"))
        val_arg, val_desc = _fit_input(lm, fit_ref, log, "val", lidar) if has_val else (None, {})
        kwargs["val"] = val_arg
        desc["val"] = {k: v for k, v in val_desc.items() if k != "fit_on"} or None
    t0 = time.perf_counter()
    lm.method.fit(fit_arg, **kwargs)
    fit_s = time.perf_counter() - t0
    try:
        blob = pickle.dumps(lm.method)
    except Exception as err:
        raise InputError(f"method {lm.name}: a fitted method must be picklable ({err})") from None
    report = getattr(lm.method, "fit_report", None)
    meta = {
        "file": MODEL_FILE,
        "sha256": sha256_bytes(blob),
        "bytes": len(blob),
        "fit_s": round(fit_s, 3),
        **desc,
    }
    if isinstance(report, dict):
        meta["report"] = json.loads(json.dumps(report, default=str))
    log(f"fitted {lm.name} in {fit_s:.1f} s on {fit_ref.name} [train]")
    return blob, meta


def model_cache(lm: Any, fit_ref: SuiteRef, lidar: str | None = None) -> Path:
    """The cache folder of ``lm`` fitted on ``fit_ref``'s train split (module docstring), on
    the lidar DEMs of profile ``lidar`` where the fit sees them (the key of a fit without
    one is as it was before lidar fits existed)."""
    key = json.dumps(
        {"method": lm.name, "version": lm.version, "params": lm.params, "source": lm.source_sha256,
         "hdabench": __version__,  # a registered method's code changes with the package (source: None)
         "suite_sha256": fit_ref.meta["sha256"], "fit_on": str(getattr(lm.method, "fit_on", "scenes")),
         "fit_tile_size": getattr(lm.method, "fit_tile_size", None)} | ({"lidar": lidar} if lidar else {}),
        sort_keys=True, default=str,
    )  # fmt: skip
    return data_dir() / "models" / f"{lm.name}-{sha256_bytes(key.encode())[:16]}"


def _cached_fit(
    lm: Any, fit_ref: SuiteRef, own: Path, log: Callable[[str], None], lidar: str | None = None
) -> tuple[bytes, dict[str, Any]]:
    """The model of ``lm`` fitted on ``fit_ref``: from the cache, else fitted once and cached."""
    cache = model_cache(lm, fit_ref, lidar)
    with FolderLock(cache, "model cache"):
        record = cache / "model.json"
        if record.is_file() and (cache / MODEL_FILE).is_file():
            try:
                meta = json.loads(record.read_text(encoding="utf-8"))
                blob, _ = _load(cache / MODEL_FILE, meta["sha256"], lm)
                log(f"using {lm.name} fitted on {fit_ref.name} from the model cache {cache}")
                _copy(blob, None, own)
                return blob, {**meta, "copied_from": str(cache / MODEL_FILE)}
            except (json.JSONDecodeError, UnicodeDecodeError, KeyError, InputError) as err:
                log(f"model cache {cache} unusable ({err}): fitting again")
        blob, meta = _fit(lm, fit_ref, log, lidar)
        with atomic_path(cache / MODEL_FILE) as tmp:
            tmp.write_bytes(blob)
        write_text_atomic(record, json.dumps(meta, indent=1))
    _copy(blob, None, own)
    return blob, {**meta, "copied_from": str(cache / MODEL_FILE)}


def fitted_for_scene(
    lm: Any, scene_dir: Path, model: str | Path | None, fit_suite: str | None, log: Callable[[str], None]
) -> Any:
    """The fitted method to draw one scene with (``hdabench show --method``): from ``model``
    (a fitted run), else fitted on ``fit_suite``'s train split, else on the train split of
    the suite the scene is in; through the model cache, so a method fitted by ``eval``
    before is not fitted again. A method without ``fit`` is returned as it is."""
    import tempfile

    home = scene_dir.resolve().parent.parent
    if not hasattr(lm.method, "fit"):
        if model is not None or fit_suite is not None:
            flag = "--model" if model is not None else "--fit-suite"
            raise InputError(f"{flag}: method {lm.name} is not fitted (it has no fit()), so it has no model")
        return lm.method
    if model is None and fit_suite is None and not (home / "suite.json").is_file():
        raise InputError(
            f"method {lm.name} is fitted, and {scene_dir} is in no suite to fit it on: "
            "give --fit-suite SUITE or --model RUN"
        )
    scored = open_suite(fit_suite or str(home)) if model is None else open_suite(str(home))
    _, fit_ref = fit_plan(lm, scored, model, fit_suite)

    def quiet_copy(m: str) -> None:  # the model's copy goes to a temporary folder: not news
        if not m.startswith("model saved to"):
            log(m)

    with tempfile.TemporaryDirectory() as tmp:
        blob, _ = fitted_model(lm, fit_ref, Path(tmp), model, quiet_copy, False, {})
    return pickle.loads(blob)
