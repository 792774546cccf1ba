"""Deprecated 0.1 module paths that keep working (issue 35).

hdabench 0.1 had flat modules (``hdabench.scene_io``, ``hdabench.registry``, ...); 0.2 moved
their contents into wings. Scripts written against 0.1 still import the old paths, so each
old path is a small module whose attributes are looked up, on first use, in the modules its
names moved to (PEP 562 module ``__getattr__``), with a ``DeprecationWarning`` on import that
names the new home. The old module names and where each went are read from 0.1's tree
(commit 0eab3ed^) and checked by ``tests/test_compat_0_1.py``.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from typing import Any


def moved_module(old: str, new: str, *also: str) -> Callable[[str], Any]:
    """Warn that ``old`` is deprecated (use ``new``) and return its module ``__getattr__``:
    a name is looked up in ``new``, then in each of ``also``, in order."""
    warnings.warn(
        f"{old} is deprecated (hdabench 0.1's path); import from {new}", DeprecationWarning, stacklevel=3
    )
    homes = (new, *also)

    def __getattr__(name: str) -> Any:  # noqa: N807 (the module hook's own name)
        if name.startswith("__"):
            raise AttributeError(name)
        for home in homes:
            module = importlib.import_module(home)
            if hasattr(module, name):
                return getattr(module, name)
        raise AttributeError(f"module {old!r} (deprecated, now {new}) has no attribute {name!r}")

    return __getattr__
