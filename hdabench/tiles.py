"""Deprecated alias of :mod:`hdabench.datasets.tiles` (the hdabench 0.1 name), kept so that code written
against 0.1 keeps working; import from :mod:`hdabench.datasets.tiles` instead."""

from __future__ import annotations

import warnings

from hdabench.datasets.tile_layers import clip_features as clip_features
from hdabench.datasets.tile_scene import FORMAT as FORMAT
from hdabench.datasets.tile_scene import ROWS_VERSION as ROWS_VERSION
from hdabench.datasets.tiles import FORMATS as FORMATS
from hdabench.datasets.tiles import (
    HAZARD_CLASSES,
    LAYERS,
    Tile,
    TileDataset,
    TileSettings,
    TilesReport,
    hazard_classes,
    write_tiles,
)

__all__ = [
    "HAZARD_CLASSES",
    "LAYERS",
    "Tile",
    "TileDataset",
    "TileSettings",
    "TilesReport",
    "hazard_classes",
    "write_tiles",
]

warnings.warn(
    f"{__name__} is deprecated; import from hdabench.datasets.tiles", DeprecationWarning, stacklevel=2
)
