"""What one run of the posada pipeline produces besides its Detection: every intermediate
output of the 2D branch and the 3D branch's products, for inspection and the stage figures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada import sfm, stages, terrain3d
from hdabench.methods.contract import Site


@dataclass
class PosadaResult:
    """Every intermediate output, for inspection and the stage figure."""

    image01: NDArray[np.float32]
    usable: bool
    enhanced: NDArray[np.float32]
    labels: NDArray[np.int32]
    grid_interval_px: float
    stats: stages.SuperpixelStats
    cond: stages.Conditionals
    quadtree: stages.Quadtree
    free: NDArray[np.bool_]
    safety: NDArray[np.float32]
    distance_px: NDArray[np.float32]
    candidates: list[stages.SiteCandidate]
    sites: tuple[Site, ...]
    footprint_radius_px: float
    vfde_radius_px: float
    times_s: dict[str, float] = field(default_factory=dict)
    branches: str = "2d"
    terrain: Terrain3D | None = None


@dataclass
class Terrain3D:
    """The 3D branch's products on the scene grid: the cloud, its DEM (m, NaN = not
    reconstructed), footprint slope (deg) and roughness (m), and the 3D safety score
    (0.5 at the lander's limits, NaN where the footprint is not fully reconstructed)."""

    cloud: sfm.Cloud
    dem: NDArray[np.float32]
    slope_deg: NDArray[np.float32]
    roughness_m: NDArray[np.float32]
    score: NDArray[np.float32]
    planes: terrain3d.SitePlanes
    times_s: dict[str, float] = field(default_factory=dict)
