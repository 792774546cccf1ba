"""The one sha256 of hdabench: of a file (streamed) and of bytes. Suites, scenes, layers,
models, method sources and source products are all identified by it."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes, read in 1 MiB blocks (a 100 Mpx layer never in memory)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def settings_signature(settings: Any) -> str:
    """Short (16 hex) sha256 of a settings dataclass: its fields as sorted JSON. The signature
    a metric group's settings carry into every result (``run.json``)."""
    return hashlib.sha256(json.dumps(asdict(settings), sort_keys=True).encode()).hexdigest()[:16]
