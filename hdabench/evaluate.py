"""The evaluation harness behind ``hdabench eval``.

For every scene of the chosen split the harness loads the :class:`SceneInput` (the
whole :class:`Scene` only for a ``needs_truth`` method: the oracle), runs the method
in a worker process, times the call, validates the :class:`Detection` and scores it
with metrics ``hda-v1``. Loading and scoring happen in the main process while the
workers run the method, so the harness adds little to the method's own time. An
exception, an invalid output or a crashed worker process marks that scene failed
(with the reason) and scores it as the worst case; the run goes on.

Results go to ``<out>/<suite>/<method>/<run>/``: ``run.json`` (what ran, on what,
with which settings and versions), ``scenes.csv`` (one row per scene) and
``summary.json`` (suite means). Re-running the same run resumes: finished scenes
are never recomputed. A result folder never mixes suites or method versions.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import pickle
import platform
import subprocess
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import pandas as pd

from hdabench import __version__
from hdabench.atomic import atomic_path, write_text_atomic
from hdabench.errors import InputError, IntegrityError, did_you_mean
from hdabench.fitting import fitted_model, other_run_model, recorded_model
from hdabench.landers import get_lander
from hdabench.method import MethodOutputError, validate_detection
from hdabench.metrics import hda_v1, recon_v1
from hdabench.paths import suite_dir
from hdabench.procs import FolderLock, cpu_count, resolve_workers
from hdabench.registry import LoadedMethod, import_for_unpickling, load_method
from hdabench.scene_io import read_scene, read_scene_input
from hdabench.verify import check_scene_json, check_suite_meta
from hdabench.workpool import WorkerPool

SPLITS = ("train", "val", "test", "all")
TRACKS = ("2d", "sequence", "lidar")
DEFAULT_LIDAR = "alhat-flash-lidar"
DEFAULT_TIMEOUT_S = 300.0  # per scene; recorded in run.json ("harness")
RECON_TRACKS = ("sequence",)  # tracks scored with recon-v1 as well as hda-v1
_PACKAGES = ("numpy", "scipy", "rasterio", "opencv-python-headless", "numba", "scikit-image", "pandas")


@dataclass(frozen=True)
class SuiteRef:
    """A built suite on disk."""

    name: str
    folder: Path
    meta: dict[str, Any]

    def scene_ids(self, split: str) -> list[str]:
        return [s["id"] for s in self.meta["scenes"] if split == "all" or s["split"] == split]

    @cached_property
    def _entries(self) -> dict[str, dict[str, Any]]:
        """suite.json's scene entries by id (one pass, not one per scene: up to 10^4 scenes)."""
        return {str(s["id"]): s for s in self.meta["scenes"]}

    def split_of(self, scene_id: str) -> str:
        return str(self._entries[scene_id]["split"])

    def scene_dir(self, scene_id: str) -> Path:
        """The folder of a scene of this suite, its scene.json checked against the sha256
        suite.json records for it (an edited scene is refused by name)."""
        want = (self._entries.get(scene_id) or {}).get("scene_sha256")
        d = self.folder / "scenes" / scene_id
        check_scene_json(d, want)
        return d

    def check_scenes(self, scene_ids: list[str]) -> None:
        """:meth:`scene_dir` for every scene in ``scene_ids``: all edited scenes named at once."""
        bad = []
        for sid in scene_ids:
            try:
                self.scene_dir(sid)
            except IntegrityError as err:
                bad.append((sid, str(err)))
        if len(bad) == 1:
            raise IntegrityError(bad[0][1])
        if bad:
            raise IntegrityError(
                f"suite {self.name}: {len(bad)} scenes differ from what suite.json records: "
                f"{', '.join(sid for sid, _ in bad)} (first: {bad[0][1]}); run: hdabench verify {self.folder}"
            )


def open_suite(ref: str) -> SuiteRef:
    """A complete suite from a folder path or a suite name in the data dir."""
    p = Path(ref)
    folder = p if (p / "suite.json").exists() else suite_dir(ref)
    meta_path = folder / "suite.json"
    if not meta_path.exists():
        raise InputError(_no_suite(ref, meta_path))
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{meta_path}: not valid JSON ({err})") from None
    if not meta.get("complete"):
        raise InputError(
            f"suite {ref!r} in {folder} is incomplete; finish it with: hdabench build "
            f"{meta.get('built_from') or meta.get('name')} --seed {meta.get('seed')} --out {folder}"
        )
    check_suite_meta(folder, meta)
    return SuiteRef(meta["name"], folder, meta)


