"""Where hdabench keeps its data: ``$HDABENCH_DATA``, else the user cache dir."""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs


def data_dir() -> Path:
    """The data directory (not created)."""
    env = os.environ.get("HDABENCH_DATA")
    return Path(env) if env else Path(platformdirs.user_cache_dir("hdabench"))


def suite_dir(name: str) -> Path:
    """Default folder of a built suite."""
    return data_dir() / "suites" / name
