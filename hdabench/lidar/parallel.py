"""The parallel flash-lidar model (version ``lidar-1``): a noisy DEM on the scene grid.

The lidar looks at the landing area from ``altitude_m`` along a line of sight
``off_nadir_deg`` off nadir, from the sun's side (azimuth of the sun: the approach flies
down-sun, as landers do to see the terrain lit). It samples the terrain at posts spaced
``altitude_m x ifov_mrad`` on the ground (the detector array is scanned over the area;
``ifov_mrad`` 0 = the scene grid's own posts) and measures each post's height with
Gaussian range noise (``range_sigma_m`` along the line of sight, so cos(off-nadir) of it
vertically). Posts the terrain hides from the line of sight (occlusion gaps, found by the
cast-shadow test along the view direction) and a random ``dropout_fraction`` of beams
return nothing. The posts are gridded back onto the scene grid bilinearly; a cell next to
a post without return is NaN. Noise and dropouts are seeded per scene.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.lidar.profile import MODEL_VERSIONS, LidarProfile
from hdabench.render.shadows import cast_shadows

VERSION = MODEL_VERSIONS["parallel"]


def parallel_dem(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    profile: LidarProfile,
    view_azimuth_deg: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """The parallel model's lidar DEM of the truth ``dem_m`` (m, NaN = no data) on the same
    grid (module docstring)."""
    z = np.asarray(dem_m, np.float64)
    h, w = z.shape
    hidden = ~np.isfinite(z)
    if profile.off_nadir_deg > 0:
        filled = np.where(hidden, np.nanmedian(z) if (~hidden).any() else 0.0, z)
        hidden = hidden | cast_shadows(filled, gsd_m, profile.off_nadir_deg, view_azimuth_deg)
    step = max(1.0, profile.post_spacing_m / gsd_m)  # posts finer than the grid (or 0): one per cell
    # posts at fractional grid positions (rows, cols), spaced step cells
    pr = np.arange(0.0, h - 1 + 1e-9, step)
    pc = np.arange(0.0, w - 1 + 1e-9, step)
    mr, mc = np.meshgrid(pr.astype(np.float32), pc.astype(np.float32), indexing="ij")
    zf = np.where(np.isfinite(z), z, 0.0).astype(np.float32)
    post = cv2.remap(zf, mc, mr, cv2.INTER_LINEAR).astype(np.float64)
    bad = cv2.remap(hidden.astype(np.float32), mc, mr, cv2.INTER_LINEAR) > 0
    sigma_z = profile.range_sigma_m * math.cos(math.radians(profile.off_nadir_deg))
    if sigma_z > 0:
        post = post + rng.normal(0.0, sigma_z, post.shape)
    if profile.dropout_fraction > 0:
        bad |= rng.random(post.shape) < profile.dropout_fraction
    post[bad] = np.nan
    if step == 1.0 and post.shape == z.shape:
        return post.astype(np.float32)
    # back to the grid: bilinear between posts (NaN where a neighbouring post is missing)
    gr = (np.arange(h) / step).astype(np.float32)
    gc = (np.arange(w) / step).astype(np.float32)
    gm_r, gm_c = np.meshgrid(gr, gc, indexing="ij")
    out = cv2.remap(post.astype(np.float32), gm_c, gm_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(out, np.float32)
