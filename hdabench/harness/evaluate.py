"""The evaluation harness behind ``hdabench eval``.

For every scene of the chosen split the harness reads the scene once, hands the method its
input for the track (:mod:`.tracks`; the whole :class:`Scene` only for a ``needs_truth``
method: the oracle), runs the method in a worker process (:mod:`hdabench.exec`), times the
call, validates the :class:`Detection` and scores it with the track's metric groups
(:mod:`.scoring`). Reading and scoring happen in the main process while the workers run the
method, so the harness adds little to the method's own time. An exception, an invalid
output or a crashed worker process marks that scene failed (with the reason) and scores it
as the worst case; the run goes on.

Results go to ``<out>/<suite>/<method>/<run>/``: ``run.json`` (:class:`.record.RunRecord`:
what ran, on what, with which settings and versions), ``scenes.csv`` (one row per scene)
and ``summary.json`` (suite means). Re-running the same run resumes: finished scenes are
never recomputed. A result folder never mixes suites or method versions.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from hdabench import __version__
from hdabench.datasets.suite_ref import SPLITS, SuiteRef, open_suite
from hdabench.exec.procs import FolderLock, cpu_count, resolve_workers
from hdabench.exec.start import start_context
from hdabench.exec.worker import SceneOutcome, worker_init, worker_run
from hdabench.exec.workpool import WorkerPool
from hdabench.harness.fitting import fit_plan, fitted_model
from hdabench.harness.landing.plan import check_flight
from hdabench.harness.record import (
    MethodRecord,
    RunRecord,
    SuiteRecord,
    git_hash,
    machine_info,
    now_utc,
    package_versions,
)
from hdabench.harness.scoring import (
    Scoring,
    extra_groups,
    format_summary,
    read_table,
    score_outcome,
    summary,
    write_table,
)
from hdabench.harness.tracks import DEFAULT_LIDAR, TRACKS, Track, get_track, lidar_record, run_folder_name
from hdabench.io.predictions import MethodInfo, PredictionSaver, hardware
from hdabench.io.scene_io import read_scene
from hdabench.lidar.profile import get_lidar
from hdabench.methods.registry import LoadedMethod, load_method
from hdabench.metrics import landing_v1
from hdabench.metrics.landing_v1 import LandingConfig
from hdabench.model.scene import Scene
from hdabench.util.atomic import write_text_atomic
from hdabench.util.constants import DEFAULT_TIMEOUT_S
from hdabench.util.errors import InputError

__all__ = [
    "DEFAULT_LIDAR", "DEFAULT_TIMEOUT_S", "SPLITS", "TRACKS", "RunResult", "evaluate", "format_summary",
    "open_suite", "run_folder_name",
]  # fmt: skip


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


@dataclass(frozen=True)
class RunPlan:
    """One evaluation, checked and resolved before anything is written."""

    lm: LoadedMethod
    suite: SuiteRef
    track: Track
    ids: list[str]
    partial: bool
    scoring: Scoring
    record: RunRecord
    folder: Path
    lidar: str | None
    timeout_s: float | None
    fit_ref: SuiteRef | None = None  # the suite a fitted method is fitted on (None: --model gives it)
    landing: LandingConfig | None = None  # the landing track's settings (None off it)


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
    fit_suite: str | None = None,
    save_predictions: str | Path | None = None,
    metrics: tuple[str, ...] = (),
    landing: LandingConfig | None = None,
) -> RunResult:
    """Evaluate a method on a suite split; resume an existing run of the same name
    (``retry_failed``: run its failed scenes again instead of keeping their failures).
    On the ``lidar`` track the method gets ``SceneInput.lidar_dem_m``, the truth DEM seen by
    the lidar profile ``lidar`` (:mod:`hdabench.lidar`), never the truth DEM itself.
    A method with ``fit`` is fitted once per run and saved in the run folder
    (:func:`hdabench.harness.fitting.fitted_model`); ``model`` reuses another run's fitted
    model, and ``fit_suite`` fits it on that suite's train split instead of the scored suite's
    (the transfer protocol of :mod:`hdabench.harness.fitting`). ``workers``: 0 = all CPUs,
    capped at the CPUs and the scenes to run.
    ``timeout_s``: a scene whose method runs longer fails with reason ``timeout`` (0 = no
    limit). Only one process at a time may write a run folder
    (:class:`~hdabench.exec.procs.FolderLock`). ``scheduler``: run the method calls on that
    Dask cluster (:mod:`hdabench.exec.cluster`). ``save_predictions``: also write each scene's
    answer there as ``hdabench-predictions-1`` files (:mod:`hdabench.io.predictions`), which
    ``hdabench score`` scores to the same rows. ``metrics``: metric groups to score besides the
    track's own (``hda-v2``); the run folder's name then ends in ``-GROUP`` for each, so a run
    scored with more groups never meets one scored with fewer. ``landing``: the landing track's
    settings (:class:`~hdabench.metrics.landing_v1.LandingConfig`; its defaults when None)."""
    if save_predictions and get_track(track).flight:
        raise InputError(f"--save-predictions: the {track} track's answers are flights, not prediction files")
    plan = _plan(method_spec, suite, split, workers, out, run, limit, params, track, lidar, timeout_s,
                 model, fit_suite, metrics, landing)  # fmt: skip
    saver = PredictionSaver.start(save_predictions, _method_info(plan)) if save_predictions else None
    with FolderLock(plan.folder, "run"):
        result = _run(plan, workers, log, progress, retry_failed, model, scheduler, saver)
    if saver is not None:
        saver.report(plan.ids, log)
    return result


def _plan(
    method_spec: str, suite: str, split: str, workers: int, out: str | Path, run: str, limit: int | None,
    params: dict[str, Any] | None, track: str, lidar: str, timeout_s: float, model: str | Path | None = None,
    fit_suite: str | None = None, metrics: tuple[str, ...] = (), landing: LandingConfig | None = None,
) -> RunPlan:  # fmt: skip
    """Check every argument, open the suite and load the method: a :class:`RunPlan`."""
    if not split or not isinstance(split, str):
        raise InputError(
            f"--split must name a split (train, val, test, all, or one the suite names), got {split!r}"
        )
    tr = get_track(track)
    resolve_workers(workers, 1)  # refuses a bad count before anything runs
    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s >= 0):
        raise InputError(f"--timeout must be a number of seconds >= 0 (0: none), got {timeout_s!r}")
    if limit is not None and limit < 1:
        raise InputError(f"--limit must be >= 1, got {limit}")
    ref = open_suite(suite)
    tr.check_suite(ref.name, ref.meta)
    ids = ref.scene_ids(ref.check_split(split))
    if not ids:
        raise InputError(f"suite {ref.name} has no scenes in split {split!r}")
    partial = limit is not None and limit < len(ids)
    ids = ids[:limit] if limit is not None else ids
    ref.check_scenes(ids)  # a scene whose metadata was edited is refused by name, up front
    lm = load_method(method_spec, params)
    fitted_on, fit_ref = fit_plan(lm, ref, model, fit_suite)  # refused before anything is written
    extra = extra_groups(tr.groups, metrics)
    flight_cfg = check_flight(tr, lm, ref, landing, ids)
    scoring = Scoring.of((*tr.groups, *extra), {landing_v1.VERSION: flight_cfg} if flight_cfg else None)
    metrics_rec = scoring.record()
    record = RunRecord(
        run=run,
        method=MethodRecord(
            lm.name, lm.spec, lm.version, lm.params, lm.source_sha256, lm.description, lm.depends_on
        ),
        suite=SuiteRecord.of(ref, split),
        metrics=metrics_rec,
        truth_definition=ref.meta.get("truth_definition"),
        truth_view=tr.truth_view,
        fitted_on=fitted_on or None,
        lander=ref.meta.get("lander"),
        track=track,
        lidar=lidar_record(lidar) if tr.lidar else None,
        seeds={
            "suite": ref.meta.get("seed"),
            "metrics_mc": metrics_rec["mc_seed"],
            "method": lm.params.get("seed"),
        },
        harness={"timeout_s": float(timeout_s) or None},
        packages=package_versions(),
        machine=machine_info(),
        git=git_hash(),
        hdabench_version=__version__,
    )
    transfer = bool(fitted_on) and fitted_on["sha256"] != ref.meta["sha256"]
    name = tr.folder(run, lidar, flight_cfg) + "".join(f"-{g}" for g in extra)
    name += f"-fit-{fitted_on['name']}" if transfer else ""
    folder = Path(out) / ref.name / lm.name / name
    return RunPlan(lm, ref, tr, ids, partial, scoring, record, folder, lidar if tr.lidar else None,
                   timeout_s or None, fit_ref, flight_cfg)  # fmt: skip


def _run(
    plan: RunPlan, workers: int, log: Callable[[str], None], progress: Callable[[int, int], None] | None,
    retry_failed: bool, model: str | Path | None, scheduler: str | None, saver: PredictionSaver | None = None,
) -> RunResult:  # fmt: skip
    """Run a planned evaluation in its (locked) folder: resume, fit, run the scenes, summarise."""
    folder, ids = plan.folder, plan.ids
    earlier = _check_resume(folder, plan.record)
    done_rows = read_table(folder) if earlier is not None else []
    if retry_failed:
        retried = [r["scene"] for r in done_rows if r["status"] != "ok"]
        done_rows = [r for r in done_rows if r["status"] == "ok"]
        if retried:
            log(f"retrying {len(retried)} failed scene(s) of run {plan.record.run!r}")
    folder.mkdir(parents=True, exist_ok=True)
    rec = plan.record.started()
    rec.write(folder)
    rows = {r["scene"]: r for r in done_rows}
    todo = [sid for sid in ids if sid not in rows]
    if progress:
        progress(len(ids) - len(todo), len(ids))
    n_workers = resolve_workers(workers, len(todo), log)
    blob = None
    if hasattr(plan.lm.method, "fit") and todo:
        earlier_model = dict(earlier.model or {}) if earlier is not None else {}
        blob, model_meta = fitted_model(
            plan.lm, plan.fit_ref, folder, model, log, bool(done_rows), earlier_model, plan.lidar
        )
        fitted_on = {**(rec.fitted_on or {}), "tiles_sha256": model_meta.get("tiles_sha256")}
        rec = replace(rec, model=model_meta, fitted_on=fitted_on)
        rec.write(folder)
    elif earlier is not None and earlier.model:  # nothing left to run: the model record stays
        rec = replace(rec, model=earlier.model, fitted_on=earlier.fitted_on or rec.fitted_on)
        rec.write(folder)

    def record_row(row: dict[str, Any]) -> None:
        rows[row["scene"]] = row
        write_table(folder, [rows[s] for s in ids if s in rows])
        if progress:
            progress(len(rows), len(ids))

    executor = _run_scenes(plan, todo, blob, n_workers, record_row, log, scheduler, saver)
    rec = replace(rec, executor=executor)
    table = pd.DataFrame([rows[s] for s in ids])
    summ = summary(table, rec, len(ids))
    summ["partial"] = plan.partial
    write_text_atomic(folder / "summary.json", json.dumps(summ, indent=1))
    replace(rec, finished=now_utc(), partial=plan.partial, complete=True).write(folder)
    return RunResult(folder, summ, table)


def _method_info(plan: RunPlan) -> MethodInfo:
    """What ``method.json`` of saved predictions says of the method and the suite."""
    lm, rec = plan.lm, plan.record
    code = f"{lm.spec}" + (f" (source sha256 {lm.source_sha256})" if lm.source_sha256 else "")
    return MethodInfo(lm.name, lm.version, dict(lm.params), code, hardware(), plan.suite.name,
                      rec.suite.sha256, rec.suite.split, plan.track.name, plan.lidar, lm.spec)  # fmt: skip


def _check_resume(folder: Path, rec: RunRecord) -> RunRecord | None:
    """The record of the run already in ``folder`` (None: there is none); refuse a folder of
    another suite, method or metric settings (:meth:`RunRecord.identity`)."""
    try:
        old = RunRecord.read(folder)
    except InputError as err:
        raise InputError(f"{err}; use another --run") from None
    if old is None:
        return None
    diff = rec.first_difference(old)
    if diff is not None:
        what, was, now = diff
        raise InputError(
            f"{folder} holds a run with another {what} ({was!r} != {now!r}); "
            "results never mix: choose another --run or --out"
        )
    return old


def _run_scenes(
    plan: RunPlan,
    todo: list[str],
    blob: bytes | None,
    workers: int,
    record_row: Callable[[dict[str, Any]], None],
    log: Callable[[str], None],
    scheduler: str | None,
    saver: PredictionSaver | None = None,
) -> dict[str, Any]:
    """Run the ``todo`` scenes on ``workers`` processes (:class:`~hdabench.exec.workpool.WorkerPool`)
    or the Dask cluster at ``scheduler``: each scene is read once, its input sent to a
    worker, its truth kept here until its answer is scored; a crash, a time-out or an answer
    that cannot be sent back fails only its scene. Returns what run.json records of the
    executor."""
    profile = get_lidar(plan.lidar) if plan.lidar is not None else None
    held: dict[str, Scene] = {}
    maps_dir = plan.folder / "maps"

    def jobs() -> Iterator[tuple[str, Any]]:
        for sid in todo:
            scene = plan.track.scored_scene(
                read_scene(plan.suite.scene_dir(sid), with_frames=plan.track.frames)
            )
            held[sid] = scene
            yield sid, plan.track.method_input(scene, plan.lm.needs_truth, profile, plan.landing)

    def done(sid: str, outcome: SceneOutcome) -> None:
        if outcome.status in ("crashed", "timeout"):
            log(f"scene {sid}: {outcome.payload}")
        scene = held.pop(sid)
        r = score_outcome(scene, plan.suite.split_of(sid), outcome, plan.scoring, maps_dir)
        if saver is not None:
            saver.save(sid, outcome, r, scene.shape)
        record_row(r)

    if scheduler:
        from hdabench.exec.cluster import run_on_cluster  # dask.distributed: only when asked

        return run_on_cluster(scheduler, jobs(), plan.lm, blob, done, plan.timeout_s, log)
    threads = max(1, cpu_count() // workers)
    initargs = (plan.lm.spec, plan.lm.user_params, blob, threads)
    # the lidar inputs are simulated here while the workers start: spawn them clean
    ctx = start_context("spawn" if profile is not None else "fork")
    pool = WorkerPool(workers, ctx, worker_init, initargs, worker_run, plan.timeout_s)
    pool.run(jobs(), done)
    return {"kind": "local", "workers": workers}
