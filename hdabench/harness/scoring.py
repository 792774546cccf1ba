"""Scoring a run: the registry of metric groups, one scene's row, the suite summary.

A metric group (``hda-v1``, ``recon-v1``) is registered in :data:`GROUPS` with its metric
definitions, its versioned settings, how it scores one validated detection against one
scene, its worst case (what a failed scene gets) and its suite aggregate. A track names the
groups it is scored with (:mod:`.tracks`); nothing else in the harness branches on a group.
A new group is a new module under ``metrics/`` and one entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd

from hdabench.exec.worker import SceneOutcome
from hdabench.methods.contract import Detection, MethodOutputError, validate_detection
from hdabench.metrics import hda_v1, hda_v2, landing_v1, recon_v1
from hdabench.metrics.hda_v1 import MetricDef
from hdabench.model.flight import FlightLog
from hdabench.model.landers import get_lander
from hdabench.model.scene import Scene
from hdabench.util.atomic import atomic_path
from hdabench.util.errors import InputError, did_you_mean

MAP_PX = 256  # the longer side of a saved safety-map thumbnail


@dataclass(frozen=True)
class MetricGroup:
    """A versioned group of metrics (module docstring)."""

    version: str
    metrics: tuple[MetricDef, ...]
    config: Any  # the group's settings, with .signature(); recorded in run.json
    score: Callable[[Detection, Scene, Any], dict[str, float]]
    worst: Callable[[], dict[str, float]]
    aggregate: Callable[[list[dict[str, Any]]], dict[str, float]]
    worst_on: Callable[[Scene, Any], dict[str, float]] | None = None  # a failed scene, when it is at hand
    counts: tuple[str, ...] = ()  # per-scene columns behind pooled figures (not figures themselves)
    flight: Callable[[FlightLog, Scene, Any], dict[str, float]] | None = None  # scores a flown descent

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.metrics)


def _hda(det: Detection, scene: Scene, cfg: Any) -> dict[str, float]:
    return hda_v1.score_scene(det, scene.truth, get_lander(scene.lander), scene.gsd_m, cfg)


def _recon(det: Detection, scene: Scene, cfg: Any) -> dict[str, float]:
    return recon_v1.score_dem(det.dem, scene.truth, cfg)


def _hda2(det: Detection, scene: Scene, cfg: Any) -> dict[str, float]:
    lander = get_lander(scene.lander)
    t = scene.truth
    return hda_v2.score_scene(det, t, scene.rocks, scene.craters, lander, scene.gsd_m, scene.id, cfg)


def _no_detection(det: Detection, scene: Scene, cfg: Any) -> dict[str, float]:
    raise InputError(
        f"scene {scene.id}: {cfg.version} scores a flown descent (the landing track), not one answer"
    )


def _landing(flight: FlightLog, scene: Scene, cfg: Any) -> dict[str, float]:
    return landing_v1.score_flight(flight, scene.truth, get_lander(scene.lander), scene.gsd_m, cfg)


def _hda2_worst(scene: Scene, cfg: Any) -> dict[str, float]:
    lander = get_lander(scene.lander)
    return hda_v2.worst_on_scene(scene.truth, scene.rocks, scene.craters, lander, scene.gsd_m, scene.id, cfg)


GROUPS: dict[str, MetricGroup] = {
    g.version: g
    for g in (
        MetricGroup(hda_v1.VERSION, hda_v1.METRICS, hda_v1.MetricsConfig(), _hda, hda_v1.worst_case,
                    hda_v1.aggregate),
        MetricGroup(recon_v1.VERSION, recon_v1.METRICS, recon_v1.ReconConfig(), _recon, recon_v1.worst_case,
                    recon_v1.aggregate),
        MetricGroup(hda_v2.VERSION, hda_v2.METRICS, hda_v2.HdaV2Config(), _hda2, hda_v2.worst_case,
                    hda_v2.aggregate, _hda2_worst, hda_v2.COUNTS),
        MetricGroup(landing_v1.VERSION, landing_v1.METRICS, landing_v1.LandingConfig(), _no_detection,
                    landing_v1.worst_case, landing_v1.aggregate, flight=_landing),
    )
}  # fmt: skip
PRIMARY = hda_v1.VERSION  # every run is scored with it; its signature is the run's


def extra_groups(track_groups: tuple[str, ...], asked: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The metric groups ``asked`` for besides a track's own, checked: known, not the track's,
    each once, in the registry's order."""
    for g in asked:
        if g not in GROUPS:
            known = ", ".join(GROUPS)
            raise InputError(f"unknown metric group {g!r}{did_you_mean(g, list(GROUPS))}; known: {known}")
        if GROUPS[g].flight is not None and g not in track_groups:
            raise InputError(f"metric group {g} scores flown descents: use --track landing")
    return tuple(g for g in GROUPS if g in asked and g not in track_groups)


