"""Evaluation on a Dask cluster (issue 14): the same rows as the local pool, on a
LocalCluster and on separate scheduler and worker processes, one of which is killed
mid-run; resume across executors."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from hdabench.harness.evaluate import evaluate

distributed = pytest.importorskip(
    "distributed", reason="dask.distributed is a test extra (pip install -e .[test])"
)
METHODS = Path(__file__).parent / "methods" / "misbehaving.py"
VOLATILE = ["time_s", "time_per_mpx_s"]


def _rows(folder: Path) -> pd.DataFrame:
    t = pd.read_csv(folder / "scenes.csv", keep_default_na=False).set_index("scene").sort_index()
    return t.drop(columns=VOLATILE)


def test_a_local_cluster_gives_the_local_rows_and_resumes_across_executors(
    eval_suite: Path, tmp_path: Path
) -> None:
    def run(method: str, out: str, **kw: object) -> Any:
        return evaluate(method, str(eval_suite), "all", out=tmp_path / out, log=lambda m: None, **kw)

    local = run("random", "a", workers=2)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        on = run("random", "b", scheduler=c.scheduler_address)
        pd.testing.assert_frame_equal(_rows(local.folder), _rows(on.folder))
        skip = {"time_per_scene_s", "time_per_mpx_s"}
        assert {k: v for k, v in local.summary.items() if k not in skip} == {
            k: v for k, v in on.summary.items() if k not in skip
        }
        meta = json.loads((on.folder / "run.json").read_text())
        assert meta["executor"]["kind"] == "dask" and meta["executor"]["workers"] == 2
        # started locally (3 scenes), finished on the cluster: the rows of one uninterrupted run
        run("random", "c", limit=3)
        mixed = run("random", "c", scheduler=c.scheduler_address)
        pd.testing.assert_frame_equal(_rows(local.folder), _rows(mixed.folder))
        # a file method is shipped as its source; a hostile answer fails only its scene
        bad = run(f"{METHODS}:hostile", "d", scheduler=c.scheduler_address, timeout_s=5)
        t = pd.read_csv(bad.folder / "scenes.csv", keep_default_na=False)
        assert (t["status"] == "ok").sum() == 4 and len(t) == 8


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_worker_killed_mid_run_costs_a_retry_not_a_row(
    eval_suite: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dask = Path(sys.executable).parent / "dask"
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "HDABENCH_TEST_SLEEP": "1.5"}
    quiet = {
        "env": env,
        "stdout": subprocess.DEVNULL,
        "stderr": subprocess.DEVNULL,
        "start_new_session": True,
    }
    scheduler = [str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    procs = [subprocess.Popen(scheduler, **quiet)]  # type: ignore[call-overload]
    try:
        time.sleep(2.0)
        for _ in range(2):
            worker = [str(dask), "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"]
            procs.append(subprocess.Popen(worker, **quiet))  # type: ignore[call-overload]
        client = distributed.Client(addr, timeout=30)
        client.wait_for_workers(2, timeout=60)
        client.close()
        monkeypatch.setenv("HDABENCH_TEST_SLEEP", "1.5")
        import threading

        def kill_one() -> None:
            time.sleep(3.0)  # mid-run: each scene takes 1.5 s, 8 scenes on 2 workers
            os.killpg(procs[1].pid, signal.SIGKILL)

        threading.Thread(target=kill_one, daemon=True).start()
        res = evaluate(
            f"{METHODS}:sleeper", str(eval_suite), "all", out=tmp_path, scheduler=addr, log=lambda m: None
        )
        t = pd.read_csv(res.folder / "scenes.csv", keep_default_na=False)
        assert len(t) == 8 and t["scene"].is_unique and (t["status"] == "ok").all(), t[
            ["scene", "status", "reason"]
        ]
        assert procs[1].poll() is not None  # the killed worker is gone
    finally:
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_a_suite_built_on_a_cluster_is_the_local_suite(tmp_path: Path) -> None:
    from hdabench.datasets.build import build_suite

    local = build_suite("synth-moon-tiny", tmp_path / "local", log=lambda m: None)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        remote = build_suite(
            "synth-moon-tiny", tmp_path / "dask", scheduler=c.scheduler_address, log=lambda m: None
        )
    sha = [json.loads((f / "suite.json").read_text())["sha256"] for f in (local, remote)]
    assert sha[0] == sha[1]


def test_an_ingest_and_sweep_variants_made_on_a_cluster_are_the_local_ones(
    eval_suite: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import numpy as np
    from conftest import write_dem

    from hdabench.datasets.demo import example_dem
    from hdabench.harness.evaluate import open_suite
    from hdabench.harness.sweep import build_variant
    from hdabench.loaders.ingest import ingest

    z = example_dem(128, 1.0, seed=5).astype(np.float32)
    z[:40, :40] = -9999.0
    dem = write_dem(tmp_path / "dem1m.tif", z, gsd=1.0, nodata=-9999.0)
    kw: dict[str, Any] = {"tile": 128, "target_gsd_m": 0.25, "augment": "rocky-mare", "seed": 3}
    kw |= {"max_nodata": 0.3, "log": lambda m: None}
    local = ingest([dem], tmp_path / "local", **kw)
    base = open_suite(str(eval_suite))
    monkeypatch.setenv("HDABENCH_DATA", str(tmp_path / "data-local"))
    local_variant = build_variant(base, "test", "sun_elevation", 7.0, 1, lambda m: None)
    import dask

    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as c,
    ):
        remote = ingest([dem], tmp_path / "dask", scheduler=c.scheduler_address, **kw)
        monkeypatch.setenv("HDABENCH_DATA", str(tmp_path / "data-dask"))
        remote_variant = build_variant(
            base, "test", "sun_elevation", 7.0, 1, lambda m: None, scheduler=c.scheduler_address
        )
        # a job that kills its worker (each time: no retry allowed here) is one clear error
        from hdabench.exec.cluster import map_on_cluster
        from hdabench.util.errors import HdabenchError

        with pytest.raises(HdabenchError, match="lost every worker that ran job 1 of 1"):
            list(map_on_cluster(c.scheduler_address, os._exit, [(1,)], lambda m: None))
    assert remote.scenes == local.scenes and remote.skipped_nodata == local.skipped_nodata
    sha = [json.loads((tmp_path / d / "suite.json").read_text())["sha256"] for d in ("local", "dask")]
    assert sha[0] == sha[1]
    vsha = [json.loads((f / "suite.json").read_text()) for f in (local_variant, remote_variant)]
    assert vsha[0]["sha256"] == vsha[1]["sha256"] and vsha[0]["scenes"] == vsha[1]["scenes"]
