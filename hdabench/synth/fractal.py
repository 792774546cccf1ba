"""Fractal base surfaces: fractional Brownian motion by spectral synthesis.

A surface with Hurst exponent H has a power spectrum P(f) ~ f^-(2H + 2) and RMS
height difference growing with baseline L as L^H (Turcotte 1997, "Fractals and
Chaos in Geology and Geophysics", ch. 7). Planetary surfaces are commonly fitted
with H ~ 0.7-0.95 at metre scales (Shepard et al. 2001, JGR 106, 32777).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hdabench.util import fixedmath as fm
from hdabench.util.errors import InputError


def fractal_surface(
    shape: tuple[int, int],
    gsd_m: float,
    rms_slope_deg: float,
    hurst: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """Periodic fBm heights (m), scaled so the pixel-baseline RMS slope is ``rms_slope_deg``.

    The RMS slope is measured with central differences over one pixel (``np.gradient``),
    so it is exact for the returned grid; at a baseline of L pixels it scales as L^(H-1).
    """
    if not 0.0 < hurst < 1.0:
        raise InputError(f"Hurst exponent must be in (0, 1), got {hurst}")
    if not 0.0 <= rms_slope_deg < 90.0:
        raise InputError(f"RMS slope must be in [0, 90) deg, got {rms_slope_deg}")
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.rfftfreq(shape[1])[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    amp = fm.power(f, -(hurst + 1.0))  # the same bits on every CPU (hdabench.util.fixedmath)
    amp[0, 0] = 0.0
    spec = amp * (rng.normal(size=f.shape) + 1j * rng.normal(size=f.shape))
    z = np.fft.irfft2(spec, s=shape)
    if rms_slope_deg == 0.0:
        return np.zeros(shape, np.float32)
    gy, gx = np.gradient(z, gsd_m)
    z *= math.tan(math.radians(rms_slope_deg)) / np.sqrt(np.mean(gx**2 + gy**2))
    return z.astype(np.float32)


def rms_slope_deg(z: NDArray[np.floating], gsd_m: float) -> float:
    """Pixel-baseline RMS slope of a height grid (deg), central differences."""
    gy, gx = np.gradient(np.asarray(z, dtype=np.float64), gsd_m)
    return math.degrees(math.atan(math.sqrt(float(np.mean(gx**2 + gy**2)))))
