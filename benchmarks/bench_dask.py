"""Benchmark of evaluation through Dask (issue 14): ``random`` over the whole suite on the
local process pool and on a ``LocalCluster`` with as many worker processes, in one run.

    .venv/bin/python benchmarks/bench_dask.py [--suite synth-moon-v1] [--workers 2]

Needs the suite built. Prints both wall times and their ratio beside the goal (Dask's
overhead <= 10 % over the local pool). The cluster is started before the timing starts.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from distributed import LocalCluster

from hdabench.evaluate import evaluate

GOAL = 1.10


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        local = evaluate("random", a.suite, "all", a.workers, f"{tmp}/local", log=lambda m: None)
        local_s = time.perf_counter() - t0
        with LocalCluster(n_workers=a.workers, threads_per_worker=1, dashboard_address=None) as cluster:
            t0 = time.perf_counter()
            dask = evaluate("random", a.suite, "all", out=f"{tmp}/dask", scheduler=cluster.scheduler_address,
                            log=lambda m: None)  # fmt: skip
            dask_s = time.perf_counter() - t0
    same = local.table.drop(columns=["time_s", "time_per_mpx_s"]).equals(
        dask.table.drop(columns=["time_s", "time_per_mpx_s"])
    )
    n = len(local.table)
    print(f"random over {a.suite} [all], {n} scenes, {a.workers} workers; rows identical: {same}")
    print(f"{'local pool, s':<22} {local_s:8.2f}")
    print(f"{'dask LocalCluster, s':<22} {dask_s:8.2f}   ratio {dask_s / local_s:.2f} (goal <= {GOAL:.2f})")


if __name__ == "__main__":
    main()
