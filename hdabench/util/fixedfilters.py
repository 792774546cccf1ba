"""``scipy.ndimage.gaussian_filter`` with the same bits on every CPU.

scipy builds a Gaussian filter's 1-D kernel with ``np.exp`` of an array
(``scipy.ndimage._filters._gaussian_kernel1d``), which numpy dispatches to its AVX-512 /
SVML loop on a CPU that has one: the kernel's last bits, and so a degraded crater's depth or
a blurred frame, then depend on the CPU (issue 35). :func:`gaussian_filter` builds the same
kernel in the same steps with :func:`hdabench.util.fixedmath.exp` (numpy's baseline bits) and
applies it with scipy's own ``correlate1d`` along each axis in turn, as ``gaussian_filter``
does, so it gives scipy's bits as an AVX2 machine computes them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import correlate1d

from hdabench.util import fixedmath as fm


def gaussian_kernel1d(sigma: float, radius: int) -> NDArray[np.float64]:
    """The normalised order-0 Gaussian weights at offsets ``-radius..radius`` (px), as scipy's
    ``_gaussian_kernel1d(sigma, 0, radius)`` computes them: ``exp(-0.5 / sigma^2 * x^2)``
    divided by its sum."""
    sigma2 = sigma * sigma
    x = np.arange(-radius, radius + 1)
    phi = np.asarray(fm.exp(-0.5 / sigma2 * x**2), dtype=np.float64)
    return phi / phi.sum()


def gaussian_filter(
    image: ArrayLike, sigma: float, mode: str = "reflect", cval: float = 0.0, truncate: float = 4.0
) -> NDArray[Any]:
    """``scipy.ndimage.gaussian_filter(image, sigma, mode=mode, cval=cval, truncate=truncate)``
    for one scalar ``sigma`` (px) and order 0: the output has the input's dtype; a sigma of
    at most 1e-15 returns a copy, as scipy does."""
    inp = np.asarray(image)
    out = np.zeros(inp.shape, dtype=inp.dtype)
    sd = float(sigma)
    if sd <= 1e-15:
        out[...] = inp
        return out
    weights = gaussian_kernel1d(sd, int(truncate * sd + 0.5))[::-1]  # correlate, not convolve
    for axis in range(inp.ndim):
        correlate1d(inp, weights, axis, out, mode, cval, 0)
        inp = out
    return out
