"""Rocks after Golombek & Rapp (1997, JGR 102, 4117).

The cumulative fractional area covered by rocks of diameter >= D is
F(D) = k exp(-q D), q = 1.79 + 0.152 / k (D in metres, k the total rock abundance).
The number density follows from dF = -(pi D^2 / 4) n(D) dD:
n(D) = 4 k q exp(-q D) / (pi D^2), whose integral gives the cumulative number
N(>=D) = (4 k q / pi) [exp(-q D) / D - q E1(q D)] per m^2 (E1: exponential integral).

Rocks are half-ellipsoids: visible height ``height_frac`` x D (Golombek et al. 2003,
JGR 108, 8086, report rock heights about half the diameter), partly buried so that
the visible outline has diameter D. Rocks smaller than 1.5 pixels are not placed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.special import exp1

from hdabench.util import fixedmath as fm
from hdabench.util.errors import InputError

HEIGHT_FRAC = 0.5
MIN_ROCK_PX = 1.5


def golombek_q(k: float) -> float:
    """Exponent q(k) = 1.79 + 0.152 / k (1/m)."""
    if not 0 < k < 1:
        raise InputError(f"rock abundance k must be in (0, 1), got {k}")
    return 1.79 + 0.152 / k


def fractional_area(d_m: NDArray[np.floating] | float, k: float) -> NDArray[np.float64]:
    """F(>=D): fraction of the ground covered by rocks of diameter >= D."""
    return k * fm.exp(-golombek_q(k) * np.asarray(d_m, dtype=np.float64))  # fixedmath: CPU-independent


def number_density(d_m: NDArray[np.floating] | float, k: float) -> NDArray[np.float64]:
    """n(D) = 4 k q exp(-q D) / (pi D^2): rocks per m^2 per m of diameter."""
    q = golombek_q(k)
    d = np.asarray(d_m, dtype=np.float64)
    return 4 * k * q * fm.exp(-q * d) / (np.pi * d**2)


def cumulative_number(d_m: NDArray[np.floating] | float, k: float) -> NDArray[np.float64]:
    """N(>=D) rocks per m^2 implied by F(D) (closed form with E1)."""
    q = golombek_q(k)
    d = np.asarray(d_m, dtype=np.float64)
    return 4 * k * q / np.pi * (fm.exp(-q * d) / d - q * exp1(q * d))


def stamp_rock(
    z: NDArray[np.float32], x: float, y: float, d_m: float, gsd_m: float, height_frac: float = HEIGHT_FRAC
) -> float:
    """Add a half-ellipsoid rock centred at pixel (x=col, y=row); returns its height (m)."""
    h = height_frac * d_m
    rad_px = d_m / 2.0 / gsd_m
    reach = int(np.ceil(rad_px)) + 1
    r0, c0 = int(np.floor(y)) - reach, int(np.floor(x)) - reach
    yy, xx = np.mgrid[r0 : r0 + 2 * reach + 1, c0 : c0 + 2 * reach + 1]
    q = 1.0 - ((yy - y) ** 2 + (xx - x) ** 2) / rad_px**2
    patch = (h * np.sqrt(np.clip(q, 0.0, None))).astype(np.float32)
    rr0, rr1 = max(r0, 0), min(r0 + patch.shape[0], z.shape[0])
    cc0, cc1 = max(c0, 0), min(c0 + patch.shape[1], z.shape[1])
    if rr1 > rr0 and cc1 > cc0:
        z[rr0:rr1, cc0:cc1] += patch[rr0 - r0 : rr1 - r0, cc0 - c0 : cc1 - c0]
    return h