def _no_suite(ref: str, meta_path: Path) -> str:
    """Why ``ref`` names no suite, and what to run: build a known suite, ingest into a
    folder, or one of the names that are known or built here."""
    from hdabench.paths import data_dir
    from hdabench.suites import SUITES

    if ref in SUITES:
        return f"suite {ref!r} is not built (no {meta_path}); run: hdabench build {ref}"
    built = sorted(p.parent.name for p in (data_dir() / "suites").glob("*/suite.json"))
    names = sorted(set(SUITES) | set(built))
    if "/" in ref or Path(ref).exists():
        return (
            f"{ref}: no suite.json there; build a suite (hdabench build NAME --out {ref}) or ingest "
            f"products into it (hdabench ingest PRODUCT... --out {ref})"
        )
    return (
        f"unknown suite {ref!r}{did_you_mean(ref, names)}; build one with hdabench build NAME, "
        "or give the folder of an ingested suite"
    )


# ---------------------------------------------------------------- worker side
_WORKER: dict[str, Any] = {}


def _worker_init(spec: str, params: dict[str, Any], blob: bytes | None, threads: int) -> None:
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    if blob is not None:
        import_for_unpickling(spec)
    _WORKER["method"] = pickle.loads(blob) if blob is not None else load_method(spec, params).method


def _worker_run(scene: Any) -> tuple[str, Any, float]:
    """Run the method on one scene: ('ok', Detection, seconds) or ('error', message, seconds)."""
    return call_method(_WORKER["method"], scene)


def call_method(method: Any, scene: Any) -> tuple[str, Any, float]:
    """``method(scene)``, timed: ('ok', answer, seconds) or ('error', reason, seconds)."""
    t0 = time.perf_counter()
    try:
        out = method(scene)
    except BaseException as err:  # its own failure, sys.exit() and KeyboardInterrupt too: per scene
        dt = time.perf_counter() - t0
        tb = traceback.extract_tb(err.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        return "error", f"method raised {type(err).__name__}: {err}{where}", dt
    dt = time.perf_counter() - t0
    return "ok", out, dt


# ---------------------------------------------------------------- main side
def _git_hash() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "hdabench": __version__}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


@dataclass
class RunResult:
    """Where a run's results are and its summary."""

    folder: Path
    summary: dict[str, Any]
    table: pd.DataFrame

    @property
    def all_failed(self) -> bool:
        """True when no scene of the run succeeded."""
        return bool(len(self.table)) and bool((self.table["status"] != "ok").all())

    def first_failure(self) -> str:
        """'scene: reason' of the first failed scene ('' if none failed)."""
        bad = self.table[self.table["status"] != "ok"]
        return "" if bad.empty else f"{bad.iloc[0]['scene']}: {bad.iloc[0]['reason']}"


def _row(scene_id: str, split: str, status: str, reason: str, t: float, shape, metrics) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    mpx = shape[0] * shape[1] / 1e6
    return {
        "scene": scene_id,
        "split": split,
        "status": status,
        "reason": reason,
        "time_s": t,
        "mpx": mpx,
        "time_per_mpx_s": t / mpx if mpx else float("nan"),
        **metrics,
    }


