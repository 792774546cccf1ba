"""Probability of a safe landing under Gaussian touchdown dispersion.

The touchdown point is the aim point plus an isotropic Gaussian offset of
``sigma_m`` metres (1 sigma) per horizontal axis; P(safe landing) is the probability
that the touchdown centre falls on a safe landing centre. Off-grid touchdowns count
as unsafe (the terrain there is unknown).

Two estimators are provided:

* :func:`p_safe_map` — every aim point at once, by discrete convolution of the safe
  mask with a sampled, normalised Gaussian (scipy's ``gaussian_filter`` as
  :mod:`hdabench.util.fixedfilters` gives it, the same bits on every CPU: the generator
  keeps or redraws a scene by it; truncated at 4 sigma, zero outside the grid). Exact for
  the pixel-sampled Gaussian.
* :func:`p_safe_at` — one aim point by fixed-seed Monte Carlo (``n`` samples,
  standard error <= 0.5/sqrt(n)), the estimator the metrics use per site.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hdabench.util.errors import InputError
from hdabench.util.fixedfilters import gaussian_filter  # scipy's, with the kernel's exp CPU-independent


def _check(gsd_m: float, sigma_m: float) -> None:
    if not (np.isfinite(gsd_m) and gsd_m > 0):
        raise InputError(f"gsd_m must be positive, got {gsd_m}")
    if not (np.isfinite(sigma_m) and sigma_m >= 0):
        raise InputError(f"dispersion sigma must be >= 0 m, got {sigma_m}")


def p_safe_map(
    safe: NDArray[np.bool_] | NDArray[np.floating], gsd_m: float, sigma_m: float
) -> NDArray[np.float32]:
    """P(safe landing) for every aim point of the grid (float32 in [0, 1]): the truth's
    ``safe`` mask, or a probability map of safety (a learned detector's), integrated over
    the dispersion."""
    _check(gsd_m, sigma_m)
    s = np.asarray(safe, dtype=np.float64)
    if sigma_m == 0:
        return s.astype(np.float32)
    p = gaussian_filter(s, sigma=sigma_m / gsd_m, mode="constant", cval=0.0, truncate=4.0)
    return np.clip(p, 0.0, 1.0).astype(np.float32)


def p_safe_at(
    safe: NDArray[np.bool_],
    row: float,
    col: float,
    gsd_m: float,
    sigma_m: float,
    n: int = 4096,
    seed: int = 0,
) -> float:
    """Monte-Carlo P(safe landing) when aiming at pixel (row, col); fixed ``seed``."""
    _check(gsd_m, sigma_m)
    if n < 1:
        raise InputError(f"number of Monte-Carlo samples must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    off = rng.normal(0.0, sigma_m / gsd_m, size=(n, 2))
    rr = np.rint(row + off[:, 0]).astype(np.int64)
    cc = np.rint(col + off[:, 1]).astype(np.int64)
    inside = (rr >= 0) & (rr < safe.shape[0]) & (cc >= 0) & (cc < safe.shape[1])
    hits = np.zeros(n, dtype=bool)
    hits[inside] = np.asarray(safe, dtype=bool)[rr[inside], cc[inside]]
    return float(hits.mean())
