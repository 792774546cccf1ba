"""Deprecated alias of :mod:`hdabench.model.scene` (the hdabench 0.1 name), kept so that code written
against 0.1 keeps working; import from :mod:`hdabench.model.scene` instead."""

from __future__ import annotations

import warnings

from hdabench.model.scene import (
    LAYER_NAMES,
    BoolMap,
    DescentFrame,
    FeatureTable,
    FloatMap,
    FramePose,
    Provenance,
    Scene,
    SceneInput,
    Sun,
    TruthLayers,
)

__all__ = [
    "LAYER_NAMES",
    "BoolMap",
    "DescentFrame",
    "FeatureTable",
    "FloatMap",
    "FramePose",
    "Provenance",
    "Scene",
    "SceneInput",
    "Sun",
    "TruthLayers",
]

warnings.warn(f"{__name__} is deprecated; import from hdabench.model.scene", DeprecationWarning, stacklevel=2)
