"""Benchmark of ``hdabench sweep`` (issue 14): a 4-value sun sweep of ``posada`` on the
test split of ``synth-moon-v1``, fresh (variants built) and again (variants reused), in
one run, beside the goal (<= 3 minutes on 2 cores).

    .venv/bin/python benchmarks/bench_sweep.py [--suite synth-moon-v1] [--workers 2]

Needs the suite built. Variants and results go to a temporary data dir and results root.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

GOAL_S = 180.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--over", default="sun_elevation=5,10,15,20")
    a = ap.parse_args()
    from hdabench.harness.evaluate import open_suite

    suite = str(open_suite(a.suite).folder)  # resolved before the data dir moves
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["HDABENCH_DATA"] = f"{tmp}/data"
        from hdabench.harness.sweep import sweep

        t0 = time.perf_counter()
        res = sweep("posada", suite, "test", a.over, f"{tmp}/r", workers=a.workers, log=lambda m: None)
        fresh = time.perf_counter() - t0
        t0 = time.perf_counter()
        sweep("posada", suite, "test", a.over, f"{tmp}/r2", workers=a.workers, log=lambda m: None)
        again = time.perf_counter() - t0
        table = (res.folder / "sweep.md").read_text(encoding="utf-8")
    print(f"posada over {a.over} on {a.suite} [test], {a.workers} workers")
    print(
        f"{'fresh (variants built), s':<30} {fresh:7.1f}   goal {GOAL_S:.0f} s (ratio {fresh / GOAL_S:.2f})"
    )
    print(f"{'again (variants reused), s':<30} {again:7.1f}")
    print(table, end="")


if __name__ == "__main__":
    main()
