"""Benchmark of per-scene work through Dask (issue 14), in one run:

* ``random`` over the whole suite on the local process pool and on a ``LocalCluster`` with
  as many worker processes: both wall times and their ratio beside the goal (Dask's
  overhead <= 10 % over the local pool);
* ``hdabench ingest`` of a SIZE x SIZE DEM (``--ingest-size``, 1 m posts, 1024 px tiles)
  in one process, on the local pool and on the cluster: the three wall times, the speed-ups
  over one process, and whether the three suites' sha256 agree.

    .venv/bin/python benchmarks/bench_dask.py [--suite synth-moon-v1] [--workers 2] [--ingest-size 3072]

Needs the suite built. The cluster is started before the timings start.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from distributed import LocalCluster

from hdabench.harness.evaluate import evaluate
from hdabench.loaders.ingest import ingest

sys.path.insert(0, str(Path(__file__).parent))
from bench_ingest import _write_dem  # the same fractal DEM as the ingest benchmark

GOAL = 1.10


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--ingest-size", type=int, default=3072, help="DEM side (px) of the ingest part; 0: skip")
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
    if a.ingest_size:
        _ingest_part(a.ingest_size, a.workers)


def _ingest_part(size: int, workers: int) -> None:
    """Time one ingest three ways (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        dem = Path(tmp) / "dem.tif"
        _write_dem(dem, size, 1.0)
        times, shas = {}, {}
        with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster:
            ways = {"one process": {}, "local pool": {"workers": workers},
                    "dask LocalCluster": {"scheduler": cluster.scheduler_address}}  # fmt: skip
            for label, how in ways.items():
                out = Path(tmp) / label.replace(" ", "-")
                t0 = time.perf_counter()
                rep = ingest([dem], out, tile=1024, log=lambda m: None, **how)  # type: ignore[arg-type]
                times[label] = time.perf_counter() - t0
                shas[label] = json.loads((out / "suite.json").read_text())["sha256"]
    n = len(rep.scenes)
    print(f"ingest of a {size}x{size} DEM, {n} tiles of 1024 px, {workers} workers; "
          f"suites identical: {len(set(shas.values())) == 1}")  # fmt: skip
    for label, t in times.items():
        print(f"{label + ', s':<22} {t:8.2f}   speed-up {times['one process'] / t:.2f}")


if __name__ == "__main__":
    main()
