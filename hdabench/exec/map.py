"""One executor for per-scene work: :func:`map_scenes` runs a function over jobs here, on a
local process pool, or on a Dask cluster, and hands back each result as it finishes.

``build``, ``ingest``, ``tiles`` and the ``sweep`` variants call it; the eval harness has its
own pool (:mod:`.workpool`: a time limit per scene and a crash that fails only its scene),
which uses the same start-method policy (:mod:`.start`). Results never depend on where a job
ran: a job is a pure function of its arguments, and callers put the results in their own
order.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import as_completed
from typing import Any

from hdabench.exec.procs import one_numba_thread, process_pool, resolve_workers
from hdabench.exec.start import Prefer, start_context
from hdabench.util import interrupts

_SHARED: list[Any] = []  # a local pool worker's shared argument (set by its initializer)


def _init_worker(shared: Any) -> None:
    one_numba_thread()  # the processes give the parallelism: no oversubscription
    _SHARED[:] = [shared]


def _with_shared(fn: Callable[..., Any], *job: Any) -> Any:
    return fn(_SHARED[0], *job)


def map_scenes(
    fn: Callable[..., Any],
    jobs: Sequence[tuple[Any, ...]],
    workers: int = 1,
    scheduler: str | None = None,
    log: Callable[[str], None] | None = None,
    shared: Any = None,
    prefer: Prefer = "spawn",
) -> Iterator[tuple[int, Any]]:
    """``(i, fn(*jobs[i]))`` for every job, in the order they finish: on the Dask cluster at
    ``scheduler``, else on ``workers`` local processes (0 = all CPUs, capped at the jobs;
    1 = here, in this process). With ``shared``, each call is ``fn(shared, *job)`` and
    ``shared`` is sent to each worker once. A job that raises raises here; a Ctrl-C stops
    the map between jobs (:mod:`hdabench.util.interrupts`). ``prefer``: the start method
    asked of :func:`hdabench.exec.start.start_context`."""
    if not jobs:
        return
    head: tuple[Any, ...] = () if shared is None else (shared,)
    if scheduler:
        from hdabench.exec.cluster import map_on_cluster  # dask.distributed: only when asked

        yield from map_on_cluster(scheduler, fn, list(jobs), log or (lambda _m: None), shared)
        return
    n = resolve_workers(workers, len(jobs), log)
    if n == 1:
        for i, job in enumerate(jobs):
            yield i, fn(*head, *job)
            interrupts.check()  # a Ctrl-C swallowed inside the job
        return
    with process_pool(n, start_context(prefer), _init_worker, (shared,)) as pool:
        if shared is None:
            futures = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
        else:
            futures = {pool.submit(_with_shared, fn, *job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
            interrupts.check()
