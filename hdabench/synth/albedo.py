"""The albedo of synthetic and albedo-less scenes: a smooth fractal field, and the nadir
image rendered with it (:func:`render_nadir`), which synthetic suites and ``hdabench ingest``
of a DEM without an ortho image share, so both kinds of scene look the same to a method."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hdabench.render.nadir import render_nadir_albedo
from hdabench.render.sensor import Sensor
from hdabench.synth.fractal import fractal_surface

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
