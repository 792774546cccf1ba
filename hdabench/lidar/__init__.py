"""Lidar sensors: profiles, the parallel and perspective models, one simulate().

hdabench 0.1's ``hdabench.lidar`` was one module; its names stay importable from the package
(``VERSION`` is the parallel model's, as 0.1's was), loaded from their modules on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_OLD_NAMES = {
    "MODELS": "profile", "LidarProfile": "profile", "lidar_profiles": "profile", "get_lidar": "profile",
    "scene_seed": "simulate", "simulate_dem": "simulate", "VERSION": "parallel",
}  # fmt: skip


def __getattr__(name: str) -> Any:
    if name in _OLD_NAMES:
        return getattr(importlib.import_module(f"hdabench.lidar.{_OLD_NAMES[name]}"), name)
    raise AttributeError(f"module 'hdabench.lidar' has no attribute {name!r}")