def metric_names(groups: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """The metric names of ``groups`` (unknown names left out), in group order."""
    return tuple(n for g in groups if g in GROUPS for n in GROUPS[g].names)


@dataclass(frozen=True)
class Scoring:
    """The metric groups one run scores: the primary group first, then the track's others."""

    groups: tuple[MetricGroup, ...]

    @classmethod
    def of(cls, names: tuple[str, ...], configs: dict[str, Any] | None = None) -> Scoring:
        """The groups ``names``, each with its registered settings or the one ``configs`` gives."""
        cfgs = configs or {}
        return cls(tuple(replace(GROUPS[n], config=cfgs[n]) if n in cfgs else GROUPS[n] for n in names))

    def record(self) -> dict[str, Any]:
        """``run.json``'s ``metrics``: the primary group's settings and signature, and the
        signature of each other group under ``groups``."""
        hda = self.groups[0].config
        out: dict[str, Any] = {
            "version": hda.version, "signature": hda.signature(), "mc_seed": hda.mc_seed,
            "mc_samples": hda.mc_samples, "threshold": hda.threshold,
        }  # fmt: skip
        others = {
            g.version: {
                "signature": g.config.signature(), **({"settings": asdict(g.config)} if g.flight else {})
            }
            for g in self.groups[1:]
        }
        if others:
            out["groups"] = others
        return out

    def worst(self, scene: Scene | None = None) -> dict[str, float]:
        """Every metric of every group at its worst value (a failed scene; groups that pool
        over centres count the scene's centres when it is given)."""
        out: dict[str, float] = {}
        for g in self.groups:
            out.update(g.worst_on(scene, g.config) if g.worst_on and scene is not None else g.worst())
        return out

    def score(self, det: Detection, scene: Scene, flight: FlightLog | None = None) -> dict[str, float]:
        """Every group's metrics of one answer (and of its flight, for the groups that score one)."""
        out: dict[str, float] = {}
        for g in self.groups:
            if g.flight is not None and flight is not None:
                out.update(g.flight(flight, scene, g.config))
            else:
                out.update(g.score(det, scene, g.config))
        return out


def row(scene_id: str, split: str, status: str, reason: str, t: float, shape: tuple[int, int],
        metrics: dict[str, float]) -> dict[str, Any]:  # fmt: skip
    """One row of ``scenes.csv``: the scene, its outcome, time (s, and s per megapixel), metrics."""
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


def score_outcome(
    scene: Scene, split: str, outcome: SceneOutcome, cfg: Scoring, maps_dir: Path | None
) -> dict[str, Any]:
    """The row of one scene's outcome: an answer validated and scored (its thumbnail saved to
    ``maps_dir``), or a failure at the worst case with its reason."""
    t = outcome.seconds
    if not outcome.ok:
        return row(scene.id, split, "failed", str(outcome.payload), t, scene.shape, cfg.worst(scene))
    flight = outcome.payload if isinstance(outcome.payload, FlightLog) else None
    try:
        det = validate_detection(flight.last_detection if flight else outcome.payload, scene.shape)
    except MethodOutputError as err:
        return row(scene.id, split, "failed", f"invalid output: {err}", t, scene.shape, cfg.worst(scene))
    m = cfg.score(det, scene, flight)
    if maps_dir is not None:
        save_map(maps_dir / f"{scene.id}.npz", det)
        if flight is not None:
            save_flight(maps_dir.parent / "flights" / f"{scene.id}.json", flight)
    return row(scene.id, split, "ok", "", t, scene.shape, m)


def save_flight(path: Path, flight: FlightLog) -> None:
    """A flown descent as JSON (``flights/<scene>.json`` in the run folder): its setup, the
    final target and every decision (:class:`~hdabench.model.flight.DecisionRecord`)."""
    import json

    doc = {
        "format": "hdabench-flight-1", "setup": flight.setup, "aim": list(flight.aim),
        "final_target": list(flight.final_target), "decisions": [d.to_dict() for d in flight.decisions],
    }  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(doc, indent=1, allow_nan=True))


