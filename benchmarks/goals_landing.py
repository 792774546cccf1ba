"""The goals of issue 38 (the ``landing`` track), measured and printed beside each goal.

    HDABENCH_DATA=DATA .venv/bin/python benchmarks/goals_landing.py [--out results] [--split test]
        [--workers 1] [--no-timing]

DATA must hold synth-moon-descent-v2 (``hdabench build synth-moon-descent-v2``). Runs are
resumed when ``--out`` has them. For each flight-processor factor (1x, and the default the
docs argue for, 10x) it flies ``nominal``, ``oracle`` and ``posada``, and a slow oracle (a
declared 0.3 s a decision, posada's declared cost) at 10x, then prints:

* the oracle (no latency) lands no worse than any method on any scene;
* nominal's ``p_safe_landing`` against P(safe) at the aim point computed independently (the
  Gaussian integral of :func:`hdabench.truth.dispersion.p_safe_map`), within 3 Monte-Carlo
  standard errors;
* the slow oracle never above the fast one, and below it on the scenes where a dropped
  decision would have moved the target;
* posada - nominal, paired (:func:`hdabench.leaderboard.paired.compare`), at each factor, and
  the ranking of the three methods at each;
* what one decision costs (the recorded wall times of posada's calls, beside its declared
  cost), and a fresh posada landing run's wall time against a fresh posada sequence run's on
  the same scenes, timed one after the other in this process (goal: at most 3x).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hdabench.baselines.posada.method import Posada
from hdabench.datasets.suite_ref import open_suite
from hdabench.harness.evaluate import evaluate
from hdabench.io.scene_io import read_scene
from hdabench.leaderboard.paired import compare, describe, scene_values
from hdabench.leaderboard.stats import bootstrap_ci
from hdabench.metrics.landing_v1 import LandingConfig
from hdabench.model.landers import get_lander
from hdabench.truth.dispersion import p_safe_map

SUITE = "synth-moon-descent-v2"
FACTORS = (1.0, 10.0)
METHODS = ("nominal", "oracle", "posada")
SLOW_DELAY_S = Posada.decision_cost_s
TIME_GOAL = 3.0


def _fly(method: str, split: str, out: Path, factor: float, workers: int, params: Any = None,
         run: str = "default") -> Path:  # fmt: skip
    cfg = replace(LandingConfig(), flight_factor=factor)
    res = evaluate(method, SUITE, split, workers, out, run=run, track="landing", landing=cfg, params=params,
                   log=lambda m: None)  # fmt: skip
    if res.all_failed:
        raise SystemExit(f"{method}: every scene failed: {res.first_failure()}")
    return res.folder


def _p(folder: Path) -> dict[str, float]:
    return scene_values(str(folder), "p_safe_landing")


def _flights(folder: Path) -> dict[str, dict[str, Any]]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((folder / "flights").glob("*.json"))}


def _met(ok: bool) -> str:
    return "met" if ok else "MISSED"


def goal_oracle(runs: dict[tuple[str, float], Path]) -> None:
    worse = []
    for factor in FACTORS:
        best = _p(runs["oracle", factor])
        for m in METHODS:
            for sid, v in _p(runs[m, factor]).items():
                if v > best[sid]:
                    worse.append(f"{m} x{factor:g} {sid}: {v:.4f} > {best[sid]:.4f}")
    print(f"[{_met(not worse)}] the oracle (no latency) lands no worse than any method on any scene"
          + ("" if not worse else ": " + "; ".join(worse)))  # fmt: skip


def goal_nominal(folder: Path, split: str) -> None:
    ref = open_suite(SUITE)
    sigma = get_lander(str(ref.meta.get("lander"))).dispersion_sigma_m
    worst, rows = 0.0, []
    for sid, v in _p(folder).items():
        scene = read_scene(ref.scene_dir(sid), with_frames=False)
        aim = (scene.shape[0] // 2, scene.shape[1] // 2)
        exact = float(p_safe_map(scene.truth.safe, scene.gsd_m, sigma)[aim])
        se = math.sqrt(max(exact * (1 - exact), 1e-12) / LandingConfig().mc_samples)
        z = abs(v - exact) / max(se, 0.5 / LandingConfig().mc_samples)
        worst = max(worst, z)
        rows.append(f"{sid[-16:]} {v:.4f} vs {exact:.4f}")
    print(f"[{_met(worst <= 3.0)}] nominal's p_safe_landing = P(safe) at the aim point (Gaussian integral), "
          f"largest |difference| {worst:.2f} standard errors over {len(rows)} scenes [{split}]")  # fmt: skip


def goal_slow(fast: Path, slow: Path) -> None:
    """Never higher; and lower exactly where the dropped decisions mattered. A dropped decision
    "would have moved the target" when the fast oracle moved at it; the slow one then lands lower
    unless a later, accepted decision of its own still reaches a target as good (equal P)."""
    pf, ps = _p(fast), _p(slow)
    ff, fs = _flights(fast), _flights(slow)
    higher = [sid for sid in pf if ps[sid] > pf[sid]]
    due = [sid for sid in pf if _dropped_a_move(ff[sid], fs[sid])]
    lower = [sid for sid in due if ps[sid] < pf[sid]]
    equal = [sid for sid in due if ps[sid] == pf[sid]]
    print(
        f"[{_met(not higher and len(lower) + len(equal) == len(due) and bool(lower))}] the slow oracle "
        f"({SLOW_DELAY_S:g} s a decision, x10) never scores higher ({len(higher)} scenes higher); of the "
        f"{len(due)} scenes where it dropped a decision at which the fast oracle moved, it lands lower on "
        f"{len(lower)} and as well on {len(equal)} (a later decision of its own reached a target of equal "
        f"P(safe)); mean {np.mean(list(ps.values())):.4f} against {np.mean(list(pf.values())):.4f}"
    )


def _dropped_a_move(fast: dict[str, Any], slow: dict[str, Any]) -> bool:
    return any(
        s["outcome"] == "late" and f["outcome"] == "retarget"
        for f, s in zip(fast["decisions"], slow["decisions"], strict=True)
    )


def goal_posada(runs: dict[tuple[str, float], Path]) -> None:
    for factor in FACTORS:
        pp, pn = _p(runs["posada", factor]), _p(runs["nominal", factor])
        cmp = compare(pp, pn)
        ok = cmp is not None and cmp.lo > 0
        print(f"[{_met(ok)}] x{factor:g}: posada - nominal, p_safe_landing: {describe(cmp)}")
        order = sorted(METHODS, key=lambda m: -np.mean(list(_p(runs[m, factor]).values())))
        text = []
        for m in order:
            v = np.array(list(_p(runs[m, factor]).values()))
            lo, hi = bootstrap_ci(v)
            text.append(f"{m} {v.mean():.4f} [{lo:.4f}, {hi:.4f}]")
        print(f"        ranking at x{factor:g}: " + " > ".join(text))
        dropped = [
            sum(d["outcome"] == "late" for d in f["decisions"])
            for f in _flights(runs["posada", factor]).values()
        ]
        print(f"        posada's dropped decisions at x{factor:g}: {sum(dropped)} of {4 * len(dropped)}")


def goal_time(split: str, workers: int, landing_folder: Path) -> None:
    walls = [d["wall_s"] for f in _flights(landing_folder).values() for d in f["decisions"]]
    w = np.array(walls)
    print(
        f"        one posada decision: median {np.median(w):.3f} s, mean {w.mean():.3f} s, "
        f"max {w.max():.3f} s "
        f"over {w.size} calls (recorded wall time); declared decision_cost_s {Posada.decision_cost_s:g} s"
    )
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        _fly("posada", split, Path(tmp), 10.0, workers, run="timing")
        t_land = time.perf_counter() - t0
        t0 = time.perf_counter()
        evaluate(
            "posada", SUITE, split, workers, Path(tmp), run="timing", track="sequence", log=lambda m: None
        )
        t_seq = time.perf_counter() - t0
    ratio = t_land / t_seq
    print(
        f"[{_met(ratio <= TIME_GOAL)}] a posada landing run takes {t_land:.1f} s against {t_seq:.1f} s "
        "for its "
        f"sequence run (2d+3d) of the same scenes: ratio {ratio:.2f} (goal <= {TIME_GOAL:g})"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results")
    ap.add_argument("--split", default="test")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--no-timing", action="store_true")
    a = ap.parse_args()
    out = Path(a.out)
    runs = {(m, f): _fly(m, a.split, out, f, a.workers) for f in FACTORS for m in METHODS}
    slow = _fly("oracle", a.split, out, 10.0, a.workers, params={"delay_s": SLOW_DELAY_S}, run="slow")
    print(f"synth-moon-descent-v2 [{a.split}], landing track (landing-v1); factors {FACTORS}")
    goal_oracle(runs)
    goal_nominal(runs["nominal", 10.0], a.split)
    goal_slow(runs["oracle", 10.0], slow)
    goal_posada(runs)
    if not a.no_timing:
        goal_time(a.split, a.workers, runs["posada", 10.0])


if __name__ == "__main__":
    main()
