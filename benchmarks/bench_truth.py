"""Benchmark of footprint truth: fast kernels vs the brute-force reference.

Prints, for the ``nova-c`` profile at 0.1 m/px on a 1024x1024 rough DEM
(:func:`hdabench.datasets.demo.example_dem`): wall time of ``plane`` and ``pads`` against the
issue's goals, the brute-force reference's time per centre on a crop, the speed
ratio measured in the same run, and whether the outputs agree on that crop.

    .venv/bin/python benchmarks/bench_truth.py            # ~1-2 minutes
    .venv/bin/python benchmarks/bench_truth.py --big 20000  # + peak memory of a 20000^2 file

``--big N`` writes an N x N float32 DEM tile by tile and runs ``hdabench truth``
(plane) on it in a subprocess, reporting its peak resident memory.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hdabench.datasets.demo import example_dem
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.truth.reference import reference_truth

# issue 10: pads <= 1.0 s on this 1024x1024 benchmark (1 Mpx/s); plane >= 4 Mpx/s
GOALS_S = {"plane": 1024 * 1024 / 4e6, "pads": 1.0, "pads-v2": 1.0}


def _best_of(fn, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench_speed(size: int, crop_centres: int) -> None:
    lander = get_lander("nova-c")
    z = example_dem(size, 0.1, seed=0)
    for definition in GOALS_S:  # compile
        compute_truth(z[:128, :128], 0.1, lander, definition)
    rng = np.random.default_rng(0)
    print(f"truth for nova-c, {size}x{size} DEM at 0.1 m/px ({size * size / 1e6:.2f} Mpx), 2 threads")
    print(
        f"{'definition':<10} {'fast_s':>8} {'goal_s':>7} {'Mpx/s':>6} {'brute_s/centre':>15} "
        f"{'brute_est_s':>12} "
        f"{'ratio':>8} {'max|dslope|':>12} {'max|drough|':>12} {'safe_mismatch':>13}"
    )
    for definition in GOALS_S:
        t_fast = _best_of(lambda d=definition: compute_truth(z, 0.1, lander, d))
        fast = compute_truth(z, 0.1, lander, definition)
        centres = [(int(r), int(c)) for r, c in rng.integers(20, size - 20, size=(crop_centres, 2))]
        t0 = time.perf_counter()
        slope, rough = reference_truth(z, 0.1, lander, definition, centres)
        t_ref = (time.perf_counter() - t0) / len(centres)
        rr, cc = np.array(centres).T
        ds = np.nanmax(np.abs(fast.slope_deg[rr, cc] - slope))
        dr = np.nanmax(np.abs(fast.roughness_m[rr, cc] - rough))
        ref_safe = (slope <= lander.max_slope_deg) & (rough <= lander.max_roughness_m)
        mism = int((ref_safe != fast.safe[rr, cc]).sum())
        brute_total = t_ref * fast.valid.sum()
        print(
            f"{definition:<10} {t_fast:8.3f} {GOALS_S[definition]:7.2f} {size * size / 1e6 / t_fast:6.2f} "
            f"{t_ref:15.2e} {brute_total:12.1f} "
            f"{brute_total / t_fast:7.0f}x {ds:12.2e} {dr:12.2e} {mism:>6}/{len(centres)}"
        )


def bench_big(n: int) -> None:
    import rasterio
    from affine import Affine

    from hdabench.model.crs import local_metric_crs

    with tempfile.TemporaryDirectory() as d:
        dem = Path(d) / "big.tif"
        tile = example_dem(1024, 0.1, seed=1)
        with rasterio.open(
            dem,
            "w",
            driver="GTiff",
            height=n,
            width=n,
            count=1,
            dtype="float32",
            tiled=True,
            crs=local_metric_crs("moon", 0, 0),
            transform=Affine(0.1, 0, 0, 0, -0.1, 0),
        ) as dst:
            from rasterio.windows import Window

            for r in range(0, n, 1024):
                for c in range(0, n, 1024):
                    h, w = min(1024, n - r), min(1024, n - c)
                    dst.write(tile[:h, :w], 1, window=Window(c, r, w, h))
        cmd = [
            sys.executable,
            "-c",
            "import resource,sys; from hdabench.cli import main; rc=main(sys.argv[1:]); "
            "print('peak_rss_MB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024); sys.exit(rc)",
            "truth",
            str(dem),
            "--lander",
            "nova-c",
            "--definition",
            "plane",
            "--quiet",
            "--out",
            str(Path(d) / "t.tif"),
        ]
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True)
        dem_gb = n * n * 4 / 1e9
        print(
            f"big DEM {n}x{n} ({dem_gb:.1f} GB as float32), plane: {time.perf_counter() - t0:.0f} s, "
            f"{out.stdout.strip()} (goal < 3000 MB)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--centres", type=int, default=300, help="brute-force centres per definition")
    ap.add_argument("--big", type=int, default=0, help="also run an N x N file through the CLI")
    a = ap.parse_args()
    bench_speed(a.size, a.centres)
    if a.big:
        bench_big(a.big)


if __name__ == "__main__":
    main()
