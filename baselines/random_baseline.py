"""``random``: seeded random safety and sites, the floor every method must beat."""

from __future__ import annotations

import hashlib

import numpy as np

from hdabench.methods.contract import Detection, Site
from hdabench.model.scene import SceneInput


class RandomBaseline:
    """Uniform random safety in [0, 1] and five uniformly random sites."""

    version = "1"

    def __init__(self, seed: int = 0) -> None:
        self.seed = int(seed)
        self.params = {"seed": self.seed}

    def __call__(self, scene: SceneInput) -> Detection:
        # per-scene stream from (seed, scene id): results do not depend on scene order
        key = int.from_bytes(hashlib.sha256(f"{self.seed}:{scene.id}".encode()).digest()[:8], "little")
        rng = np.random.default_rng(key)
        rows, cols = scene.shape
        safety = rng.random((rows, cols), dtype=np.float32)
        sites = tuple(
            Site(float(rng.integers(rows)), float(rng.integers(cols)), float(rng.random())) for _ in range(5)
        )
        return Detection(safety=safety, sites=sites)
