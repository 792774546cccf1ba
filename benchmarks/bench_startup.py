"""Start-up cost of the CLI: wall time of whole `hdabench` processes, next to the goal.

    .venv/bin/python benchmarks/bench_startup.py [--runs 7] [PRODUCT]

Prints the median wall time (s) and peak RSS (MB) of `hdabench --help` and `hdabench info
PRODUCT` (default: a small real cube from ../shared/realdata, else a generated GeoTIFF),
the goal for `info` (<= 0.3 s, issue 10), their ratio, and which heavy libraries each
process imported (none is the goal).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_INFO_S = 0.3
ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("open3d", "pycolmap", "matplotlib", "scipy", "pandas", "numba", "cv2", "skimage")


def _wall(cmd: list[str], runs: int) -> tuple[float, float]:
    times, rss = [], 0.0
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t0)
        rss = max(rss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)
    return statistics.median(times), rss


def _heavy(argv: list[str]) -> list[str]:
    code = (
        "import sys, io, contextlib, json\nfrom hdabench.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    main(sys.argv[1:])\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))))"
    )
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("product", nargs="?")
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    exe = str(Path(sys.executable).with_name("hdabench"))
    product = args.product
    tmp = tempfile.TemporaryDirectory()
    if product is None:
        real = ROOT.parent / "shared" / "realdata" / "isis3" / "isis2pds" / "ldem_4_reduced.cub"
        if real.exists():
            product = str(real)
        else:
            import numpy as np
            import rasterio

            product = str(Path(tmp.name) / "dem.tif")
            with rasterio.open(product, "w", driver="GTiff", width=256, height=256, count=1,
                               dtype="float32") as dst:  # fmt: skip
                dst.write(np.zeros((1, 256, 256), np.float32))
    print(f"{'command':<34} {'median_s':>8} {'goal_s':>6} {'ratio':>6} {'rss_MB':>7}  heavy imports")
    cases = (("hdabench --help", ["--help"], None), ("hdabench info", ["info", product], GOAL_INFO_S))
    for label, argv, goal in cases:
        t, rss = _wall([exe, *argv], args.runs)
        ratio = f"{t / goal:6.2f}" if goal else f"{'-':>6}"
        heavy = _heavy(argv) if argv[0] != "--help" else []
        print(f"{label:<34} {t:8.3f} {goal or '-':>6} {ratio} {rss:7.0f}  {', '.join(heavy) or 'none'}")
    print(f"product: {product}")


if __name__ == "__main__":
    main()