def evaluate(
    method_spec: str,
    suite: str = "synth-moon-v1",
    split: str = "test",
    workers: int = 1,
    out: str | Path = "results",
    run: str = "default",
    limit: int | None = None,
    params: dict[str, Any] | None = None,
    track: str = "2d",
    log: Callable[[str], None] = print,
    lidar: str = DEFAULT_LIDAR,
    progress: Callable[[int, int], None] | None = None,
    retry_failed: bool = False,
    model: str | Path | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    scheduler: str | None = None,
) -> RunResult:
    """Evaluate a method on a suite split; resume an existing run of the same name
    (``retry_failed``: run its failed scenes again instead of keeping their failures).
    On the ``lidar`` track the method gets ``SceneInput.lidar_dem_m``, the truth DEM seen by
    the lidar profile ``lidar`` (:mod:`hdabench.lidar`), never the truth DEM itself.
    A method with ``fit`` is fitted once per run and saved in the run folder
    (:func:`hdabench.fitting.fitted_model`); ``model`` reuses another run's fitted model.
    ``workers``: 0 = all CPUs, capped at the CPUs and the scenes to run. ``timeout_s``: a
    scene whose method runs longer fails with reason ``timeout`` (0 = no limit). Only one
    process at a time may write a run folder (:class:`~hdabench.procs.FolderLock`).
    ``scheduler``: run the method calls on that Dask cluster (:mod:`hdabench.cluster`)."""
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}; use one of {SPLITS}")
    if track not in TRACKS:
        raise InputError(f"track {track!r} is not available yet (available: {', '.join(TRACKS)})")
    resolve_workers(workers, 1)  # refuses a bad count before anything runs
    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s >= 0):
        raise InputError(f"--timeout must be a number of seconds >= 0 (0: none), got {timeout_s!r}")
    if limit is not None and limit < 1:
        raise InputError(f"--limit must be >= 1, got {limit}")
    suite_ref = open_suite(suite)
    if track == "sequence" and not suite_ref.meta.get("frames"):
        raise InputError(
            f"suite {suite_ref.name} has no descent frames; the sequence track needs a sequence suite "
            "(hdabench build synth-moon-descent-v1, or hdabench ingest DEM --frames DIR --poses DIR)"
        )
    ids = suite_ref.scene_ids(split)
    if not ids:
        raise InputError(f"suite {suite_ref.name} has no scenes in split {split!r}")
    partial = limit is not None and limit < len(ids)
    ids = ids[:limit] if limit is not None else ids
    suite_ref.check_scenes(ids)  # a scene whose metadata was edited is refused by name, up front
    lm = load_method(method_spec, params)
    cfg = Scoring(hda_v1.MetricsConfig(), recon_v1.ReconConfig() if track in RECON_TRACKS else None)
    folder = Path(out) / suite_ref.name / lm.name / run_folder_name(run, track, lidar)
    run_meta = {
        "run": run,
        "method": {
            "name": lm.name,
            "spec": lm.spec,
            "version": lm.version,
            "params": lm.params,
            "source_sha256": lm.source_sha256,
            "description": lm.description,
        },
        "suite": {
            "name": suite_ref.name,
            "sha256": suite_ref.meta["sha256"],
            "folder": str(suite_ref.folder),
            "split": split,
            "generator_version": suite_ref.meta.get("generator_version"),
            "generator": suite_ref.meta.get("generator"),
            "built_from": suite_ref.meta.get("built_from"),
        },
        "metrics": {
            "version": cfg.hda.version,
            "signature": cfg.hda.signature(),
            "mc_seed": cfg.hda.mc_seed,
            "mc_samples": cfg.hda.mc_samples,
            "threshold": cfg.hda.threshold,
            **(
                {"groups": {cfg.recon.version: {"signature": cfg.recon.signature()}}}
                if cfg.recon is not None
                else {}
            ),
        },
        "truth_definition": suite_ref.meta.get("truth_definition"),
        "lander": suite_ref.meta.get("lander"),
        "track": track,
        **({"lidar": _lidar_meta(lidar)} if track == "lidar" else {}),
        "seeds": {
            "suite": suite_ref.meta.get("seed"),
            "metrics_mc": cfg.hda.mc_seed,
            "method": lm.params.get("seed"),
        },
        "harness": {"timeout_s": float(timeout_s) or None},
        "packages": _versions(),
        "git": _git_hash(),
        "hdabench_version": __version__,
    }
    if model is not None:  # refused before anything is written
        if not hasattr(lm.method, "fit"):
            raise InputError(f"--model: method {lm.name} is not fitted (it has no fit()), so it has no model")
        other_run_model(Path(model), lm, str(suite_ref.meta["sha256"]))
    with FolderLock(folder, "run"):
        done_rows = _check_resume(folder, run_meta)
        earlier_model = recorded_model(folder)
        if retry_failed:
            retried = [r["scene"] for r in done_rows if r["status"] != "ok"]
            done_rows = [r for r in done_rows if r["status"] == "ok"]
            if retried:
                log(f"retrying {len(retried)} failed scene(s) of run {run!r}")
        folder.mkdir(parents=True, exist_ok=True)
        started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        write_text_atomic(
            folder / "run.json",
            json.dumps({**run_meta, "date": started, "partial": True, "complete": False}, indent=1),
        )
        rows = {r["scene"]: r for r in done_rows}
        todo = [sid for sid in ids if sid not in rows]
        if progress:
            progress(len(ids) - len(todo), len(ids))
        n_workers = resolve_workers(workers, len(todo), log)

        blob = None
        if hasattr(lm.method, "fit") and todo:
            blob, model_meta = fitted_model(
                lm, suite_ref, folder, run_meta, model, log, bool(done_rows), earlier_model
            )
            run_meta["model"] = model_meta
            write_text_atomic(
                folder / "run.json",
                json.dumps({**run_meta, "date": started, "partial": True, "complete": False}, indent=1),
            )

        def record(row: dict[str, Any]) -> None:
            rows[row["scene"]] = row
            _write_table(folder, [rows[s] for s in ids if s in rows])
            if progress:
                progress(len(rows), len(ids))

        executor = _run_scenes(
            todo, suite_ref, lm, blob, n_workers, cfg, record, log, track,
            lidar if track == "lidar" else None, timeout_s or None, folder / "maps", scheduler,
        )  # fmt: skip
        run_meta["executor"] = executor

        table = pd.DataFrame([rows[s] for s in ids])
        summary = _summary(table, run_meta, len(ids))
        summary["partial"] = partial
        write_text_atomic(folder / "summary.json", json.dumps(summary, indent=1))
        finished = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        write_text_atomic(
            folder / "run.json",
            json.dumps(
                {**run_meta, "date": started, "finished": finished, "partial": partial, "complete": True},
                indent=1,
            ),
        )
        return RunResult(folder, summary, table)


