"""Scoring predictions made elsewhere (``hdabench score``), exactly as ``eval`` scores a method.

A predictions folder (:mod:`hdabench.io.predictions`, format ``hdabench-predictions-1``) is
checked whole before anything is written: its ``method.json`` must name this suite (name and
sha256), split and track; it must hold every scene of that split and no other; every file
must read and pass the harness' own output checks. Each error is one line naming the scene
and the file; with any error nothing is written. Then each scene is scored by the same
function ``eval`` uses (:func:`hdabench.harness.scoring.score_outcome`), into the same
``scenes.csv``, ``summary.json`` and ``run.json`` (its ``predictions`` part says "external
predictions", their sha256 and where the times come from: the runtime the method's authors
report per scene, or none, never a time the harness measured).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd

from hdabench import __version__
from hdabench.datasets.suite_ref import SuiteRef, open_suite
from hdabench.exec.procs import FolderLock
from hdabench.exec.worker import SceneOutcome
from hdabench.harness.evaluate import RunResult, _check_resume
from hdabench.harness.record import (
    MethodRecord,
    RunRecord,
    SuiteRecord,
    git_hash,
    machine_info,
    now_utc,
    package_versions,
)
from hdabench.harness.scoring import Scoring, extra_groups, row, score_outcome, summary, write_table
from hdabench.harness.tracks import Track, get_track, lidar_record
from hdabench.io.predictions import (
    FORMAT,
    MethodInfo,
    PredictionError,
    ScenePrediction,
    predictions_sha256,
    read_method,
    read_prediction,
    scene_folders,
)
from hdabench.io.scene_io import read_scene, scene_shape
from hdabench.util.atomic import write_text_atomic
from hdabench.util.constants import DEFAULT_LIDAR
from hdabench.util.errors import InputError

PROVENANCE = "external predictions"
MAX_LISTED = 20  # errors printed before the count


def _check_target(info: MethodInfo, ref: SuiteRef, split: str | None, where: Path) -> str:
    """The split the predictions are for, after checking they are for this suite and split."""
    if info.suite_sha256 != ref.meta["sha256"]:
        raise PredictionError(
            f"{where / 'method.json'}: predictions for suite {info.suite} (sha256 {info.suite_sha256[:12]}), "
            f"not for {ref.name} (sha256 {ref.meta['sha256'][:12]}); export this suite again and rerun "
            "the method"
        )
    if split is not None and split != info.split:
        raise PredictionError(f"{where / 'method.json'}: predictions for split {info.split!r}, not {split!r}")
    ref.check_split(info.split)
    return info.split


def _check_scenes(folder: Path, ids: list[str], split: str) -> list[str]:
    held = scene_folders(folder)
    errors = [f"scene {s}: {folder / s}: missing (split {split} has it)" for s in ids if s not in held]
    errors += [
        f"{folder / s}: scene {s} is not in split {split}; remove it" for s in held if s not in set(ids)
    ]
    return errors


def _read_all(
    folder: Path, ref: SuiteRef, track: Track, ids: list[str],
    progress: Callable[[int, int], None] | None,
) -> tuple[dict[str, ScenePrediction], list[str]]:  # fmt: skip
    preds: dict[str, ScenePrediction] = {}
    errors: list[str] = []
    for k, sid in enumerate(ids):
        if (folder / sid).is_dir():
            try:
                p = read_prediction(folder, sid, scene_shape(ref.scene_dir(sid)))
            except PredictionError as err:
                errors.append(str(err))
                continue
            preds[sid] = p
            if not track.frames and p.detection is not None and p.detection.dem is not None:
                errors.append(f"scene {sid}: {folder / sid}: a dem is scored on the sequence track only")
        if progress:
            progress(k + 1, len(ids))
    return preds, errors


def _record(info: MethodInfo, ref: SuiteRef, split: str, run: str, track: Track, scoring: Scoring,
            sha: str, folder: Path, timing: str) -> RunRecord:  # fmt: skip
    """What ``run.json`` says of a run scored from predictions (``timing``: where its times come from)."""
    metrics = scoring.record()
    lidar = info.lidar or DEFAULT_LIDAR
    return RunRecord(
        run=run,
        method=MethodRecord(
            info.name, f"predictions:{folder}", info.version, info.parameters, sha, PROVENANCE
        ),
        suite=SuiteRecord.of(ref, split),
        metrics=metrics,
        truth_definition=ref.meta.get("truth_definition"),
        truth_view=track.truth_view,
        lander=ref.meta.get("lander"),
        track=track.name,
        lidar=lidar_record(lidar) if track.lidar else None,
        seeds={"suite": ref.meta.get("seed"), "metrics_mc": metrics["mc_seed"], "method": None},
        harness={"timeout_s": None},
        packages=package_versions(),
        machine=machine_info(),
        git=git_hash(),
        hdabench_version=__version__,
        predictions={
            "provenance": PROVENANCE,
            "format": FORMAT,
            "sha256": sha,
            "folder": str(folder),
            "code": info.code,
            "hardware": info.hardware,
            "hdabench_method": info.hdabench_method,
            "timing": timing,
        },
    )


def score_predictions(
    suite: str, predictions: str | Path, out: str | Path = "results", run: str = "predictions",
    split: str | None = None, log: Callable[[str], None] = print,
    progress: Callable[[int, int], None] | None = None, metrics: tuple[str, ...] = (),
) -> RunResult:  # fmt: skip
    """Score the predictions folder ``predictions`` on ``suite`` (module docstring) into
    ``out/<suite>/<name>/<run>[-track][-GROUP...]``; ``split`` (optional) must be the one they
    are for; ``metrics``: groups to score besides the track's own, as ``eval --metrics``."""
    folder = Path(predictions)
    if not folder.is_dir():
        raise InputError(f"{folder}: no such predictions folder")
    info = read_method(folder)
    track = get_track(info.track)
    if track.flight:
        raise InputError(f"{folder}: the {track.name} track is flown by hdabench eval, not scored from files")
    extra = extra_groups(track.groups, metrics)  # an unknown group is refused before anything is read
    ref = open_suite(suite)
    split = _check_target(info, ref, split, folder)
    ids = ref.scene_ids(split)
    errors = _check_scenes(folder, ids, split)
    preds, bad = _read_all(folder, ref, track, ids, progress)
    errors += bad
    if len(errors) == 1:
        raise PredictionError(f"{errors[0]} (nothing scored)")
    if errors:
        for e in errors[:MAX_LISTED]:
            log(e)
        more = f", {len(errors) - MAX_LISTED} not listed" if len(errors) > MAX_LISTED else ""
        raise PredictionError(
            f"{len(errors)} problems in {folder}, listed above{more}; nothing scored. The first: {errors[0]}"
        )
    scoring = Scoring.of((*track.groups, *extra))
    sha = predictions_sha256(folder, ids)
    reported = sum(math.isfinite(p.runtime_s) for p in preds.values())
    timing = (
        f"reported by the method's authors (runtime.txt) for {reported} of {len(ids)} scenes; "
        "not measured by hdabench"
        if reported
        else "none reported"
    )
    rec = _record(info, ref, split, run, track, scoring, sha, folder.resolve(), timing)
    lidar = info.lidar or DEFAULT_LIDAR
    out_folder = (
        Path(out) / ref.name / info.name / (track.folder(run, lidar) + "".join(f"-{g}" for g in extra))
    )
    with FolderLock(out_folder, "run"):
        _check_resume(out_folder, rec)
        out_folder.mkdir(parents=True, exist_ok=True)
        started = rec.started()
        started.write(out_folder)
        rows = [_score_one(ref, track, sid, preds[sid], scoring, out_folder) for sid in ids]
        write_table(out_folder, rows)
        table = pd.DataFrame(rows)
        summ = summary(table, started, len(ids))
        summ["partial"] = False
        write_text_atomic(out_folder / "summary.json", json.dumps(summ, indent=1))
        replace(started, finished=now_utc(), partial=False, complete=True).write(out_folder)
    return RunResult(out_folder, summ, table)


def _score_one(ref: SuiteRef, track: Track, sid: str, p: ScenePrediction, scoring: Scoring,
               folder: Path) -> dict[str, Any]:  # fmt: skip
    """One scene's row, by the function ``eval`` scores with."""
    scene = track.scored_scene(read_scene(ref.scene_dir(sid), with_frames=False))
    t = p.runtime_s if math.isfinite(p.runtime_s) else float("nan")
    if p.detection is None:
        worst = scoring.worst(scene)
        return row(sid, ref.split_of(sid), "failed", p.failed or "failed", t, scene.shape, worst)
    return score_outcome(
        scene, ref.split_of(sid), SceneOutcome("ok", p.detection, t), scoring, folder / "maps"
    )
