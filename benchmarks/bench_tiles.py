"""Benchmark of ``hdabench tiles`` (issue 12): the whole ``synth-moon-v1`` at 256/256.

    .venv/bin/python benchmarks/bench_tiles.py [--suite synth-moon-v1] [--format geotiff]

Needs the suite built (``hdabench build synth-moon-v1``). Prints the time of a fresh run
on all CPUs beside the goal (<= 60 s on 2 cores), of a rerun that finds every scene done,
the tile count and the output size.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hdabench.datasets.tiles import write_tiles

GOAL_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--format", default="geotiff", choices=("geotiff", "npz"))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "tiles"
        t0 = time.perf_counter()
        rep = write_tiles(a.suite, out, size=256, stride=256, fmt=a.format)
        fresh = time.perf_counter() - t0
        t0 = time.perf_counter()
        write_tiles(a.suite, out, size=256, stride=256, fmt=a.format)
        again = time.perf_counter() - t0
        size_mb = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) / 1e6
    cpus = len(os.sched_getaffinity(0))
    print(
        f"{a.suite}: {rep.n_tiles} tiles of 256 px from {rep.n_scenes} scenes "
        f"({a.format}, {size_mb:.0f} MB), {cpus} CPUs"
    )
    print(f"{'fresh run, s':<24} {fresh:8.1f}   goal {GOAL_S:.0f} s (ratio {fresh / GOAL_S:.2f})")
    print(f"{'rerun (all done), s':<24} {again:8.1f}")


if __name__ == "__main__":
    main()