def save_map(path: Path, det: Detection) -> None:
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


def read_table(folder: Path) -> list[dict[str, Any]]:
    """The rows of ``folder/scenes.csv`` (none when there is no table yet)."""
    table = folder / "scenes.csv"
    if not table.exists():
        return []
    df = pd.read_csv(
        table,
        dtype={"reason": str, "scene": str, "split": str, "status": str},
        keep_default_na=False,
        na_values={c: [""] for g in GROUPS.values() for c in (*g.names, *g.counts)},
    )
    return list(df.to_dict("records"))


def write_table(folder: Path, rows: list[dict[str, Any]]) -> None:
    """``folder/scenes.csv``, atomically, every float exact on reading back."""
    with atomic_path(folder / "scenes.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.17g")


def summary(table: pd.DataFrame, rec: Any, n: int) -> dict[str, Any]:
    """``summary.json`` of a run (``rec``: its :class:`~.record.RunRecord`) over ``n`` scenes."""
    records = table.to_dict("records")
    names = [rec.metrics["version"], *(rec.metrics.get("groups") or {})]
    groups = [GROUPS[g] for g in names if g in GROUPS]
    metrics: dict[str, float] = {}
    higher: dict[str, bool | None] = {}  # None: reported, not ranked (a signed offset)
    for g in groups:
        metrics.update(g.aggregate(records))
        higher.update({m.name: m.higher_is_better if m.ranked else None for m in g.metrics})
    return {
        "method": rec.method.name,
        "method_version": rec.method.version,
        "suite": rec.suite.name,
        "suite_sha256": rec.suite.sha256,
        "split": rec.suite.split,
        "metrics_version": rec.metrics["version"],
        "metrics_signature": rec.metrics["signature"],
        "n_scenes": n,
        "n_failed": int((table["status"] != "ok").sum()),
        **metrics,
        "time_per_scene_s": float(table["time_s"].mean()),
        "time_per_mpx_s": float(table["time_s"].sum() / table["mpx"].sum()),
        "metric_groups": names,
        "higher_is_better": higher,
    }


def format_summary(summary: dict[str, Any]) -> str:
    """A plain-text table of a summary."""
    lines = [
        f"{summary['method']} on {summary['suite']} [{summary['split']}], {summary['n_scenes']} scenes "
        f"({summary['n_failed']} failed), metrics {summary['metrics_version']}"
        + (" (partial)" if summary.get("partial") else ""),
        f"{'metric':<18} {'value':>9}  better",
    ]
    groups = summary.get("metric_groups") or [summary["metrics_version"]]
    for g in groups:
        for m in GROUPS[g].metrics if g in GROUPS else ():
            v = summary[m.name]
            better = ("higher" if m.higher_is_better else "lower") if m.ranked else "not ranked"
            lines.append(f"{m.name:<18} {v:>9.4f}  {better}")
    lines.append(f"{'time_per_scene_s':<18} {summary['time_per_scene_s']:>9.4f}  lower")
    lines.append(f"{'time_per_mpx_s':<18} {summary['time_per_mpx_s']:>9.4f}  lower")
    return "\n".join(lines)
