"""A simple seeded camera sensor: exposure, photon and read noise, blur, quantisation.

Radiance factor I/F is converted to electrons with ``full_well_e`` at
``exposure_if`` (the I/F that fills the well), photon noise is Poisson, read noise
Gaussian (``read_noise_e``, 1 sigma), an optional Gaussian blur (``blur_px``, PSF
sigma) is applied before noise, and the signal is quantised to ``bits`` and
returned as float32 DN / (2^bits - 1) in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from hdabench.util.errors import InputError


@dataclass(frozen=True)
class Sensor:
    """Sensor parameters (defaults: a 12-bit descent camera)."""

    full_well_e: float = 20000.0
    exposure_if: float = 0.25
    read_noise_e: float = 20.0
    blur_px: float = 0.5
    bits: int = 12

    def __post_init__(self) -> None:
        if self.full_well_e <= 0 or self.exposure_if <= 0 or self.read_noise_e < 0 or self.blur_px < 0:
            raise InputError("sensor parameters must be positive (read noise and blur may be 0)")
        if not 1 <= self.bits <= 16:
            raise InputError(f"sensor bit depth must be 1..16, got {self.bits}")


def expose(
    radiance_if: NDArray[np.floating], sensor: Sensor, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Simulate one exposure of an I/F image; deterministic for a given ``rng`` state."""
    x = np.asarray(radiance_if, dtype=np.float64)
    if sensor.blur_px > 0:
        x = gaussian_filter(x, sensor.blur_px, mode="nearest")
    electrons = np.clip(x, 0.0, None) / sensor.exposure_if * sensor.full_well_e
    signal = rng.poisson(electrons).astype(np.float64) + rng.normal(0.0, sensor.read_noise_e, x.shape)
    levels = 2**sensor.bits - 1
    dn = np.clip(np.rint(signal / sensor.full_well_e * levels), 0, levels)
    return (dn / levels).astype(np.float32)
