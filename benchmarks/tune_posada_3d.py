"""Choose the plane sweep's parameters of posada's 3D branch on the train split (never test).

    .venv/bin/python benchmarks/tune_posada_3d.py [--suite synth-moon-descent-v1] [--split train]

The sparse reconstruction (tracking, bundle adjustment) runs once per scene; the dense
plane sweep then runs for every configuration of the grid below. Prints, per
configuration, the mean ``recon-v1`` figures (dem_rmse_m, dem_coverage) and the sweep
time. Objective: the lowest RMSE among the configurations with coverage >= 0.8, else the
highest coverage.
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace

import numpy as np

from hdabench.baselines.posada import PosadaConfig, dense, sfm, terrain3d
from hdabench.baselines.posada.method import PRIOR_SIGMA_M
from hdabench.harness.evaluate import open_suite
from hdabench.io.scene_io import read_scene, read_scene_input
from hdabench.metrics import recon_v1

GRID = {
    "dense_min_zncc": (0.3, 0.5),
    "dense_window_cells": (9, 13),
    "dense_range_m": (3.0,),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="synth-moon-descent-v1")
    ap.add_argument("--split", default="train")
    ap.add_argument("--limit", type=int, default=None)
    args = ap.parse_args()
    ref = open_suite(args.suite)
    ids = ref.scene_ids(args.split)[: args.limit]
    base = PosadaConfig()
    combos = [dict(zip(GRID, v, strict=True)) for v in itertools.product(*GRID.values())]
    rows: dict[int, list[tuple[float, float, float]]] = {i: [] for i in range(len(combos))}
    for sid in ids:
        d = ref.folder / "scenes" / sid
        si, sc = read_scene_input(d, with_frames=True), read_scene(d)
        cloud = sfm.reconstruct(si.frames, base)
        prior = terrain3d.prior_surface(cloud.points, si.transform, si.shape, si.gsd_m, PRIOR_SIGMA_M)
        if prior is None:
            print(f"{sid}: no cloud over the landing area")
            continue
        for i, kw in enumerate(combos):
            t = time.perf_counter()
            dem, _ = dense.plane_sweep(
                si.frames, cloud.poses_refined, prior, si.transform, si.gsd_m, replace(base, **kw)
            )
            dt = time.perf_counter() - t
            m = recon_v1.score_dem(dem, sc.truth)
            rows[i].append((m["dem_rmse_m"], m["dem_coverage"], dt))
        print(f"{sid}: done", flush=True)
    best = None
    for i, kw in enumerate(combos):
        a = np.array(rows[i])
        rmse, cov, dt = np.nanmean(a, axis=0)
        print(f"{kw}  rmse {rmse:.3f} m  coverage {cov:.3f}  sweep {dt:.2f} s")
        key = (cov >= 0.8, -rmse if cov >= 0.8 else cov)
        if best is None or key > best[0]:
            best = (key, kw)
    if best is not None:
        print("best:", best[1])


if __name__ == "__main__":
    main()
