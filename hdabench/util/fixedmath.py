"""Elementwise transcendental functions that give the same bits on every x86-64 CPU.

numpy dispatches its ufuncs at run time on the CPU's features: on an AVX-512 machine
``np.exp``, ``np.log10``, ``np.power``, ``np.sin``, ``np.cos``, ``np.arctan`` and
``np.arccos`` of a float array run numpy's own AVX-512 kernels or Intel's SVML, whose
results differ in the last bits from the C library's that numpy calls elsewhere (an AVX2
machine, or with the dispatch switched off by ``NPY_DISABLE_CPU_FEATURES``). A scene
generated with them is then another scene, with another sha256. The generator and the
truth kernels use these instead: numba-compiled loops that call the C library's scalar
function for each element (glibc's libm, the function numpy's own baseline loop calls;
numba without ``fastmath`` neither contracts nor vectorises such calls), so their bits are
numpy's baseline bits on every CPU with the same libm (``tests/test_fixedmath.py`` checks
it against numpy with its dispatch off, ``benchmarks/dispatch_check.py`` builds a suite
with each dispatch switched).

Each takes and returns float64 or float32 arrays (or scalars), like the numpy ufunc. Each
is compiled (or loaded from numba's cache) on its first call, not on import: loading all
nine cached ufuncs took 1.4 s of every process that imported this module, such as every
``hdabench truth`` (issue 27).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

_UNARY = ["float32(float32)", "float64(float64)"]  # numpy takes the first loop that fits
_BINARY = ["float32(float32, float32)", "float64(float64, float64)"]


class _Lazy:
    """A numba ufunc of ``py`` for ``signatures``, built on its first call."""

    def __init__(self, py: Callable[..., Any], signatures: list[str]) -> None:
        self._py, self._signatures = py, signatures
        self._ufunc: Any = None
        functools.update_wrapper(self, py)

    def __call__(self, *args: Any) -> Any:
        if self._ufunc is None:
            self._ufunc = numba.vectorize(self._signatures, cache=True)(self._py)
        return self._ufunc(*args)


def _lazy(signatures: list[str]) -> Callable[[Callable[..., Any]], _Lazy]:
    return lambda py: _Lazy(py, signatures)


@_lazy(_UNARY)
def exp(x: float) -> float:
    """e**x."""
    return math.exp(x)


@_lazy(_UNARY)
def log10(x: float) -> float:
    """Base-10 logarithm."""
    return math.log10(x)


@_lazy(_BINARY)
def power(x: float, y: float) -> float:
    """x**y (C pow)."""
    return math.pow(x, y)


@_lazy(_UNARY)
def sin(x: float) -> float:
    """Sine (radians)."""
    return math.sin(x)


@_lazy(_UNARY)
def cos(x: float) -> float:
    """Cosine (radians)."""
    return math.cos(x)


@_lazy(_UNARY)
def arctan(x: float) -> float:
    """Arc tangent (radians)."""
    return math.atan(x)


@_lazy(_UNARY)
def arccos(x: float) -> float:
    """Arc cosine (radians); NaN outside [-1, 1]."""
    return math.acos(x) if -1.0 <= x <= 1.0 else math.nan


@_lazy(_UNARY)
def log(x: float) -> float:
    """Natural logarithm; NaN below 0, -inf at 0."""
    if x > 0.0:
        return math.log(x)
    return -math.inf if x == 0.0 else math.nan


@_lazy(_BINARY)
def arctan2(y: float, x: float) -> float:
    """Arc tangent of y / x in the quadrant of (x, y) (radians)."""
    return math.atan2(y, x)


def geomspace(start: float, stop: float, num: int) -> NDArray[np.float64]:
    """``np.geomspace(start, stop, num)`` for positive float scalars, with its logarithms and
    powers through this module: numpy's own steps (log10 of the ends, ``linspace`` between
    them, 10 to those powers, the ends set exactly), so numpy's baseline bits on every CPU."""
    a, b = float(start), float(stop)
    if not (a > 0 and b > 0):
        raise ValueError(f"geomspace needs positive ends, got {start}, {stop}")
    y = np.linspace(math.log10(a), math.log10(b), num)
    out = np.asarray(power(np.float64(10.0), y), dtype=np.float64)
    if num > 0:
        out[0] = a
        if num > 1:
            out[-1] = b
    return out