def _check_resume(folder: Path, run_meta: dict[str, Any]) -> list[dict[str, Any]]:
    """Rows already computed by the same run; refuse a folder of another suite or method."""
    run_json = folder / "run.json"
    if not run_json.exists():
        return []
    try:
        old = json.loads(run_json.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{run_json}: not valid JSON ({err}); use another --run") from None
    checks = {
        "suite sha256": (old.get("suite", {}).get("sha256"), run_meta["suite"]["sha256"]),
        "split": (old.get("suite", {}).get("split"), run_meta["suite"]["split"]),
        "method version": (old.get("method", {}).get("version"), run_meta["method"]["version"]),
        "method params": (old.get("method", {}).get("params"), run_meta["method"]["params"]),
        "method source (sha256 of its file)": (
            old.get("method", {}).get("source_sha256"),
            run_meta["method"]["source_sha256"],
        ),
        "metrics signature": (old.get("metrics", {}).get("signature"), run_meta["metrics"]["signature"]),
        "metric groups": (old.get("metrics", {}).get("groups"), run_meta["metrics"].get("groups")),
        "lidar profile": (old.get("lidar"), run_meta.get("lidar")),
    }
    for what, (was, now) in checks.items():
        if was != now:
            raise InputError(
                f"{folder} holds a run with another {what} ({was!r} != {now!r}); "
                "results never mix: choose another --run or --out"
            )
    table = folder / "scenes.csv"
    if not table.exists():
        return []
    df = pd.read_csv(
        table,
        dtype={"reason": str, "scene": str, "split": str, "status": str},
        keep_default_na=False,
        na_values={c: [""] for c in hda_v1.METRIC_NAMES + recon_v1.METRIC_NAMES},
    )
    return df.to_dict("records")


def _write_table(folder: Path, rows: list[dict[str, Any]]) -> None:
    with atomic_path(folder / "scenes.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.17g")  # exact on reading back


def _summary(table: pd.DataFrame, run_meta: dict[str, Any], n: int) -> dict[str, Any]:
    records = table.to_dict("records")
    metrics = hda_v1.aggregate(records)
    groups = run_meta["metrics"].get("groups", {})
    if recon_v1.VERSION in groups:
        metrics.update(recon_v1.aggregate(records))
    higher = {m.name: m.higher_is_better for m in hda_v1.METRICS}
    if recon_v1.VERSION in groups:
        higher.update({m.name: m.higher_is_better for m in recon_v1.METRICS})
    return {
        "method": run_meta["method"]["name"],
        "method_version": run_meta["method"]["version"],
        "suite": run_meta["suite"]["name"],
        "suite_sha256": run_meta["suite"]["sha256"],
        "split": run_meta["suite"]["split"],
        "metrics_version": run_meta["metrics"]["version"],
        "metrics_signature": run_meta["metrics"]["signature"],
        "n_scenes": n,
        "n_failed": int((table["status"] != "ok").sum()),
        **metrics,
        "time_per_scene_s": float(table["time_s"].mean()),
        "time_per_mpx_s": float(table["time_s"].sum() / table["mpx"].sum()),
        "metric_groups": [run_meta["metrics"]["version"], *groups],
        "higher_is_better": higher,
    }


@dataclass(frozen=True)
class Scoring:
    """The metric groups a run scores: ``hda-v1`` always, ``recon-v1`` on the tracks where a
    method can reconstruct terrain (``RECON_TRACKS``)."""

    hda: hda_v1.MetricsConfig
    recon: recon_v1.ReconConfig | None = None

    def worst(self) -> dict[str, float]:
        """Every metric of every group at its worst value (a failed scene)."""
        return {**hda_v1.worst_case(), **(recon_v1.worst_case() if self.recon else {})}


def _score(
    scene_id: str,
    suite_ref: SuiteRef,
    status: str,
    payload: Any,
    t: float,
    cfg: Scoring,
    maps_dir: Path | None = None,
) -> dict[str, Any]:
    scene = read_scene(suite_ref.scene_dir(scene_id))
    split = suite_ref.split_of(scene_id)
    if status == "ok":
        try:
            det = validate_detection(payload, scene.shape)
        except MethodOutputError as err:
            return _row(scene_id, split, "failed", f"invalid output: {err}", t, scene.shape, cfg.worst())
        m = hda_v1.score_scene(det, scene.truth, get_lander(scene.lander), scene.gsd_m, cfg.hda)
        if cfg.recon is not None:
            m.update(recon_v1.score_dem(det.dem, scene.truth, cfg.recon))
        if maps_dir is not None:
            save_map(maps_dir / f"{scene_id}.npz", det)
        return _row(scene_id, split, "ok", "", t, scene.shape, m)
    return _row(scene_id, split, "failed", str(payload), t, scene.shape, cfg.worst())


MAP_PX = 256  # the longer side of a saved safety-map thumbnail


def save_map(path: Path, det: Any) -> None:
    """A scene's answer, small: its safety map area-averaged to at most ``MAP_PX`` px (uint8,
    255 = safe), the scene shape and the sites (row, col, score on the scene grid), for the
    leaderboard's gallery (``maps/<scene>.npz`` in the run folder)."""
    import cv2
    import numpy as np

    h, w = det.safety.shape
    f = min(1.0, MAP_PX / max(h, w))
    small = cv2.resize(det.safety, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA)
    sites = np.array([(s.row, s.col, s.score) for s in det.sites], np.float64).reshape(-1, 3)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "wb") as f_out:
        np.savez_compressed(
            f_out, safety=np.round(small * 255).astype(np.uint8), shape=np.array([h, w]), sites=sites
        )


