"""Process hygiene shared by every command that runs worker processes or writes a folder.

* :func:`die_with_parent`: a worker exits when the process that started it dies (Linux
  ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, elsewhere a watchdog thread polling the parent pid),
  so a ``kill -9`` of ``hdabench`` never leaves workers computing or writing.
* :func:`resolve_workers`: ``--workers`` for ``build``, ``eval`` and ``tiles`` alike:
  0 means all CPUs this process may use, and the count is capped at the CPUs and at the
  number of jobs (saying so), so ``--workers 99999`` starts no more processes than useful.
* :func:`process_pool`: a ``ProcessPoolExecutor`` whose workers die with this process and
  ignore SIGINT, and which kills them (instead of waiting for their jobs) when its block
  is left by Ctrl-C, SIGTERM or an error.
* :class:`FolderLock`: one writer per suite, run or tiles folder. The lock is a file
  ``.hdabench.lock`` created exclusively, holding the owner's pid, host and start time; a
  lock whose owner process is gone (on this host) is stale and taken over.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import TracebackType
from typing import Any

from hdabench.util.errors import InputError

LOCK_NAME = ".hdabench.lock"
_PR_SET_PDEATHSIG = 1


def cpu_count() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def resolve_workers(requested: int, n_jobs: int, log: Callable[[str], None] | None = None) -> int:
    """Worker processes to start for ``n_jobs`` jobs: ``requested`` (0 = all CPUs), at most
    the CPUs and the jobs, at least 1; a negative count is refused."""
    if not isinstance(requested, int) or isinstance(requested, bool) or requested < 0:
        raise InputError(f"--workers must be an integer >= 0 (0: all CPUs), got {requested!r}")
    cpus = cpu_count()
    want = requested or cpus
    n = max(1, min(want, cpus, max(n_jobs, 1)))
    if requested and n < requested and log is not None:
        why = "CPUs" if min(cpus, max(n_jobs, 1)) == cpus else "jobs to run"
        log(f"using {n} worker(s), not {requested}: that is the number of {why}")
    return n


def one_numba_thread() -> None:
    """In a pool worker: numba kernels on one thread (the processes give the parallelism;
    no oversubscription)."""
    import numba

    numba.set_num_threads(1)


def die_with_parent(parent_pid: int | None = None) -> None:
    """Make this (worker) process exit when its parent dies (module docstring)."""
    parent = parent_pid if parent_pid is not None else os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            _watchdog(parent)
    else:
        _watchdog(parent)
    if os.getppid() != parent:  # the parent died before the call above took effect
        os._exit(1)


def _pool_init(parent: int, init: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the group: the parent decides
    die_with_parent(parent)
    if init is not None:
        init(*initargs)


@contextlib.contextmanager
def process_pool(
    n: int,
    mp_context: Any = None,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Iterator[ProcessPoolExecutor]:
    """A process pool for the block (module docstring)."""
    pool = ProcessPoolExecutor(
        n, mp_context=mp_context, initializer=_pool_init, initargs=(os.getpid(), initializer, initargs)
    )
    try:
        yield pool
    except BaseException:
        procs = list(getattr(pool, "_processes", {}).values())  # to kill, not to wait for
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.kill()
        raise
    pool.shutdown(wait=True)


def _watchdog(parent: int) -> None:
    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True, name="hdabench-parent-watchdog").start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


class FolderLock:
    """An exclusive writer's lock on ``folder`` (module docstring); ``what`` names the folder
    in the refusal ("suite", "run", "tiles")."""

    def __init__(self, folder: str | Path, what: str) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.what = what
        self._held = False

    def _owner(self) -> dict[str, object]:
        try:
            return dict(json.loads(self.path.read_text(encoding="utf-8")))
        except (OSError, ValueError, TypeError):
            return {}

    def acquire(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        }
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = self._owner()
                pid = owner.get("pid")
                same_host = owner.get("host") == me["host"]
                if isinstance(pid, int) and (not same_host or _alive(pid)) and pid != os.getpid():
                    raise InputError(
                        f"{self.folder}: this {self.what} is being written by process {pid} on "
                        f"{owner.get('host')} (since {owner.get('started')}); wait for it to finish "
                        f"or stop it (a lock left by a dead process is taken over: {self.path})"
                    ) from None
                with contextlib.suppress(FileNotFoundError):  # stale: its owner is gone
                    self.path.unlink()
                continue
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(me, f)
            self._held = True
            return
        raise InputError(f"{self.path}: could not take the lock (another process keeps taking it)")

    def release(self) -> None:
        if self._held:
            if self._owner().get("pid") == os.getpid():
                with contextlib.suppress(FileNotFoundError):
                    self.path.unlink()
            self._held = False

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
