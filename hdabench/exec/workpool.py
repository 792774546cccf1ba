"""The eval worker pool: one scene per worker at a time, a time limit per scene, and no
orphans.

Each worker is a process with a pipe to the main process. It loads the method once
(``init``), then answers one job at a time. The main process waits on the pipes and on the
workers' sentinels together, so it knows, for every job, whether it

* finished (the worker's answer, which the worker has pickled already: an answer that
  cannot be pickled comes back as an error of that job, not as a broken pool);
* ran past ``timeout_s``: the worker is killed and replaced, the job reports ``timeout``;
* died with its worker (a segfault, ``os._exit``, the OOM killer): the job reports the exit
  status, and a new worker takes the next job.

Workers ignore SIGINT (Ctrl-C reaches the whole process group; the main process decides),
set before the signals the parent blocked around their start are unblocked, and die with
the main process (:func:`hdabench.exec.procs.die_with_parent`). Leaving
:meth:`WorkerPool.run` for any reason, an exception included, kills every worker.
"""

from __future__ import annotations

import os
import pickle
import signal
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from hdabench.exec.procs import die_with_parent
from hdabench.exec.worker import SceneOutcome, pickled_result
from hdabench.util import interrupts

Runner = Callable[[Any], SceneOutcome]
Done = Callable[[str, SceneOutcome], None]
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}  # blocked while a worker starts


def _worker_main(
    conn: Connection, init: Callable[..., None], initargs: tuple[Any, ...], run: Runner, parent: int
) -> None:
    # the parent started this process with SIGINT and SIGTERM blocked (WorkerPool._start):
    # ignore SIGINT before unblocking them, so that no Ctrl-C can land in between
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    die_with_parent(parent)
    try:
        init(*initargs)
    except BaseException as err:
        tb = traceback.extract_tb(err.__traceback__)
        where = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
        conn.send_bytes(pickle.dumps(("init-error", f"{type(err).__name__}: {err}{where}")))
        return
    conn.send_bytes(pickle.dumps(("ready", None)))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        data = pickled_result(run(job))
        try:
            conn.send_bytes(data)
        except (BrokenPipeError, OSError):
            return


@dataclass
class _Worker:
    proc: Any
    conn: Connection
    ready: bool = False
    job: str | None = None
    started: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def _exit_reason(proc: Any) -> str:
    code = proc.exitcode
    if code is None:
        return "its worker process died"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"its worker process was killed by {name}"
    return f"its worker process exited with status {code}"


