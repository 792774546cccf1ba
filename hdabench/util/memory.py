"""Giving freed memory back to the system between tiles.

A tile's truth allocates a few hundred MB of short-lived arrays. glibc's allocator raises
its mmap threshold after such blocks are freed, so later ones of the same size come from
the heap and stay mapped when freed: the resident size of a long ingest creeps up with
the number of tiles, although nothing is kept. ``malloc_trim(0)`` returns the free heap
pages; it is a no-op elsewhere than glibc.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache
from typing import Any


@lru_cache(maxsize=1)
def _libc() -> Any:
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        lib = ctypes.CDLL(name)
        return lib if hasattr(lib, "malloc_trim") else None
    except OSError:
        return None


def release_freed_memory() -> None:
    """Return freed heap memory to the system (glibc ``malloc_trim``), where available."""
    lib = _libc()
    if lib is not None:
        lib.malloc_trim(0)
