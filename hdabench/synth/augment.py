"""Augmenting a real DEM with the hazards it is too coarse to resolve.

A stereo or laser DEM with post spacing g shows a crater or rock only when it spans
several posts (about 3-5 for HiRISE and LROC NAC stereo DTMs; Kirk et al. 2008, JGR 113,
E00A24). After the DEM has been upsampled to a finer target GSD, the craters and rocks
smaller than ``resolved_posts`` x g are missing: they are drawn from the synthetic
generator's size-frequency models (craters: Neukum et al. 2001 production capped by
Trask's equilibrium; rocks: Golombek & Rapp 1997, see :mod:`hdabench.synth.craters` and
:mod:`hdabench.synth.rocks`) and stamped onto the DEM, and every one is returned as a
label, as the seed thesis' synthetic data did for hazards below its 30 cm limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdabench.synth.rocks import MIN_ROCK_PX
from hdabench.synth.terrain import Terrain, TerrainClass, _Features, add_craters, add_rocks
from hdabench.util.errors import InputError

RESOLVED_POSTS = 5.0


@dataclass(frozen=True)
class AugmentRange:
    """The diameter ranges (m) of the features added to a DEM."""

    crater_d_m: tuple[float, float] | None
    rock_d_m: tuple[float, float] | None


def augment_ranges(
    tc: TerrainClass, source_gsd_m: float, gsd_m: float, resolved_posts: float = RESOLVED_POSTS
) -> AugmentRange:
    """Which craters and rocks a DEM of ``source_gsd_m`` posts lacks at ``gsd_m`` pixels:
    those below ``resolved_posts`` x source_gsd_m, down to the smallest the target grid
    shows (the class' crater d_min, rocks of MIN_ROCK_PX pixels)."""
    if not 0 < gsd_m <= source_gsd_m:
        raise InputError(
            f"augmenting needs a target GSD finer than the DEM's ({source_gsd_m:g} m), got {gsd_m:g} m"
        )
    limit = resolved_posts * source_gsd_m
    c_lo, c_hi = max(tc.craters.d_min_m, 2.0 * gsd_m), min(tc.craters.d_max_m, limit)
    r_lo, r_hi = MIN_ROCK_PX * gsd_m, min(tc.rock_d_max_m, limit)
    return AugmentRange(
        (c_lo, c_hi) if c_lo < c_hi else None, (r_lo, r_hi) if r_lo < r_hi and tc.rock_k > 0 else None
    )


def augment_dem(
    dem_m: NDArray[np.floating], gsd_m: float, source_gsd_m: float, tc: TerrainClass,
    rng: np.random.Generator, resolved_posts: float = RESOLVED_POSTS,
) -> tuple[Terrain, AugmentRange]:  # fmt: skip
    """Add the sub-resolution craters and rocks of ``tc`` to ``dem_m`` (already on the
    ``gsd_m`` grid; NaN = no data, kept). Returns the new DEM with the added features as
    labels (pixel x = column, y = row) and the diameter ranges used."""
    rng_ = augment_ranges(tc, source_gsd_m, gsd_m, resolved_posts)
    valid = np.isfinite(dem_m)
    fill = float(np.nanmedian(dem_m)) if valid.any() else 0.0
    z = np.where(valid, dem_m, fill).astype(np.float32)
    craters, rocks = _Features(), _Features()
    if rng_.crater_d_m is not None:
        add_craters(z, tc.craters, *rng_.crater_d_m, gsd_m, rng, craters)
    if rng_.rock_d_m is not None:
        add_rocks(z, tc, *rng_.rock_d_m, gsd_m, rng, rocks)
    z[~valid] = np.nan
    return Terrain(z, craters.table(), rocks.table()), rng_
