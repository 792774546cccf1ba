"""Benchmark of the ``learned`` baseline (issue 12): training time on the train tiles of
``synth-moon-v1``, and the time per test scene beside ``posada``'s, in one run.

    .venv/bin/python benchmarks/bench_learned.py [--suite synth-moon-v1] [--scenes 3]

Needs the suite built (``hdabench build synth-moon-v1``). Writes the train tiles (256 px,
npz) into a temporary folder, fits ``learned`` with its default parameters on them, and
prints the tiling and fitting times beside the goal (training <= 10 minutes on 2 cores),
then the mean time of one method call on the first ``--scenes`` test scenes for
``learned`` (version 2, and version 1 fitted on the same tiles; goal 0.5 s, issue 27) and
``posada``, and their ratios.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hdabench.baselines.learned import Learned
from hdabench.datasets.tiles import TileDataset, write_tiles
from hdabench.harness.evaluate import open_suite
from hdabench.io.scene_io import read_scene_input
from hdabench.methods.registry import load_method

GOAL_FIT_S = 600.0
GOAL_CALL_S = 0.5  # issue 27: one 1024^2 scene


def _per_call(method: object, scenes: list) -> float:  # type: ignore[type-arg]
    method(scenes[0])  # type: ignore[operator]  # warm up: numba kernels load from their cache
    t0 = time.perf_counter()
    for s in scenes:
        method(s)  # type: ignore[operator]
    return (time.perf_counter() - t0) / len(scenes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--scenes", type=int, default=3)
    a = ap.parse_args()
    ref = open_suite(a.suite)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "tiles"
        t0 = time.perf_counter()
        rep = write_tiles(a.suite, out, split="train", size=256, stride=256, fmt="npz")
        tiles_s = time.perf_counter() - t0
        m, m1 = Learned(), Learned(version=1)
        t0 = time.perf_counter()
        m.fit(TileDataset(out, split="train"))
        fit_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        m1.fit(TileDataset(out, split="train"))
        fit1_s = time.perf_counter() - t0
    scenes = [read_scene_input(ref.folder / "scenes" / s) for s in ref.scene_ids("test")[: a.scenes]]
    learned_s = _per_call(m, scenes)
    learned1_s = _per_call(m1, scenes)
    posada_s = _per_call(load_method("posada").method, scenes)
    cpus = len(os.sched_getaffinity(0))
    print(
        f"{a.suite}: {rep.n_tiles} train tiles from {rep.n_scenes} scenes, "
        f"{m.fit_report['n_samples']} samples, {cpus} CPUs"
    )
    print(f"{'train tiles, s':<26} {tiles_s:8.1f}")
    print(
        f"{'fit, s':<26} {fit_s:8.1f}   goal {GOAL_FIT_S:.0f} s (ratio {fit_s / GOAL_FIT_S:.2f}); "
        f"version 1 {fit1_s:.1f} s"
    )
    print(
        f"{'learned per scene, s':<26} {learned_s:8.2f}   goal {GOAL_CALL_S:.2f} s; "
        f"version 1 {learned1_s:.2f} s "
        f"(ratio {learned_s / learned1_s:.2f}); posada {posada_s:.2f} s (ratio {learned_s / posada_s:.1f})"
    )


if __name__ == "__main__":
    main()
