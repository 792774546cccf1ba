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


def p_safe_at_pixels(
    safe: NDArray[np.bool_], gsd_m: float, sigma_m: float, n: int = 4096, seed: int = 0
) -> NDArray[np.float64]:
    """:func:`p_safe_at` at every integer pixel at once, the same fixed-seed draws: aiming at
    pixel (r, c), draw k lands on (r + rint(dr_k), c + rint(dc_k)) (``rint`` of an integer plus
    an offset is the integer plus ``rint`` of the offset, but for offsets within 1e-13 of a
    half, which 4096 Gaussian draws do not meet), so the estimate is the safe mask correlated
    with the histogram of the rounded offsets, divided by ``n``. Counted by FFT and rounded back
    to whole counts, so it equals :func:`p_safe_at` exactly (tested)."""
    from scipy.signal import fftconvolve

    _check(gsd_m, sigma_m)
    if n < 1:
        raise InputError(f"number of Monte-Carlo samples must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    off = np.rint(rng.normal(0.0, sigma_m / gsd_m, size=(n, 2))).astype(np.int64)
    lo = off.min(axis=0)
    hist = np.zeros(tuple(off.max(axis=0) - lo + 1), np.float64)
    np.add.at(hist, (off[:, 0] - lo[0], off[:, 1] - lo[1]), 1.0)
    s = np.asarray(safe, dtype=np.float64)
    # P[r, c] = sum_k hist[k] * s[r + lo + k]: a correlation, i.e. a convolution with the flipped histogram
    full = fftconvolve(s, hist[::-1, ::-1], mode="full")
    h0, w0 = hist.shape
    r0, c0 = h0 - 1 + int(lo[0]), w0 - 1 + int(lo[1])
    return np.rint(_shift(full, r0, c0, *s.shape)) / n


def _shift(full: NDArray[np.float64], r0: int, c0: int, rows: int, cols: int) -> NDArray[np.float64]:
    """``full[r0 : r0 + rows, c0 : c0 + cols]`` with zeros where the window leaves the array."""
    out = np.zeros((rows, cols))
    rs, cs = max(0, -r0), max(0, -c0)
    re, ce = min(rows, full.shape[0] - r0), min(cols, full.shape[1] - c0)
    if re > rs and ce > cs:
        out[rs:re, cs:ce] = full[r0 + rs : r0 + re, c0 + cs : c0 + ce]
    return out
