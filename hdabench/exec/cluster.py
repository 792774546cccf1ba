"""Per-scene work on a Dask distributed cluster: ``hdabench eval ... --scheduler tcp://HOST:PORT``.

The main process does what it does with the local pool: it loads each scene's input,
scores every answer against the truth and writes the rows; only the method call runs on
the cluster, one task per scene. So the rows are the local run's rows (same inputs, same
method, same scoring): the tests compare them value by value.

* The method is shipped the way it is loaded here: a registered name or ``module:attr`` by
  name (the package must be installed on the workers), a ``file.py[:attr]`` method as the
  file's source (written to a temporary file on the worker), a fitted method as its pickle.
  Each worker loads it once and keeps it.
* The answer is pickled on the worker, so an answer that cannot be pickled fails its
  scene, as locally.
* A worker that dies mid-scene: the scheduler runs the task again on another worker (Dask
  reschedules the tasks of a lost worker; after ``distributed.scheduler.allowed-failures``
  deaths, 3 by default, the scene fails as crashed). Each scene's row is written once, when
  its task first finishes; task keys are unique per run, so nothing is served from an
  earlier run's cache.
* At most two tasks per worker are in flight, so the inputs held in memory stay bounded.
  The time limit counts from submission; a scene past it is cancelled and fails with
  reason ``timeout`` (Dask cannot kill a running task: its worker finishes it and the
  result is dropped).

``build``, ``ingest`` and ``sweep`` variants use :func:`map_on_cluster`: one task per scene
that writes the scene into the suite folder (which the workers must see), whose result the
main process gathers in its own order; a scene is a pure function of its spec, so the
suite's sha256 is the local one.

Resume is the executor's business only through the rows: a run started locally resumes
on a cluster and the other way round (the executor is recorded in ``run.json``, outside
the run's identity).
"""

from __future__ import annotations

import hashlib
import pickle
import tempfile
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from hdabench.exec.worker import SceneOutcome, call_method, pickled_result
from hdabench.methods.registry import import_for_unpickling, load_method
from hdabench.util.errors import HdabenchError, InputError

_LOADED: dict[str, Any] = {}


def _shipped(spec: str) -> tuple[str, str | None]:
    """(spec, source of the method file or None): what a worker needs to load the method."""
    path = spec.partition(":")[0] if spec.count(":") == 1 else spec
    if path.endswith(".py") and Path(path).is_file():
        return spec, Path(path).read_text(encoding="utf-8")
    return spec, None


def _method_here(key: str, spec: str, params: dict[str, Any], blob: bytes | None, source: str | None) -> Any:
    """The method on this worker (loaded once per key)."""
    if key in _LOADED:
        return _LOADED[key]
    if source is not None:  # a file method: its source, written where this worker can import it
        path, _, attr = spec.partition(":") if spec.count(":") == 1 else (spec, "", "")
        folder = Path(tempfile.mkdtemp(prefix="hdabench-method-"))
        local = folder / Path(path).name
        local.write_text(source, encoding="utf-8")
        spec = f"{local}:{attr}" if attr else str(local)
    if blob is not None:
        import_for_unpickling(spec)
        method = pickle.loads(blob)
    else:
        method = load_method(spec, params).method
    _LOADED[key] = method
    return method


def _task(
    key: str, spec: str, params: dict[str, Any], blob: bytes | None, source: str | None, scene: Any
) -> bytes:
    """One scene on a worker: its pickled :class:`~hdabench.exec.worker.SceneOutcome`."""
    return pickled_result(call_method(_method_here(key, spec, params, blob, source), scene))


