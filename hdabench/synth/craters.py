"""Craters: size-frequency distributions and fresh/degraded simple-crater morphology.

Size-frequency distribution (cumulative number N(>=D) per unit area):

* D >= 10 m: the lunar production function of Neukum, Ivanov & Hartmann (2001, Space
  Sci. Rev. 96, 55-86, Table 1 coefficients, valid 0.01-300 km):
  log10 N(>=D) = sum_n a_n (log10 D_km)^n per km^2 for a 1 Gyr surface, scaled to
  another age by their chronology N(1 km) = 5.44e-14 (exp(6.93 t) - 1) + 10^a0 t
  (t in Gyr; the linear term written as 10^a0 for consistency with a0).
* Mars (``body="mars"``), D >= 15 m: the Martian production function of Ivanov (2001,
  Space Sci. Rev. 96, 87-104; coefficients valid 15 m - 362 km) with the Martian
  chronology of Hartmann & Neukum (2001, Space Sci. Rev. 96, 165-194):
  N(1 km) = 2.68e-14 (exp(6.93 t) - 1) + 4.13e-4 t per km^2.
* D < 10 m (15 m on Mars; and as a cap above): the empirical equilibrium of small lunar
  craters (Trask 1966, Ranger VIII/IX; as quoted by Melosh 1989, "Impact Cratering",
  sec. 10.4): N(>=D) = 10^-1.1 D^-2 per m^2 with D in metres, times a fraction
  ``equilibrium_fraction`` (1 = equilibrium).

Morphology of a fresh simple crater after Pike (1977, Proc. Lunar Sci. Conf. 8,
3427-3436; fresh lunar craters, D and lengths in km): depth d = 0.196 D^1.010 and rim
height h = 0.036 D^1.014. The profile is a flat floor of diameter ``floor_frac`` D,
a parabolic wall up to the rim crest at D/2, and an ejecta flank decaying as
h (r / R)^-3 (McGetchin et al. 1973, EPSL 20, 226), tapered smoothly to 0 at r = 3 R. Degradation is linear
topographic diffusion of the crater's own relief (Soderblom 1970; Fassett & Thomson
2014, JGR 119, 2255): since diffusion is linear, diffusing each crater's stamp with a
Gaussian of sigma = sqrt(2 kappa t) equals diffusing the whole surface.

Two alternatives, for the suites that vary their craters (synth-moon-v2, :class:`CraterShapes`):

* a fresh depth/diameter ratio other than Pike's: small fresh lunar craters are shallower
  than Pike's larger ones, d/D of about 0.11-0.17 below a few hundred metres (Stopar et al.
  2017, Icarus 298, 34-48); a scene draws one d/D for its craters, the rim height stays Pike's;
* a regolith of thickness t over a stronger substrate: a crater whose bowl would reach below
  t gets a flat floor at depth t (the flat-bottomed craters of Quaide & Oberbeck 1968, JGR 73,
  5247, which form from D/t of about 4; mare regolith is about 4-5 m thick, highland about
  10 m, McKay et al. 1991, Lunar Sourcebook ch. 7). On the wall -d + (d + h) w^2 the floor
  meets the wall at w = sqrt((d - t) / (d + h)), i.e. r / R = f + (1 - f) w.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.util import fixedmath as fm
from hdabench.util.errors import InputError
from hdabench.util.fixedfilters import gaussian_filter
from hdabench.util.plain import plain_numbers

NPF_MOON = (
    -3.0876, -3.557528, 0.781027, 1.021521, -0.156012, -0.444058,
    0.019977, 0.086850, -0.005874, -0.006809, 8.25e-4, 5.54e-5,
)  # fmt: skip
PF_MARS = (
    -3.384, -3.197, 1.257, 0.7915, -0.4861, -0.3630,
    0.1016, 6.756e-2, -1.181e-2, -4.753e-3, 6.233e-4, 5.805e-5,
)  # fmt: skip
NPF_MIN_D_M = 10.0
NPF_MAX_D_M = 300e3
TRASK_LOG10_C = -1.1


@dataclass(frozen=True)
class ProductionFunction:
    """A body's crater production function: log10 N(>=D km) per km^2 at 1 Gyr as a
    polynomial in log10 D km, its valid diameters (m), and the chronology
    N(1 km, t) = c_exp (exp(6.93 t) - 1) + c_lin t per km^2 (t in Gyr)."""

    coefficients: tuple[float, ...]
    d_min_m: float
    d_max_m: float
    c_exp: float
    c_lin: float
    source: str


PRODUCTION = {
    "moon": ProductionFunction(NPF_MOON, NPF_MIN_D_M, NPF_MAX_D_M, 5.44e-14, 10 ** NPF_MOON[0],
                               "Neukum, Ivanov & Hartmann 2001"),
    "mars": ProductionFunction(PF_MARS, 15.0, 362e3, 2.68e-14, 4.13e-4,
                               "Ivanov 2001; Hartmann & Neukum 2001"),
}  # fmt: skip


def production(body: str) -> ProductionFunction:
    """The production function of ``body`` (moon or mars)."""
    if body not in PRODUCTION:
        raise InputError(f"no crater production function for {body!r} (known: {', '.join(PRODUCTION)})")
    return PRODUCTION[body]


def neukum_n1km(age_gyr: float, body: str = "moon") -> float:
    """N(>=1 km) per km^2 on a surface of ``age_gyr`` (Neukum et al. 2001, eq. 5, with
    the linear term 10^a0; Mars: Hartmann & Neukum 2001)."""
    pf = production(body)
    return float(pf.c_exp * (math.exp(6.93 * age_gyr) - 1.0) + pf.c_lin * age_gyr)


def npf_cumulative(
    d_m: NDArray[np.floating] | float, age_gyr: float = 1.0, body: str = "moon"
) -> NDArray[np.float64]:
    """Production function N(>=D) per m^2 for diameters ``d_m`` in its valid range."""
    pf = production(body)
    d = np.asarray(d_m, dtype=np.float64)
    if np.any(d < pf.d_min_m * (1 - 1e-9)) or np.any(d > pf.d_max_m):
        raise InputError(
            f"the {body} production function is valid for {pf.d_min_m:g} m <= D <= {pf.d_max_m / 1e3:g} km"
        )
    x = fm.log10(d / 1000.0)  # fixedmath: the same bits on every CPU
    logn = np.polynomial.polynomial.polyval(x, pf.coefficients)
    per_km2 = fm.power(10.0, logn) * neukum_n1km(age_gyr, body) / 10 ** pf.coefficients[0]
    return np.asarray(per_km2 / 1e6, dtype=np.float64)


def equilibrium_cumulative(d_m: NDArray[np.floating] | float, fraction: float = 1.0) -> NDArray[np.float64]:
    """Small-crater equilibrium N(>=D) per m^2 (Trask 1966) times ``fraction``."""
    d = np.asarray(d_m, dtype=np.float64)
    return fraction * 10**TRASK_LOG10_C * fm.power(d, -2.0)  # fixedmath: the same bits on every CPU


@dataclass(frozen=True)
class CraterPopulation:
    """How craters are drawn for one terrain class.

    ``equilibrium_fraction`` scales the small-crater equilibrium density (below the
    production function's smallest diameter); ``age_gyr`` sets the production-function
    density above it, for ``body``'s production function. ``fresh_fraction`` of craters
    are fresh; the rest get a degradation (diffusion length as a fraction of D) drawn
    uniformly from ``degradation_range``.
    """

    equilibrium_fraction: float
    age_gyr: float
    d_min_m: float
    d_max_m: float
    fresh_fraction: float = 0.1
    degradation_range: tuple[float, float] = (0.05, 0.25)
    floor_frac: float = 0.2
    body: str = "moon"


def cumulative(pop: CraterPopulation, d_m: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """SFD of ``pop`` per m^2: production capped by equilibrium above the production
    function's smallest diameter D0 (10 m Moon, 15 m Mars), equilibrium below.

    For D >= D0, N = min(PF(D, age), f EQ(D)): a surface cannot hold more craters than
    equilibrium allows. Below D0 the equilibrium slope continues from N(D0), so N is
    continuous and decreasing. (On Mars the lunar equilibrium form is used as the cap,
    scaled by the class' fraction: an assumption.)
    """
    d = np.atleast_1d(np.asarray(d_m, dtype=np.float64))
    f = pop.equilibrium_fraction
    pf = production(pop.body)

    def big(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.minimum(
            npf_cumulative(np.minimum(x, pf.d_max_m), pop.age_gyr, pop.body), equilibrium_cumulative(x, f)
        )

    out = np.empty_like(d)
    small = d < pf.d_min_m
    if (~small).any():
        out[~small] = big(d[~small])
    n_min = float(big(np.array([pf.d_min_m]))[0])
    out[small] = equilibrium_cumulative(d[small], f) - equilibrium_cumulative(pf.d_min_m, f) + n_min
    return out


def sample_diameters(
    cum: Callable[[NDArray[np.float64]], Any],
    d_min: float,
    d_max: float,
    area_m2: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Poisson number and inverse-transform diameters from a cumulative SFD ``cum(D)``.

    Returns diameters (m) with D in [d_min, d_max); expected count
    area * (cum(d_min) - cum(d_max)).
    """
    if not 0 < d_min < d_max:
        raise InputError(f"need 0 < d_min < d_max, got {d_min}, {d_max}")
    grid = fm.geomspace(d_min, d_max, 2048)
    n_grid = np.asarray(cum(grid), dtype=np.float64)
    expected = area_m2 * (n_grid[0] - n_grid[-1])
    count = rng.poisson(max(expected, 0.0))
    u = rng.uniform(0.0, 1.0, size=count)
    target = n_grid[0] - u * (n_grid[0] - n_grid[-1])
    # n_grid decreases with D: interpolate D as a function of N on reversed arrays
    return np.interp(target, n_grid[::-1], grid[::-1])


def pike_depth_m(d_m: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """Fresh simple-crater depth (m), Pike (1977): d = 0.196 D^1.010 (km)."""
    return 1000.0 * 0.196 * fm.power(np.asarray(d_m, dtype=np.float64) / 1000.0, 1.010)


def pike_rim_height_m(d_m: NDArray[np.floating] | float) -> NDArray[np.float64]:
    """Fresh simple-crater rim height (m), Pike (1977): h = 0.036 D^1.014 (km)."""
    return 1000.0 * 0.036 * fm.power(np.asarray(d_m, dtype=np.float64) / 1000.0, 1.014)


def crater_profile(
    r_over_R: NDArray[np.floating], depth: float, rim: float, floor_frac: float, floor_m: float = 0.0
) -> NDArray[np.float64]:
    """Height (m) of a fresh crater relative to the pre-impact surface at r / R; with
    ``floor_m`` > 0 the bowl is cut flat at that depth (a regolith over a substrate)."""
    x = np.asarray(r_over_R, dtype=np.float64)
    f = floor_frac
    wall = (np.clip(x, f, 1.0) - f) / (1.0 - f)
    inside = -depth + (depth + rim) * wall**2
    if 0.0 < floor_m < depth:
        inside = np.maximum(inside, -floor_m)
    xo = np.clip(x, 1.0, None)
    taper = np.clip(1.0 - ((xo - 1.0) / 2.0) ** 2, 0.0, 1.0) ** 2  # smooth cut to 0 at 3 R
    outside = rim * fm.power(xo, -3.0) * taper
    return np.where(x <= 1.0, inside, outside)


def stamp_crater(
    z: NDArray[np.float32], x: float, y: float, d_m: float, gsd_m: float, floor_frac: float, degrade: float,
    shapes: CraterShapes | None = None,
) -> float:  # fmt: skip
    """Add one crater centred at pixel (x=col, y=row) to ``z`` in place.

    ``degrade`` is the diffusion length as a fraction of D (0 = fresh); ``shapes`` gives
    the fresh depth and the regolith floor (None: Pike's depth, no floor, v1). Returns the
    crater's actual depth (m) below the pre-impact surface after degradation.
    """
    rad_px = d_m / 2.0 / gsd_m
    sigma_px = degrade * d_m / gsd_m
    reach = int(np.ceil(rad_px * 3.0 + 3.0 * sigma_px)) + 1
    r0, r1 = int(np.floor(y)) - reach, int(np.floor(y)) + reach + 1
    c0, c1 = int(np.floor(x)) - reach, int(np.floor(x)) + reach + 1
    yy, xx = np.mgrid[r0:r1, c0:c1]
    rr = np.hypot(yy - y, xx - x) / rad_px
    rim = float(pike_rim_height_m(d_m))
    if shapes is None:
        patch = crater_profile(rr, float(pike_depth_m(d_m)), rim, floor_frac)
    else:
        patch = crater_profile(rr, shapes.fresh_depth_m(d_m), rim, floor_frac, shapes.regolith_m)
    if sigma_px > 0.3:
        patch = gaussian_filter(patch, sigma_px, mode="nearest")
        edge = np.concatenate([patch[0], patch[-1], patch[:, 0], patch[:, -1]])
        patch -= edge.mean()  # keep the stamp flush with the ground at its border
    depth = float(-patch.min())
    rr0, rr1 = max(r0, 0), min(r1, z.shape[0])
    cc0, cc1 = max(c0, 0), min(c1, z.shape[1])
    if rr1 > rr0 and cc1 > cc0:
        z[rr0:rr1, cc0:cc1] += patch[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0].astype(np.float32)
    return depth


@dataclass(frozen=True)
class CraterShapes:
    """The crater morphometry of a scene that varies it (module docstring): ``depth_ratio``,
    the fresh d/D of every crater (0: Pike's law), and ``regolith_m``, the regolith
    thickness t (m) that cuts deeper bowls flat (0: no floor). The default is v1's."""

    depth_ratio: float = 0.0
    regolith_m: float = 0.0

    def __post_init__(self) -> None:
        if not (self.depth_ratio == 0.0 or 0.05 <= self.depth_ratio <= 0.3) or self.regolith_m < 0:
            raise InputError(
                f"crater shapes need depth_ratio 0 (Pike) or in [0.05, 0.3] and regolith_m >= 0, "
                f"got {self.depth_ratio}, {self.regolith_m}"
            )

    def params(self) -> dict[str, object]:
        return plain_numbers(self)

    def fresh_depth_m(self, d_m: float) -> float:
        """Depth (m) of a fresh crater of diameter ``d_m`` before any regolith floor."""
        return float(pike_depth_m(d_m)) if self.depth_ratio == 0.0 else self.depth_ratio * d_m

    def floor_radius(self, d_m: float, floor_frac: float) -> float:
        """r / R where the regolith floor meets the wall (``floor_frac`` when no floor)."""
        d, h, t = self.fresh_depth_m(d_m), float(pike_rim_height_m(d_m)), self.regolith_m
        if not 0.0 < t < d:
            return floor_frac
        return floor_frac + (1.0 - floor_frac) * math.sqrt((d - t) / (d + h))
