"""What a method author imports: the method contract, site helpers and the input type.

>>> from hdabench.methods import Detection, SceneInput, region_centre_sites

The registry that finds methods by name is :mod:`hdabench.methods.registry`.
"""

from __future__ import annotations

from hdabench.methods.contract import (
    MAX_SITES,
    Detection,
    Method,
    MethodOutputError,
    Site,
    validate_detection,
)
from hdabench.methods.sites import best_score_sites, region_centre_sites
from hdabench.model.scene import Scene, SceneInput

__all__ = [
    "MAX_SITES",
    "Detection",
    "Method",
    "MethodOutputError",
    "Scene",
    "SceneInput",
    "Site",
    "best_score_sites",
    "region_centre_sites",
    "validate_detection",
]
