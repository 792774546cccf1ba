"""``shadow``: the simplest classical HDA method.

Dark pixels (below ``dark_fraction`` x the image median) are taken as shadow, i.e.
unobservable terrain or the far side of rocks and crater walls; the hazard map is
that mask grown by the lander's footprint radius (a centre is unsafe if any dark
pixel lies under the lander) plus the grid border the footprint would leave. Sites
are the centres (farthest-from-hazard points) of the five largest remaining safe
regions.
"""

from __future__ import annotations

import cv2
import numpy as np

from hdabench.methods.contract import Detection
from hdabench.methods.sites import region_centre_sites
from hdabench.model.landers import get_lander
from hdabench.model.scene import SceneInput
from hdabench.truth.footprint import disk_mask


class ShadowBaseline:
    """Dark-pixel threshold + footprint erosion + largest safe regions."""

    version = "1"

    def __init__(self, dark_fraction: float = 0.35) -> None:
        if not 0.0 < dark_fraction < 1.0:
            from hdabench.util.errors import InputError

            raise InputError(f"dark_fraction must be in (0, 1), got {dark_fraction}")
        self.dark_fraction = float(dark_fraction)
        self.params = {"dark_fraction": self.dark_fraction}

    def __call__(self, scene: SceneInput) -> Detection:
        img = np.asarray(scene.image, dtype=np.float32)
        median = float(np.median(img))
        dark = (img < self.dark_fraction * median) if median > 0 else np.ones(img.shape, bool)
        lander = get_lander(scene.lander)
        radius_px = lander.footprint_diameter_m / 2 / scene.gsd_m
        hazard = cv2.dilate(dark.astype(np.uint8), disk_mask(radius_px)) > 0
        r = int(np.floor(radius_px))
        hazard[:r] = hazard[-r:] = True
        hazard[:, :r] = hazard[:, -r:] = True
        safe = ~hazard
        return Detection(safety=safe.astype(np.float32), sites=region_centre_sites(safe, 5))
