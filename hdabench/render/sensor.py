"""A simple seeded camera sensor: exposure, photon and read noise, blur, quantisation.

Radiance factor I/F is converted to electrons with ``full_well_e`` at
``exposure_if`` (the I/F that fills the well), photon noise is Poisson, read noise
Gaussian (``read_noise_e``, 1 sigma), an optional Gaussian blur (``blur_px``, PSF
sigma) is applied before noise, and the signal is quantised to ``bits`` and
returned as float32 DN / (2^bits - 1) in [0, 1].

Options that the v1 suites leave off (their defaults change nothing):

* ``defocus_px``: a defocused lens, a uniform disk PSF of that radius (geometric optics:
  a point out of focus images to the blur circle of the lens aperture), after the Gaussian;
* ``stray_light_if``: veiling glare, light scattered inside the optics, added as I/F before
  the exposure: ``stray_light_if`` at the image centre, rising linearly to twice that at
  the edge towards ``stray_azimuth_deg`` (clockwise from the image's up) and falling to
  zero at the opposite edge (a bright source off the field, as the sunlit limb);
* ``auto_exposure_fill``: an auto-exposing camera; when > 0, ``exposure_if`` is replaced by
  the 99th percentile of the scene's I/F divided by this fill fraction of the well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import convolve

from hdabench.util.errors import InputError
from hdabench.util.fixedfilters import gaussian_filter
from hdabench.util.plain import plain_numbers


@dataclass(frozen=True)
class Sensor:
    """Sensor parameters (defaults: a 12-bit descent camera)."""

    full_well_e: float = 20000.0
    exposure_if: float = 0.25
    read_noise_e: float = 20.0
    blur_px: float = 0.5
    bits: int = 12
    defocus_px: float = 0.0
    stray_light_if: float = 0.0
    stray_azimuth_deg: float = 0.0
    auto_exposure_fill: float = 0.0

    def __post_init__(self) -> None:
        if self.full_well_e <= 0 or self.exposure_if <= 0 or self.read_noise_e < 0 or self.blur_px < 0:
            raise InputError("sensor parameters must be positive (read noise and blur may be 0)")
        if not 1 <= self.bits <= 16:
            raise InputError(f"sensor bit depth must be 1..16, got {self.bits}")
        if self.defocus_px < 0 or self.stray_light_if < 0 or not 0 <= self.auto_exposure_fill <= 1:
            raise InputError("sensor defocus and stray light must be >= 0, the exposure fill in [0, 1]")

    def params(self) -> dict[str, float]:
        """The parameters as plain data (a scene's provenance records them)."""
        return plain_numbers(self)


def disk_kernel(radius_px: float) -> NDArray[np.float64]:
    """A uniform disk PSF of ``radius_px`` (area-weighted on a 4x supersampled grid), sum 1."""
    reach = int(np.ceil(radius_px))
    sub = (np.arange(-reach * 4, reach * 4 + 4) + 0.5) / 4.0 - 0.5
    yy, xx = np.meshgrid(sub, sub, indexing="ij")
    inside = (xx**2 + yy**2 <= radius_px**2).astype(np.float64)
    k = inside.reshape(2 * reach + 1, 4, 2 * reach + 1, 4).sum(axis=(1, 3))
    return k / k.sum()


def stray_light(shape: tuple[int, int], level_if: float, azimuth_deg: float) -> NDArray[np.float64]:
    """The veiling glare field of :class:`Sensor` (module docstring), I/F."""
    rows, cols = shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    u = (xx - (cols - 1) / 2.0) / max(cols / 2.0, 1.0)
    v = -(yy - (rows - 1) / 2.0) / max(rows / 2.0, 1.0)
    a = math.radians(azimuth_deg)
    return np.asarray(level_if * (1.0 + u * math.sin(a) + v * math.cos(a)), np.float64).clip(0.0, None)


def expose(
    radiance_if: NDArray[np.floating], sensor: Sensor, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Simulate one exposure of an I/F image; deterministic for a given ``rng`` state."""
    x = np.asarray(radiance_if, dtype=np.float64)
    if sensor.blur_px > 0:
        x = gaussian_filter(x, sensor.blur_px, mode="nearest")
    if sensor.defocus_px > 0:
        x = convolve(x, disk_kernel(sensor.defocus_px), mode="nearest")
    if sensor.stray_light_if > 0:
        x = x + stray_light(x.shape, sensor.stray_light_if, sensor.stray_azimuth_deg)
    exposure_if = sensor.exposure_if
    if sensor.auto_exposure_fill > 0:
        exposure_if = max(float(np.percentile(x, 99.0)), 1e-6) / sensor.auto_exposure_fill
    electrons = np.clip(x, 0.0, None) / exposure_if * sensor.full_well_e
    signal = rng.poisson(electrons).astype(np.float64) + rng.normal(0.0, sensor.read_noise_e, x.shape)
    levels = 2**sensor.bits - 1
    dn = np.clip(np.rint(signal / sensor.full_well_e * levels), 0, levels)
    return (dn / levels).astype(np.float32)