class WorkerPool:
    """Run jobs on ``n`` worker processes (module docstring)."""

    def __init__(
        self,
        n: int,
        ctx: Any,
        init: Callable[..., None],
        initargs: tuple[Any, ...],
        run: Runner,
        timeout_s: float | None,
    ) -> None:
        self.n = max(1, n)
        self.ctx = ctx
        self.init = init
        self.initargs = initargs
        self.runner = run
        self.timeout_s = timeout_s
        self.workers: list[_Worker] = []
        self.init_error: str | None = None
        self._early_deaths = 0  # workers that died before they were ready, in a row

    def _start(self) -> _Worker:
        """Start a worker with SIGINT and SIGTERM blocked in this thread, which the child
        inherits (across ``fork`` and ``exec`` alike) until it has set its own disposition;
        the worker is recorded before they are unblocked here, so a signal that arrives
        meanwhile is delivered once the pool knows every worker it must kill."""
        here, there = self.ctx.Pipe(duplex=True)
        proc = self.ctx.Process(
            target=_worker_main,
            args=(there, self.init, self.initargs, self.runner, os.getpid()),
            daemon=True,
            name="hdabench-eval-worker",
        )
        old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            proc.start()
            there.close()
            w = _Worker(proc, here)
            self.workers.append(w)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        return w

    def _stop(self, w: _Worker) -> None:
        if w.proc.is_alive():
            w.proc.kill()
        w.proc.join(5)
        w.conn.close()
        if w in self.workers:
            self.workers.remove(w)

    def close(self) -> None:
        """Kill every worker (idempotent)."""
        for w in list(self.workers):
            self._stop(w)

    def run(
        self,
        jobs: Iterator[tuple[str, Any]],
        done: Done,
    ) -> None:
        """Run every ``(key, job)``; call ``done(key, outcome)`` for each (a
        :class:`~hdabench.exec.worker.SceneOutcome`: ``ok``, ``error``, ``timeout`` or
        ``crashed``)."""
        queue = iter(jobs)
        nxt = next(queue, None)
        finished: list[tuple[str, SceneOutcome]] = []

        def keep(key: str, outcome: SceneOutcome) -> None:
            finished.append((key, outcome))

        try:
            for _ in range(self.n):
                self._start()
            while nxt is not None or any(w.job is not None for w in self.workers):
                interrupts.check()  # a Ctrl-C whose first raise was swallowed (hdabench.util.interrupts)
                if self.init_error is not None:
                    break
                nxt = self._dispatch(nxt, queue)
                finished.clear()
                self._wait_once(keep)
                # idle workers get their next job before the finished ones are scored, so
                # scoring in this process overlaps the method's time
                nxt = self._dispatch(nxt, queue)
                for item in finished:
                    done(*item)
            if self.init_error is not None:
                while nxt is not None:
                    reason = f"the method could not be loaded in a worker: {self.init_error}"
                    done(nxt[0], SceneOutcome("error", reason, 0.0))
                    nxt = next(queue, None)
        finally:
            self.close()

    def _dispatch(
        self, nxt: tuple[str, Any] | None, queue: Iterator[tuple[str, Any]]
    ) -> tuple[str, Any] | None:
        """Hand the next jobs to ready, idle workers; the job after them (loaded now, while
        the workers run)."""
        for w in self.workers:
            if nxt is not None and w.ready and w.job is None:
                key, job = nxt
                try:
                    w.conn.send(job)
                except (BrokenPipeError, OSError):
                    continue  # it died; its sentinel will say so
                w.job, w.started = key, time.perf_counter()
                nxt = next(queue, None)
        return nxt

    def _wait_once(self, done: Done) -> None:
        now = time.perf_counter()
        timeout = 1.0
        if self.timeout_s is not None:
            left = [self.timeout_s - (now - w.started) for w in self.workers if w.job is not None]
            if left:
                timeout = max(0.0, min([*left, timeout]))
        handles: dict[Any, tuple[_Worker, str]] = {}
        for w in self.workers:
            handles[w.conn] = (w, "conn")
            handles[w.proc.sentinel] = (w, "dead")
        ready = wait(list(handles), timeout=timeout)
        seen: set[int] = set()
        for h in ready:
            w, kind = handles[h]
            if id(w) in seen or w not in self.workers:
                continue
            if kind == "conn" or (kind == "dead" and w.conn.poll()):
                seen.add(id(w))
                try:
                    message = pickle.loads(w.conn.recv_bytes())
                except (EOFError, OSError):
                    self._died(w, done)
                    continue
                if isinstance(message, SceneOutcome):
                    key, w.job = w.job, None
                    if key is not None:
                        done(key, message)
                elif message[0] == "ready":  # the worker's control messages: (what, detail)
                    w.ready = True
                    self._early_deaths = 0
                else:  # ("init-error", reason)
                    self.init_error = str(message[1])
                    self._stop(w)
                continue
            seen.add(id(w))
            self._died(w, done)
        if self.timeout_s is not None:
            now = time.perf_counter()
            for w in list(self.workers):
                if w.job is not None and now - w.started > self.timeout_s:
                    key = w.job
                    self._stop(w)
                    reason = f"timeout: the method ran past {self.timeout_s:g} s"
                    done(key, SceneOutcome("timeout", reason, self.timeout_s))
                    self._start()

    def _died(self, w: _Worker, done: Done) -> None:
        w.proc.join(5)
        key, t = w.job, time.perf_counter() - w.started
        reason = _exit_reason(w.proc)
        self._stop(w)
        if not w.ready:
            self._early_deaths += 1
            if self._early_deaths >= 3:
                self.init_error = f"{reason} while loading the method, 3 times"
        if self.init_error is None:
            if key is not None:
                done(key, SceneOutcome("crashed", f"method crashed: {reason}", t))
            self._start()
