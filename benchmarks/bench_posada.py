"""Benchmark of the posada 2D branch on a 2560 x 2560 frame (the thesis' frame size).

    .venv/bin/python benchmarks/bench_posada.py [--repeats 5]

The frame is a synth-moon-v1-like rendered scene (fractal terrain, craters, rocks, low
sun) upsampled to 2560 x 2560. Prints the median per-stage and total times, the time
through the public method API (``Posada()(scene_input)``, the figure issue 11 sets at
<= 0.3 s), against the thesis' 2.61 s (MATLAB, 3.1 GHz i7), and how SLICO on the
area-averaged working frame compares with full-resolution SLICO: its time and the
pixel agreement of the labels after matching each working label to the full-
resolution label it overlaps most.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from hdabench.baselines.posada import Posada, PosadaConfig, stages
from hdabench.baselines.posada.method import run_pipeline
from hdabench.model.scene import SceneInput, Sun
from hdabench.render.photometry import reflectance
from hdabench.render.sensor import Sensor, expose
from hdabench.render.shadows import cast_shadows
from hdabench.synth.craters import CraterPopulation
from hdabench.synth.terrain import TerrainClass, generate_terrain

GOAL_S = 0.3  # issue 11: the 2D branch through the method API, 2560 x 2560
THESIS_S = 2.61


def frame(size: int = 2560) -> np.ndarray:
    rng = np.random.default_rng(0)
    tc = TerrainClass("bench", 3.5, 0.8, CraterPopulation(0.25, 3.5, 0.5, 40.0), rock_k=0.02)
    dem = generate_terrain(tc, 1024, 0.1, rng).dem_m
    img = reflectance(dem, 0.1, 80.0, 100.0) * ~cast_shadows(dem, 0.1, 80.0, 100.0)
    img = expose(img, Sensor(), rng)
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_CUBIC)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    img = frame()
    gsd = 0.04
    run_pipeline(img[:512, :512], gsd)  # warm up
    runs = [run_pipeline(img, gsd).times_s for _ in range(a.repeats)]
    print(f"posada 2D branch, 2560x2560 frame, median of {a.repeats} runs")
    for k in runs[0]:
        print(f"  {k:<14} {np.median([r[k] for r in runs]):7.3f} s")
    total = float(np.median([r["total"] for r in runs]))
    print(f"{'stages total':<16} {total:7.3f} s")
    si = SceneInput(
        id="bench", body="moon", gsd_m=gsd, crs_wkt="", transform=(gsd, 0.0, 0.0, 0.0, -gsd, 0.0),
        sun=Sun(80.0, 100.0), image=img,
    )  # fmt: skip
    method = Posada()
    api = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        method(si)
        api.append(time.perf_counter() - t0)
    t_api = float(np.median(api))
    print(
        f"{'method API':<16} {t_api:7.3f} s   goal {GOAL_S:.2f} s (ratio {t_api / GOAL_S:.2f})   "
        f"thesis {THESIS_S:.2f} s (speed-up {THESIS_S / t_api:.1f}x)"
    )
    enh = stages.enhance(stages.normalise(img)[0], PosadaConfig())
    t0 = time.perf_counter()
    full, _, _, _ = stages.superpixels(enh, PosadaConfig(slic_work_px=0))
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    fast, _, _, _ = stages.superpixels(enh, PosadaConfig())
    t_fast = time.perf_counter() - t0
    n1, n2 = full.max() + 1, fast.max() + 1
    overlap = np.bincount(fast.ravel() * n1 + full.ravel(), minlength=n1 * n2).reshape(n2, n1)
    agree = overlap.max(axis=1).sum() / full.size
    print(
        f"SLICO full resolution {t_full:.2f} s vs working frame {t_fast:.2f} s "
        f"({t_full / t_fast:.1f}x faster), label agreement {agree:.1%}"
    )


if __name__ == "__main__":
    main()
