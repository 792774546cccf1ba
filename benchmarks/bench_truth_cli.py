"""Issue 27's first two rows: ``hdabench truth`` through the whole CLI against the truth kernels'
own time on the same DEM, measured in one run.

    .venv/bin/python benchmarks/bench_truth_cli.py [--size 4096] [--repeat 2]

For ``plane`` and ``pads`` (nova-c, 0.1 m/px, a rough 4096x4096 DEM from
:func:`hdabench.datasets.demo.example_dem` written as a deflate GeoTIFF), it prints:

* the kernels: :func:`hdabench.truth.compute.truth_padded` over the CLI's own 1024 px tiles
  of the DEM, in this process, warmed up (best of ``--repeat``);
* the whole CLI, a fresh process as a user runs it: with ``--compress zstd`` (the default)
  and ``--compress deflate`` (the codec 0.1 wrote, the reference); best of ``--repeat``;
* the ratio CLI / kernels beside the goal (<= 1.25), and whether the outputs are equal;
* the CLI's fixed cost, its run on a 256x256 DEM (Python, imports, numba loading its cached
  kernels), and the ratio without it: what a larger DEM tends to.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rasterio

from hdabench.datasets.demo import example_dem
from hdabench.model.crs import local_metric_crs
from hdabench.model.landers import get_lander
from hdabench.truth.compute import footprint_grid, truth_padded
from hdabench.util.geotiff import write_geotiff
from hdabench.util.windows import tile_windows

GOAL_RATIO = 1.25
GRID = (0.1, 0.0, 0.0, 0.0, -0.1, 0.0)  # 0.1 m/px, north up
TILE = 1024
CLI = str(Path(sys.executable).with_name("hdabench"))


def _kernels(z: np.ndarray, definition: str, repeat: int) -> float:
    lander = get_lander("nova-c")
    grid = footprint_grid(lander, 0.1)
    h = grid.halo
    zp = np.pad(z.astype(np.float64), h, constant_values=np.nan)
    truth_padded(zp[: 4 * h, : 4 * h], lander, grid, definition, None, 10.0)  # load the compiled kernels
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for r, c, hh, ww in tile_windows(z.shape[0], z.shape[1], TILE):
            truth_padded(zp[r : r + hh + 2 * h, c : c + ww + 2 * h], lander, grid, definition, None, 10.0)
        best = min(best, time.perf_counter() - t0)
    return best


def _cli(dem: Path, out: Path, definition: str, compress: str, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([CLI, "--quiet", "truth", str(dem), "--lander", "nova-c", "--definition", definition,
                        "--compress", compress, "--out", str(out)], check=True)  # fmt: skip
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--definitions", default="plane,pads", help="comma-separated truth definitions")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        dem = Path(tmp) / "dem.tif"
        z = example_dem(a.size, 0.1, seed=0).astype(np.float32)
        write_geotiff(dem, z, local_metric_crs("moon", 0.0, 0.0), GRID)
        mpx = a.size * a.size / 1e6
        print(
            f"hdabench truth, nova-c, {a.size}x{a.size} DEM at 0.1 m/px ({mpx:.1f} Mpx), best of {a.repeat}"
        )
        small = Path(tmp) / "small.tif"
        write_geotiff(small, z[:256, :256], local_metric_crs("moon", 0.0, 0.0), GRID)
        print(f"{'definition':<10} {'kernels_s':>9} {'cli_zstd_s':>10} {'cli_deflate_s':>13} {'ratio':>6} "
              f"{'goal':>5} {'deflate_ratio':>13} {'Mpx/s':>6} {'same':>5} {'start_s':>7} "
              f"{'ratio_less_start':>16}")  # fmt: skip
        for definition in a.definitions.split(","):
            start = _cli(small, Path(tmp) / "small-out.tif", definition, "zstd", a.repeat)
            k = _kernels(z, definition, a.repeat)
            outs = {c: Path(tmp) / f"{definition}-{c}.tif" for c in ("zstd", "deflate")}
            t = {c: _cli(dem, outs[c], definition, c, a.repeat) for c in outs}
            with rasterio.open(outs["zstd"]) as s1, rasterio.open(outs["deflate"]) as s2:
                same = np.array_equal(s1.read(), s2.read(), equal_nan=True)
            ratio = t["zstd"] / k
            ok = "met" if ratio <= GOAL_RATIO else "MISSED"
            cells = f"{ratio:6.2f} {GOAL_RATIO:5.2f} {t['deflate'] / k:13.2f} {mpx / t['zstd']:6.2f}"
            print(
                f"{definition:<10} {k:9.2f} {t['zstd']:10.2f} {t['deflate']:13.2f} {cells} {same!s:>5} "
                f"{start:7.2f} {(t['zstd'] - start) / k:16.2f} ({ok})"
            )


if __name__ == "__main__":
    main()
