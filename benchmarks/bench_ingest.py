"""Benchmark of ``hdabench ingest`` on a DEM much larger than one tile: peak memory and time.

    .venv/bin/python benchmarks/bench_ingest.py [--size 12000] [--tile 1024] [--target-gsd G]

Writes a SIZE x SIZE float32 tiled GeoTIFF DEM (fractal terrain, in strips, never whole in
memory), then runs ``hdabench ingest`` on it in a child process, and the same on a product
of exactly one tile, and prints the two peak resident memories above the interpreter's
baseline side by side with their ratio (the issue: peak memory within a small multiple of
one tile, never the whole product), the peak over the DEM size, and the time per tile.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rasterio
from rasterio.windows import Window

from hdabench.model.crs import local_metric_crs

BASELINE = "import hdabench.loaders.ingest, hdabench.truth, hdabench.render.shadows"


def _write_dem(path: Path, size: int, gsd: float) -> None:
    rng = np.random.default_rng(1)
    profile = dict(driver="GTiff", width=size, height=size, count=1, dtype="float32", tiled=True,
                   blockxsize=512, blockysize=512, compress="deflate", crs=local_metric_crs("moon", 0, 0),
                   transform=rasterio.Affine(gsd, 0, 0, 0, -gsd, 0))  # fmt: skip
    xx = np.arange(size, dtype=np.float64) * gsd
    with rasterio.open(path, "w", **profile) as dst:
        for r in range(0, size, 512):
            h = min(512, size - r)
            yy = (r + np.arange(h, dtype=np.float64))[:, None] * gsd
            z = 5 * np.sin(xx / 37.0) * np.cos(yy / 53.0) + rng.normal(0, 0.02, (h, size))
            dst.write(z.astype(np.float32), 1, window=Window(0, r, size, h))


def _peak_rss_mb(code: str) -> tuple[float, float]:
    """Peak RSS (MB) and wall time (s) of a child Python running ``code``."""
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-c", code], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return max(after, before) / 1024.0, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=12000)
    ap.add_argument("--tile", type=int, default=1024)
    ap.add_argument("--gsd", type=float, default=1.0)
    ap.add_argument("--target-gsd", type=float, default=None)
    a = ap.parse_args()
    runs = {}
    with tempfile.TemporaryDirectory() as d:
        base_mb, _ = _peak_rss_mb(BASELINE)
        one_tile = round(a.tile * (a.target_gsd or a.gsd) / a.gsd)
        for label, size in (("one tile", one_tile), ("big", a.size)):
            dem = Path(d) / f"dem_{size}.tif"
            _write_dem(dem, size, a.gsd)
            args = ["ingest", str(dem), "--tile", str(a.tile), "--out", str(Path(d) / f"s{size}"), "--quiet"]
            if a.target_gsd:
                args += ["--target-gsd", str(a.target_gsd)]
            code = f"{BASELINE}\nfrom hdabench.cli import main\nraise SystemExit(main({args!r}))"
            runs[label] = _peak_rss_mb(code)
    n_tiles = int(a.size * a.gsd / (a.target_gsd or a.gsd) // a.tile) ** 2
    dem_mb = a.size**2 * 4 / 1e6
    one, big = runs["one tile"][0] - base_mb, runs["big"][0] - base_mb
    print(f"ingest of a {a.size}x{a.size} float32 DEM ({dem_mb:.0f} MB, {n_tiles} tiles of {a.tile} px)")
    print(f"against a product of one tile; peak RSS above the interpreter's {base_mb:.0f} MB")
    print(f"{'figure':<32} {'big':>8} {'one tile':>9} {'ratio':>6} {'goal':>8}")
    print(f"{'peak RSS MB':<32} {big:8.0f} {one:9.0f} {big / one:6.2f} {'<= 1.10':>8}")
    print(f"{'peak RSS / DEM size':<32} {big / dem_mb:8.2f} {'':>9} {'':>6} {'< 1':>8}")
    print(f"{'time per tile s':<32} {runs['big'][1] / n_tiles:8.2f} {runs['one tile'][1]:9.2f}")


if __name__ == "__main__":
    main()
