"""The one nadir renderer: a DEM to the image a descent camera would take of it.

Used by the synthetic suites (:mod:`hdabench.synth.scene_gen`) and by ``hdabench ingest``
for real DEMs without an ortho image, so both kinds of scene look the same to a method:
a normal albedo of 0.12 (mare-like) with 8 % smooth fractal variation, lunar-Lambert
reflectance with McEwen's (1991) phase function (:mod:`.photometry`), black cast shadows
(:mod:`.shadows`), and a seeded sensor (:mod:`.sensor`: blur, photon and read noise,
12-bit quantisation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hdabench.render.photometry import reflectance
from hdabench.render.sensor import Sensor, expose
from hdabench.synth.fractal import fractal_surface

RENDERER_VERSION = "nadir-1"  # part of what makes a scene: recorded, and in ingest's resume key
MEAN_ALBEDO = 0.12  # normal albedo of mare-like regolith (assumed, typical lunar mare value)
ALBEDO_VARIATION = 0.08  # relative 1-sigma of the smooth albedo field (assumed)


def albedo_map(shape: tuple[int, int], rng: np.random.Generator) -> NDArray[np.float64]:
    """A smooth fractal albedo field of mean ``MEAN_ALBEDO``, clipped to [0.06, 0.2]."""
    a = fractal_surface(shape, 1.0, 45.0, 0.9, rng).astype(np.float64)
    return np.clip(MEAN_ALBEDO * (1.0 + ALBEDO_VARIATION * (a - a.mean()) / max(a.std(), 1e-12)), 0.06, 0.2)


def render_nadir(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    incidence_deg: float,
    azimuth_deg: float,
    shadow: NDArray[np.bool_],
    rng: np.random.Generator,
    sensor: Sensor | None = None,
    photometry: str = "lunar-lambert",
) -> NDArray[np.float32]:
    """Nadir image (float32 in [0, 1]) of ``dem_m`` (m, finite) at ``gsd_m`` m/px under a sun
    at ``incidence_deg`` from vertical and ``azimuth_deg`` clockwise from north, with
    ``shadow`` (True = cast shadow) black; draws the albedo field, then the sensor noise,
    from ``rng``. ``photometry`` is a law of :mod:`.photometry`."""
    albedo = albedo_map(dem_m.shape, rng)
    return render_nadir_albedo(
        dem_m, gsd_m, incidence_deg, azimuth_deg, shadow, albedo, rng, sensor, photometry
    )


def render_nadir_albedo(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    incidence_deg: float,
    azimuth_deg: float,
    shadow: NDArray[np.bool_],
    albedo: NDArray[np.floating],
    rng: np.random.Generator,
    sensor: Sensor | None = None,
    photometry: str = "lunar-lambert",
) -> NDArray[np.float32]:
    """:func:`render_nadir` with a given albedo field (draws only the sensor noise from ``rng``)."""
    radiance = reflectance(dem_m, gsd_m, incidence_deg, azimuth_deg, photometry, albedo)
    radiance[shadow] = 0.0
    return expose(radiance, sensor or Sensor(), rng)
