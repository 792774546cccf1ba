"""Surface reflectance for a nadir-looking camera.

Directions: the sun is given by its incidence from vertical and its azimuth
clockwise from north (deg). The camera looks straight down, so the emission angle
is the facet tilt and the phase angle equals the solar incidence on flat ground.

* Lambert: I/F = A mu0.
* Lunar-Lambert (McEwen 1991, Icarus 92, 298; McEwen 1996, LPSC 27, 841):
  I/F = A [2 L(alpha) mu0 / (mu0 + mu) + (1 - L(alpha)) mu0] with the phase function
  L(alpha) = 1 - 0.019 alpha + 0.242e-3 alpha^2 - 1.46e-6 alpha^3 (alpha in deg).
* Lommel-Seeliger (the single-scattering limit of radiative transfer; Hapke 2012, sec.
  8.6): I/F = 2 A mu0 / (mu0 + mu), lunar-Lambert with L = 1 at every phase.
* Hapke (:mod:`.hapke`): single-scattering albedo w = w_mean A / 0.12, so that the albedo
  field modulates it as it modulates A in the other laws.

A is the normal albedo: every law but Hapke gives I/F = A at i = e = g = 0.

mu0 = cos(incidence), mu = cos(emission), both on the local facet; facets facing
away from the sun (mu0 <= 0) are black.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from hdabench.render.hapke import HapkeParams, hapke_if
from hdabench.util import fixedla
from hdabench.util import fixedmath as fm
from hdabench.util.errors import InputError

PHOTOMETRY = ("lunar-lambert", "lambert", "lommel-seeliger", "hapke")
MEAN_NORMAL_ALBEDO = 0.12  # the albedo at which a HapkeParams' w applies (hdabench.synth.albedo)


def mcewen_l(phase_deg: float) -> float:
    """McEwen's lunar-Lambert weight L(alpha) for phase angle ``phase_deg``."""
    a = float(phase_deg)
    return 1.0 - 0.019 * a + 0.242e-3 * a**2 - 1.46e-6 * a**3


def sun_vector(incidence_deg: float, azimuth_deg: float) -> NDArray[np.float64]:
    """Unit vector towards the sun in (east, north, up)."""
    i, az = math.radians(incidence_deg), math.radians(azimuth_deg)
    return np.array([math.sin(i) * math.sin(az), math.sin(i) * math.cos(az), math.cos(i)])


def dot3(v: NDArray[np.floating], s: NDArray[np.floating]) -> NDArray[np.float64]:
    """``v @ s`` over the last axis (length 3) as three products summed in order: no BLAS
    kernel, whose fused multiply-adds and summation order depend on the CPU (OpenBLAS picks
    them per core type), so the bits are the same on every machine."""
    v = np.asarray(v, np.float64)
    return np.asarray(v[..., 0] * s[0] + v[..., 1] * s[1] + v[..., 2] * s[2], np.float64)


def surface_normals(dem_m: NDArray[np.floating], gsd_m: float) -> NDArray[np.float64]:
    """Unit normals (rows, cols, 3) in (east, north, up) from central differences."""
    dz_drow, dz_dcol = np.gradient(np.asarray(dem_m, dtype=np.float64), gsd_m)
    # rows grow southwards: dz/dnorth = -dz/drow
    n = np.stack([-dz_dcol, dz_drow, np.ones_like(dz_dcol)], axis=-1)
    return n / fixedla.row_norms(n)


def reflectance(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    incidence_deg: float,
    azimuth_deg: float,
    model: str = "lunar-lambert",
    albedo: NDArray[np.floating] | float = 0.12,
    hapke: HapkeParams | None = None,
) -> NDArray[np.float32]:
    """I/F of every pixel under the sun, viewed from nadir (no cast shadows); ``hapke``: the
    parameters of the ``hapke`` law (default :class:`~hdabench.render.hapke.HapkeParams`)."""
    if model not in PHOTOMETRY:
        raise InputError(f"unknown photometric model {model!r}; use one of {PHOTOMETRY}")
    if not 0.0 <= incidence_deg < 90.0:
        raise InputError(f"sun incidence must be in [0, 90) deg for a lit scene, got {incidence_deg}")
    n = surface_normals(dem_m, gsd_m)
    mu0 = np.clip(dot3(n, sun_vector(incidence_deg, azimuth_deg)), 0.0, None)
    mu = n[..., 2]
    if model == "lambert":
        out = np.asarray(albedo) * mu0
    elif model == "lommel-seeliger":
        out = np.asarray(albedo) * 2.0 * mu0 / (mu0 + mu)
    elif model == "hapke":
        hp = hapke or HapkeParams()
        w = np.clip(hp.w * np.asarray(albedo, np.float64) / MEAN_NORMAL_ALBEDO, 1e-6, 0.99)
        out = hapke_if(mu0, mu, incidence_deg, w, hp)
    else:
        out = lunar_lambert(mu0, mu, incidence_deg, albedo)
    return np.asarray(out, dtype=np.float32)


def lunar_lambert(
    mu0: NDArray[np.floating],
    mu: NDArray[np.floating],
    phase_deg: NDArray[np.floating] | float,
    albedo: NDArray[np.floating] | float,
) -> NDArray[np.float64]:
    """Lunar-Lambert I/F (McEwen 1991) from the cosines of incidence ``mu0`` (clipped at 0) and
    emission ``mu`` on the facet, and the phase angle (deg; a scalar or one per pixel)."""
    a = np.asarray(phase_deg, dtype=np.float64)
    # fixedmath: an array's a**3 would be numpy's CPU-dispatched power
    lw = 1.0 - 0.019 * a + 0.242e-3 * a**2 - 1.46e-6 * fm.power(a, 3.0) if a.ndim else mcewen_l(float(a))
    return np.asarray(np.asarray(albedo) * (2.0 * lw * mu0 / (mu0 + mu) + (1.0 - lw) * mu0), dtype=np.float64)
