"""P(safe landing) at every pixel by the metrics' own fixed-seed Monte Carlo (the ``landing``
track's oracle searches it; :func:`hdabench.truth.dispersion.p_safe_at` is the estimator).

Kept out of :mod:`hdabench.truth.dispersion`, which is on the path of the suites' bits: this
one counts by FFT (scipy's pocketfft, whose loops may differ by CPU in the last bit before
rounding) and rounds the counts back to whole numbers, and no suite is made with it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hdabench.truth.dispersion import _check
from hdabench.util.errors import InputError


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