def run_folder_name(run: str, track: str, lidar: str | None = DEFAULT_LIDAR) -> str:
    """A run's folder under its method's: the run name, then ``-TRACK`` off the 2d track,
    then ``-PROFILE`` for a lidar profile other than the default (so runs of one method with
    two lidars never meet in one folder)."""
    if track == "2d":
        return run
    if track == "lidar" and lidar not in (None, DEFAULT_LIDAR):
        return f"{run}-{track}-{lidar}"
    return f"{run}-{track}"


def _lidar_meta(name: str) -> dict[str, Any]:
    from hdabench.lidar import get_lidar

    prof = get_lidar(name)
    return {"version": prof.version, **prof.to_dict()}


def _lidar_input(suite_ref: SuiteRef, scene_id: str, lidar: str) -> Any:
    """The scene input with the lidar DEM: simulated here, in the main process, from the truth
    DEM (which the method never receives), seeded by the scene id and profile."""
    import dataclasses

    import numpy as np

    from hdabench.lidar import get_lidar, scene_seed, simulate_dem

    scene = read_scene(suite_ref.folder / "scenes" / scene_id)
    prof = get_lidar(lidar)
    rng = np.random.default_rng(scene_seed(scene_id, prof))
    dem = simulate_dem(scene.truth.dem_m, scene.gsd_m, prof, scene.sun.azimuth_deg, rng)
    return dataclasses.replace(scene.input, lidar_dem_m=dem)


