"""The one entry point of the lidar simulation: the DEM a lidar profile sees, by its model.

The ``lidar`` track hands a method this DEM instead of the truth; the harness calls
:func:`simulate_dem` with :func:`scene_seed`, so every run sees the same noise.
"""

from __future__ import annotations

import hashlib

import numpy as np
from numpy.typing import NDArray

from hdabench.lidar.parallel import parallel_dem
from hdabench.lidar.perspective import cast_dem
from hdabench.lidar.profile import LidarProfile

# the seed's key: lidar-1 for every model, so the noise of runs made before there were two stays
_SEED_KEY = "lidar-1"


def scene_seed(scene_id: str, profile: LidarProfile) -> int:
    """The seed of a scene's lidar noise: fixed by the scene id and profile name."""
    return int.from_bytes(
        hashlib.sha256(f"{_SEED_KEY}:{profile.name}:{scene_id}".encode()).digest()[:8], "little"
    )


def simulate_dem(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    profile: LidarProfile,
    view_azimuth_deg: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """The lidar DEM of the truth ``dem_m`` (m, NaN = no data) on the same grid, by the
    profile's model (:mod:`.parallel` or :mod:`.perspective`)."""
    if profile.model == "perspective":
        return cast_dem(dem_m, gsd_m, profile, view_azimuth_deg, rng)
    return parallel_dem(dem_m, gsd_m, profile, view_azimuth_deg, rng)
