"""Cast shadows on a heightfield: an exact horizon test along the sun azimuth.

A pixel is in shadow when the terrain anywhere between it and the sun, sampled
along the ray towards the sun azimuth every ``step_px`` pixels with bilinear
interpolation, rises above the ray leaving the pixel centre at the sun's
elevation. The ray stops when it climbs above the highest point of the DEM or
leaves the grid (terrain beyond the grid is unknown and taken as not occluding).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from hdabench.util.errors import InputError


@njit(cache=True, parallel=True, fastmath=False)
def _shadow_kernel(z, dcol, drow, rise, zmax, out):  # type: ignore[no-untyped-def]
    rows, cols = z.shape
    for i in prange(rows):
        for j in range(cols):
            h0 = z[i, j]
            t = 1.0
            while True:
                ray = h0 + rise * t
                if ray > zmax:
                    break
                y = i + drow * t
                x = j + dcol * t
                if y < 0.0 or x < 0.0 or y > rows - 1 or x > cols - 1:
                    break
                y0 = int(y)
                x0 = int(x)
                y1 = min(y0 + 1, rows - 1)
                x1 = min(x0 + 1, cols - 1)
                fy = y - y0
                fx = x - x0
                zt = (z[y0, x0] * (1 - fx) + z[y0, x1] * fx) * (1 - fy) + (
                    z[y1, x0] * (1 - fx) + z[y1, x1] * fx
                ) * fy
                if zt > ray + 1e-6:
                    out[i, j] = True
                    break
                t += 1.0


def cast_shadows(
    dem_m: NDArray[np.floating], gsd_m: float, incidence_deg: float, azimuth_deg: float, step_px: float = 0.5
) -> NDArray[np.bool_]:
    """Boolean cast-shadow mask (True = in shadow) for the sun direction given."""
    if not 0.0 <= incidence_deg < 90.0:
        raise InputError(f"sun incidence must be in [0, 90) deg, got {incidence_deg}")
    if not 0 < step_px <= 1:
        raise InputError(f"step_px must be in (0, 1], got {step_px}")
    z = np.ascontiguousarray(dem_m, dtype=np.float64)
    az = math.radians(azimuth_deg)  # scalars through libm: the same bits on every CPU
    elev = math.radians(90.0 - incidence_deg)
    out = np.zeros(z.shape, dtype=np.bool_)
    zmax = float(np.nanmax(z))
    _shadow_kernel(
        z, math.sin(az) * step_px, -math.cos(az) * step_px, math.tan(elev) * gsd_m * step_px, zmax, out
    )
    return out
