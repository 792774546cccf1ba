"""The worker side of an evaluation: a method loaded once per worker, called once per scene.

:func:`call_method` times one call and turns whatever the method does (an answer, an
exception, ``sys.exit``) into the :class:`SceneOutcome` of its scene; :func:`pickled_result`
makes that picklable for the trip back (the local pool and Dask tasks alike). The pool and
the cluster report a crashed worker and a time-out as outcomes too, so every caller meets
one vocabulary (:data:`OUTCOMES`).
"""

from __future__ import annotations

import pickle
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hdabench.methods.registry import import_for_unpickling, load_method

# a scene's outcome, as the pool and the cluster report it: the method answered, raised,
# took its worker down with it, or ran past the time limit
OUTCOMES = ("ok", "error", "crashed", "timeout")
Status = Literal["ok", "error", "crashed", "timeout"]


@dataclass(frozen=True)
class SceneOutcome:
    """What became of one scene's method call: ``status`` (:data:`OUTCOMES`), ``payload``
    (the method's answer when ``ok``, else the reason, one line) and the seconds it took."""

    status: Status
    payload: Any
    seconds: float

    @property
    def ok(self) -> bool:
        return self.status == "ok"


_WORKER: dict[str, Any] = {}


class MethodJob:
    """A scene's work that is more than one call of the method (the ``landing`` track flies a
    descent and calls it at every decision point): the worker runs ``job.run_with(method)`` in
    place of ``method(scene)``, timed and caught the same way."""

    def run_with(self, method: Any) -> Any:
        """Do the job with the worker's method; return the scene's answer."""
        raise NotImplementedError


def worker_init(spec: str, params: dict[str, Any], blob: bytes | None, threads: int) -> None:
    """Load the method once in a pool worker: by ``spec`` and ``params``, or unpickled from
    ``blob`` (a fitted method); numba gets ``threads`` threads."""
    import numba  # in the worker only: the pool's parent need not load it

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    if blob is not None:
        import_for_unpickling(spec)
    _WORKER["method"] = pickle.loads(blob) if blob is not None else load_method(spec, params).method


def worker_run(scene: Any) -> SceneOutcome:
    """Run the loaded method on one scene (:func:`call_method`)."""
    return call_method(_WORKER["method"], scene)


def call_method(method: Any, scene: Any) -> SceneOutcome:
    """``method(scene)``, timed: ``ok`` with the answer, or ``error`` with the reason."""
    t0 = time.perf_counter()
    try:
        out = scene.run_with(method) if isinstance(scene, MethodJob) else method(scene)
    except BaseException as err:  # its own failure, sys.exit() and KeyboardInterrupt too: per scene
        dt = time.perf_counter() - t0
        tb = traceback.extract_tb(err.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        return SceneOutcome("error", f"method raised {type(err).__name__}: {err}{where}", dt)
    dt = time.perf_counter() - t0
    return SceneOutcome("ok", out, dt)


def pickled_result(result: SceneOutcome) -> bytes:
    """An outcome as bytes; an answer that cannot be pickled becomes an error of its scene
    (used by the local workers and by Dask tasks alike)."""
    try:
        return pickle.dumps(result)
    except Exception as err:  # the answer itself is at fault
        reason = f"method returned an answer that cannot be pickled ({type(err).__name__}: {err})"
        return pickle.dumps(SceneOutcome("error", reason, result.seconds))
