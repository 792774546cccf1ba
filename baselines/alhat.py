"""``alhat``: lidar hazard detection in the way of NASA's ALHAT (Johnson et al. 2002; Epp et
al. 2013), on the ``lidar`` track.

On the measured DEM (``SceneInput.lidar_dem_m``) it computes, for every landing centre, the
lander's footprint slope and roughness with the benchmark's own truth kernels (the
``pads-v2`` definition by default: the legs' contact plane and the clearance under the
body), and calls a centre safe where both are within the lander's limits less a margin for
the sensor noise: ``margin_sigmas`` x ``noise_sigma_m`` on roughness, and the slope that
noise of that size across the footprint makes (atan(margin x sigma / footprint radius)).
Cells without a return make every footprint over them unsafe. The measured DEM is first
low-passed (a Gaussian of ``smooth_m``, as ALHAT filtered its lidar DEMs before hazard
detection), which leaves ``noise_sigma_m / (2 sqrt(pi) smooth_m / gsd)`` of the noise; the
margin is taken on that. Sites: the aim points with
the highest P(safe landing) under the lander's dispersion on that safe map, ties to the
one farthest from the nearest hazard, at least 3 dispersion sigmas apart.

With ``noise_sigma_m = 0`` on a noise-free DEM its safety map is the truth's geometric part
(test); a lidar does not see shadow, so for landers that treat shadow as a hazard (Nova-C)
the truth's shadow criterion is the one thing it cannot know.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt

from hdabench.methods.contract import Detection
from hdabench.methods.sites import best_score_sites
from hdabench.model.landers import get_lander
from hdabench.model.scene import SceneInput
from hdabench.truth import compute_truth
from hdabench.truth.dispersion import p_safe_map
from hdabench.util.errors import InputError


def smooth(dem: np.ndarray, sigma_px: float, noise_sigma_m: float) -> tuple[np.ndarray, float]:
    """The DEM low-passed by a NaN-aware Gaussian of ``sigma_px`` (normalised convolution),
    single missing posts (beam dropouts) filled from the posts around them (where at least
    half the kernel's weight has data; wider gaps, such as occlusion shadows, stay NaN), and
    the noise left of white ``noise_sigma_m`` per post: the Gaussian averages about
    4 pi sigma^2 posts, so sigma_noise / (2 sqrt(pi) sigma_px)."""
    import cv2

    ok = np.isfinite(dem)
    if ok.all() and sigma_px <= 0:
        return dem, noise_sigma_m
    s = max(sigma_px, 1.0)
    w = cv2.GaussianBlur(ok.astype(np.float32), (0, 0), s)
    v = cv2.GaussianBlur(np.where(ok, dem, 0.0).astype(np.float32), (0, 0), s)
    est = v / np.maximum(w, 1e-6)
    if sigma_px > 0:
        out = np.where(ok | (w >= 0.5), est, np.nan)
    else:
        out = np.where(ok, dem, np.where(w >= 0.5, est, np.nan))
    left = noise_sigma_m / max(1.0, 2.0 * math.sqrt(math.pi) * sigma_px) if sigma_px > 0 else noise_sigma_m
    return out.astype(np.float32), left


class Alhat:
    """ALHAT-style hazard detection on the lidar DEM."""

    version = "1"

    def __init__(
        self,
        definition: str = "pads-v2",
        margin_sigmas: float = 2.0,
        noise_sigma_m: float = 0.05,
        smooth_m: float = 0.2,
    ) -> None:
        if not (
            math.isfinite(margin_sigmas)
            and margin_sigmas >= 0
            and math.isfinite(noise_sigma_m)
            and noise_sigma_m >= 0
        ):
            raise InputError("alhat: margin_sigmas and noise_sigma_m must be finite and >= 0")
        self.definition = str(definition)
        self.margin_sigmas = float(margin_sigmas)
        self.noise_sigma_m = float(noise_sigma_m)
        if not (math.isfinite(smooth_m) and smooth_m >= 0):
            raise InputError("alhat: smooth_m must be finite and >= 0")
        self.smooth_m = float(smooth_m)
        self.params: dict[str, Any] = {
            "definition": self.definition,
            "margin_sigmas": self.margin_sigmas,
            "noise_sigma_m": self.noise_sigma_m,
            "smooth_m": self.smooth_m,
        }

    def __call__(self, scene: SceneInput) -> Detection:
        if scene.lidar_dem_m is None:
            raise InputError(f"alhat needs a lidar DEM: evaluate scene {scene.id} with --track lidar")
        lander = get_lander(scene.lander)
        dem, sigma = smooth(scene.lidar_dem_m, self.smooth_m / scene.gsd_m, self.noise_sigma_m)
        margin = self.margin_sigmas * sigma
        tm = compute_truth(dem, scene.gsd_m, lander, self.definition)
        slope_margin = math.degrees(math.atan2(margin, lander.footprint_diameter_m / 2.0))
        with np.errstate(invalid="ignore"):
            safe = (
                tm.valid
                & (tm.slope_deg <= lander.max_slope_deg - slope_margin)
                & (tm.roughness_m <= lander.max_roughness_m - margin)
            )
        p = p_safe_map(safe, scene.gsd_m, lander.dispersion_sigma_m)
        dist = distance_transform_edt(safe) * scene.gsd_m
        score = np.where(safe, p + 1e-6 * dist, -np.inf)
        sep = 3 * lander.dispersion_sigma_m / scene.gsd_m
        return Detection(safety=safe.astype(np.float32), sites=best_score_sites(score, 5, sep))
