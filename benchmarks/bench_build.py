"""Benchmark of ``hdabench build synth-moon-v1``: wall time of a fresh build and of a resume.

    .venv/bin/python benchmarks/bench_build.py [--workers 2]

Prints the fresh-build time next to the 180 s goal (issue: <= 3 minutes on the
2-core machine), the ratio, and the time of a second run over the finished suite
(resume: every scene verified, nothing rebuilt).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hdabench.datasets.build import build_suite
from hdabench.exec.procs import cpu_count as cpu_workers

GOAL_S = 180.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=cpu_workers())
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "synth-moon-v1"
        t0 = time.perf_counter()
        build_suite("synth-moon-v1", out, workers=a.workers, log=lambda m: None)
        fresh = time.perf_counter() - t0
        t0 = time.perf_counter()
        build_suite("synth-moon-v1", out, workers=a.workers, log=lambda m: None)
        resume = time.perf_counter() - t0
    print(f"synth-moon-v1 (32 scenes, 1024x1024), {a.workers} workers")
    print(f"{'run':<8} {'time_s':>8} {'goal_s':>8} {'time/goal':>10}")
    print(f"{'fresh':<8} {fresh:8.1f} {GOAL_S:8.0f} {fresh / GOAL_S:10.2f}")
    print(f"{'resume':<8} {resume:8.1f} {'-':>8} {'-':>10}")


if __name__ == "__main__":
    main()
