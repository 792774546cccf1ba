"""The hazard class of every landing centre: why a centre is unsafe (issue 36).

One definition, shared by the training tiles' ``hazard`` layer
(:mod:`hdabench.datasets.tile_layers`) and by the metrics that say which hazards a method
misses (``hda-v2``, :mod:`hdabench.metrics.hda_v2`). An unsafe centre takes the first class
that explains it, in this order:

1. *rock* (1): its footprint reaches a rock (the disc of the rock's diameter) and the
   roughness exceeds the lander's limit;
2. *crater* (2): its footprint reaches inside a crater's rim and slope or roughness exceed
   the limits;
3. *slope* (3): the slope exceeds the limit;
4. *roughness* (4): the roughness exceeds the limit;
5. *shadow* (5): none of the above, so unsafe by the shadow rule (too much of the footprint
   in shadow, for landers that treat shadow as a hazard).

Safe centres are 0 and centres whose truth is invalid 255.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.model.landers import LanderProfile
from hdabench.model.scene import FeatureTable, TruthLayers

HAZARD_CLASSES = {0: "safe", 1: "rock", 2: "crater", 3: "slope", 4: "roughness", 5: "shadow", 255: "invalid"}
HAZARD_NAMES = ("rock", "crater", "slope", "roughness", "shadow")  # the unsafe classes 1..5, in order


def _disc_mask(shape: tuple[int, int], x: NDArray[np.floating], y: NDArray[np.floating],
               r_px: NDArray[np.floating]) -> NDArray[np.bool_]:  # fmt: skip
    """Cells within ``r_px`` (px) of any feature centre (x = column, y = row, px)."""
    mask = np.zeros(shape, np.uint8)
    for cx, cy, r in zip(x, y, r_px, strict=True):
        cv2.circle(mask, (round(float(cx)), round(float(cy))), max(0, round(float(r))), 1, -1)
    return mask.astype(bool)


def hazard_classes(
    truth: TruthLayers, rocks: FeatureTable, craters: FeatureTable, lander: LanderProfile, gsd_m: float
) -> NDArray[np.uint8]:
    """The class of each landing centre (module docstring): uint8 on the truth grid.
    Feature positions are pixels (x column, y row), diameters metres; ``gsd_m`` m/px."""
    r_fp = lander.footprint_diameter_m / 2.0 / gsd_m
    with np.errstate(invalid="ignore"):
        steep = truth.slope_deg > lander.max_slope_deg
        rough = truth.roughness_m > lander.max_roughness_m
    shape = truth.safe.shape
    rock_near = _disc_mask(shape, rocks.x, rocks.y, rocks.diameter_m / 2.0 / gsd_m + r_fp)
    crater_near = _disc_mask(shape, craters.x, craters.y, craters.diameter_m / 2.0 / gsd_m + r_fp)
    out = np.full(shape, 5, np.uint8)
    unsafe = truth.valid & ~truth.safe
    # assigned from the last class to the first, so the first that applies wins
    out[unsafe & rough] = 4
    out[unsafe & steep] = 3
    out[unsafe & crater_near & (steep | rough)] = 2
    out[unsafe & rock_near & rough] = 1
    out[truth.safe] = 0
    out[~truth.valid] = 255
    return out