def connect(address: str) -> Any:
    """A client of the scheduler at ``address``, or a clear error."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--scheduler needs dask.distributed: pip install 'hdabench[dask]'") from None
    try:
        return Client(address, timeout=20)
    except (OSError, TimeoutError) as err:
        raise InputError(f"--scheduler {address}: cannot reach the Dask scheduler ({err})") from None


def run_on_cluster(
    address: str,
    jobs: Iterator[tuple[str, Any]],
    lm: Any,
    blob: bytes | None,
    done: Callable[[str, SceneOutcome], None],
    timeout_s: float | None,
    log: Callable[[str], None],
) -> dict[str, Any]:
    """Run every ``(scene id, input)`` job on the cluster; ``done`` as for the local pool.
    Returns what ``run.json`` records of the executor."""
    from distributed import wait as dwait
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    client = connect(address)
    try:
        n = max(1, len(client.scheduler_info().get("workers", {})))
        spec, source = _shipped(lm.spec)
        key = hashlib.sha256(pickle.dumps((spec, lm.user_params, blob, source))).hexdigest()[:16]
        run_id = uuid.uuid4().hex[:12]
        log(f"running on the Dask cluster at {address} ({n} workers)")
        pending: dict[Any, tuple[str, float]] = {}

        def submit() -> bool:
            job = next(jobs, None)
            if job is None:
                return False
            sid, scene = job
            fut = client.submit(
                _task,
                key,
                spec,
                lm.user_params,
                blob,
                source,
                scene,
                key=f"hdabench-{run_id}-{sid}",
                pure=False,
            )
            pending[fut] = (sid, time.perf_counter())
            return True

        while len(pending) < 2 * n and submit():
            pass
        while pending:
            try:
                finished, _ = dwait(list(pending), timeout=1.0, return_when="FIRST_COMPLETED")
            except TimeoutError:  # none finished within the second: look at the time limits
                finished = set()
            for fut in finished:
                sid, _t0 = pending.pop(fut)
                try:
                    outcome = pickle.loads(fut.result())
                except KilledWorker:
                    outcome = SceneOutcome("crashed", "method crashed: it killed every worker it ran on", 0.0)
                except FutureCancelledError:
                    continue
                except Exception as err:  # the task failed outside the method (e.g. loading it)
                    reason = f"the cluster could not run the method: {type(err).__name__}: {err}"
                    outcome = SceneOutcome("error", reason, 0.0)
                done(sid, outcome)
                submit()
            if timeout_s is not None:
                now = time.perf_counter()
                for fut, (sid, t0) in list(pending.items()):
                    if now - t0 > timeout_s:
                        pending.pop(fut)
                        fut.cancel()
                        reason = f"timeout: the method ran past {timeout_s:g} s"
                        done(sid, SceneOutcome("timeout", reason, timeout_s))
                        submit()
        return {"kind": "dask", "scheduler": address, "workers": n}
    finally:
        client.close()


def map_on_cluster(
    address: str,
    fn: Callable[..., Any],
    jobs: list[tuple[Any, ...]],
    log: Callable[[str], None],
    shared: Any = None,
) -> Iterator[tuple[int, Any]]:
    """``(i, fn(*jobs[i]))`` for every job on the cluster, as they finish (a lost worker's
    jobs run again elsewhere; a job that fails raises here, as it would locally; one that
    killed every worker it ran on is one clear error). With ``shared``, it is sent to every
    worker once and each call is ``fn(shared, *job)``."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    client = connect(address)
    try:
        log(f"running on the Dask cluster at {address}")
        run_id = uuid.uuid4().hex[:12]
        head = () if shared is None else (client.scatter(shared, broadcast=True, hash=False),)
        futures = {
            client.submit(fn, *head, *job, key=f"hdabench-{run_id}-{i}", pure=False): i
            for i, job in enumerate(jobs)
        }
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except KilledWorker:
                raise HdabenchError(
                    f"the cluster at {address} lost every worker that ran job {futures[fut] + 1} of "
                    f"{len(jobs)} ({getattr(fn, '__name__', fn)}): a worker out of memory, or killed"
                ) from None
            yield futures[fut], result
    finally:
        client.close()
