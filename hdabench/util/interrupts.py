"""SIGINT and SIGTERM that are never lost.

Python runs a signal handler in the main thread between two bytecodes, wherever that is,
and the exception the handler raises can be swallowed there: inside a ctypes callback
(llvmlite's object-cache hook while numba loads a kernel: "Exception ignored on calling
ctypes callback function ... KeyboardInterrupt") or a C extension's module init (pybind11
turns it into ``ImportError: initialization failed``). A Ctrl-C at that moment did nothing,
and the run went on waiting for its workers. So the handler records the signal before it
raises, and the long loops call :func:`check`, which raises it again where it was lost;
``hdabench.cli.main`` reads :func:`pending` to tell an exception the signal caused.
"""

from __future__ import annotations

import signal
from types import FrameType

_PENDING: list[int] = []  # signals received since reset(), in order


class Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt is for SIGINT."""


def on_signal(signum: int, frame: FrameType | None) -> None:
    """The handler of SIGINT and SIGTERM: record, then raise KeyboardInterrupt / Terminated."""
    _PENDING.append(signum)
    raise _exception(signum)


def _exception(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else Terminated()


def pending() -> int | None:
    """The first signal received since :func:`reset`, or None."""
    return _PENDING[0] if _PENDING else None


def check() -> None:
    """Raise the signal received (KeyboardInterrupt or Terminated) if there is one: where
    its first raise was swallowed, the next call raises it."""
    if _PENDING:
        raise _exception(_PENDING[0])


def reset() -> None:
    """Forget the signals received (a new command starts)."""
    _PENDING.clear()