def _load_input(
    suite_ref: SuiteRef, scene_id: str, needs_truth: bool, track: str = "2d", lidar: str | None = None
) -> Any:
    """What the method is handed: the whole scene (the oracle), or its input for the track
    (descent frames only on the ``sequence`` track, the lidar DEM only on ``lidar``)."""
    d = suite_ref.scene_dir(scene_id)
    if needs_truth:
        return read_scene(d)
    if track == "lidar" and lidar is not None:
        return _lidar_input(suite_ref, scene_id, lidar)
    return read_scene_input(d, with_frames=track == "sequence")


def _run_scenes(
    todo,
    suite_ref,
    lm: LoadedMethod,
    blob,
    workers,
    cfg,
    record,
    log,
    track="2d",
    lidar=None,
    timeout_s=None,
    maps_dir=None,
    scheduler=None,
) -> dict[str, Any]:  # type: ignore[no-untyped-def]
    """Run ``todo`` scenes on ``workers`` processes (:class:`~hdabench.workpool.WorkerPool`):
    a crash, a time-out or an answer that cannot be sent back fails only its scene."""

    def jobs() -> Any:
        for sid in todo:
            yield sid, _load_input(suite_ref, sid, lm.needs_truth, track, lidar)

    def done(sid: str, status: str, payload: Any, t: float) -> None:
        if status in ("crashed", "timeout"):
            log(f"scene {sid}: {payload}")
        record(_score(sid, suite_ref, "ok" if status == "ok" else "error", payload, t, cfg, maps_dir))

    if scheduler:
        from hdabench.cluster import run_on_cluster

        return run_on_cluster(scheduler, jobs(), lm, blob, done, timeout_s, log)
    threads = max(1, cpu_count() // workers)
    initargs = (lm.spec, lm.user_params, blob, threads)
    pool = WorkerPool(workers, _mp_context(lidar is not None), _worker_init, initargs, _worker_run, timeout_s)
    pool.run(jobs(), done)
    return {"kind": "local", "workers": workers}


def _mp_context(lidar: bool = False):  # type: ignore[no-untyped-def]
    """Worker start method: ``fork`` where available (starts in ~20 ms instead of ~2 s for
    ``spawn``, which would dominate the harness overhead), else ``spawn``; the
    environment variable ``HDABENCH_MP_START`` overrides it. Where this process has
    already used open3d (e.g. built a descent suite before evaluating, in one Python
    session), ``spawn``: a forked child of a process whose open3d thread pools ran crashes
    in open3d (seen as a dead worker on every scene). The same where numba's parallel
    kernels have run here on its OpenMP layer (GNU OpenMP aborts a forked child), or
    scikit-learn is loaded (a method fitted here, whose OpenMP runtime is GNU's), and on
    the lidar track, whose inputs are simulated in this process while workers start."""
    import multiprocessing as mp
    import sys

    forkable = "fork" in mp.get_all_start_methods() and not lidar
    # open3d's thread pools, and the GNU OpenMP runtime scikit-learn ships (used by a fit here)
    forkable = forkable and "open3d" not in sys.modules and "sklearn" not in sys.modules
    if forkable and "numba" in sys.modules:
        from numba.np.ufunc import parallel

        forkable = not getattr(parallel, "_is_initialized", False)
    method = os.environ.get("HDABENCH_MP_START") or ("fork" if forkable else "spawn")
    return get_context(method)


def format_summary(summary: dict[str, Any]) -> str:
    """A plain-text table of a summary."""
    lines = [
        f"{summary['method']} on {summary['suite']} [{summary['split']}], {summary['n_scenes']} scenes "
        f"({summary['n_failed']} failed), metrics {summary['metrics_version']}"
        + (" (partial)" if summary.get("partial") else ""),
        f"{'metric':<18} {'value':>9}  better",
    ]
    metric_defs = list(hda_v1.METRICS)
    if recon_v1.VERSION in summary.get("metric_groups", ()):
        metric_defs += recon_v1.METRICS
    for m in metric_defs:
        v = summary[m.name]
        lines.append(f"{m.name:<18} {v:>9.4f}  {'higher' if m.higher_is_better else 'lower'}")
    lines.append(f"{'time_per_scene_s':<18} {summary['time_per_scene_s']:>9.4f}  lower")
    lines.append(f"{'time_per_mpx_s':<18} {summary['time_per_mpx_s']:>9.4f}  lower")
    return "\n".join(lines)
