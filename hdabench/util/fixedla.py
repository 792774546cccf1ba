"""Small linear algebra (3-vectors, 3 x 3 matrices) in a fixed order, the same bits on every CPU.

numpy hands ``@``, ``np.dot`` and ``np.linalg`` to OpenBLAS, which picks its kernel for the
CPU (SSE3, Haswell, SkylakeX, ... or ``OPENBLAS_CORETYPE``): each kernel sums in its own
order, with or without fused multiply-adds, so a pose or a pad-plane solve gets other last
bits on another CPU (issue 35). The suites' published bits were made on AVX2 machines, by
OpenBLAS's Haswell kernels; the functions here compute exactly what those kernels computed
for the shapes and memory layouts the generator used, in plain Python floats, with an
exactly rounded fused multiply-add where the kernel used one. They were checked bit for bit
against numpy with ``OPENBLAS_CORETYPE=Haswell``: 3000 random products of each kind, and
all 760,808 distinct pad matrices of regular 3- to 8-pad landers on rings up to 100 px
(``tests/test_fixedla.py`` keeps a smaller check of each against numpy with the Haswell
kernel forced, where the CPU can run it).

Everything here is for a handful of numbers (a pose, a 3 x 3 solve), not for images:
per-pixel products are written out as array expressions in a fixed order
(:func:`hdabench.render.camera.rows_times`).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray


def fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once (IEEE 754 fusedMultiplyAdd), by exact rational arithmetic
    rounded by ``float()`` (correctly rounded), the same on every Python version. Where IEEE
    gives what plain arithmetic gives, plain arithmetic answers: a non-finite operand (NaN,
    infinity) and an exact zero (whose sign then follows IEEE's rules); an overflow is the
    infinity of its sign."""
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        return a * b + c
    exact = Fraction(a) * Fraction(b) + Fraction(c)
    if exact == 0:
        return a * b + c
    try:
        return float(exact)
    except OverflowError:
        return math.inf if exact > 0 else -math.inf


def _rows(m: ArrayLike) -> list[list[float]]:
    a = np.asarray(m, dtype=np.float64)
    if a.shape != (3, 3):
        raise ValueError(f"expected a 3 x 3 matrix, got shape {a.shape}")
    return [[float(x) for x in row] for row in a]


def _vec(v: ArrayLike) -> list[float]:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"expected a 3-vector, got shape {a.shape}")
    return [float(x) for x in a]


def dot(u: ArrayLike, v: ArrayLike) -> float:
    """``u . v`` of two short vectors (up to 15 elements), summed in order from the first:
    ``((u0 v0 + u1 v1) + u2 v2) + ...`` (OpenBLAS Haswell ``ddot``, whose vector kernel starts
    at 16 elements)."""
    a = np.asarray(u, dtype=np.float64).ravel()
    b = np.asarray(v, dtype=np.float64).ravel()
    if a.shape != b.shape or not 0 < a.size < 16:
        raise ValueError(f"expected two vectors of the same length below 16, got {a.shape} and {b.shape}")
    t = 0.0
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        t = t + x * y
    return t


def dot3(u: ArrayLike, v: ArrayLike) -> float:
    """``u . v`` of two 3-vectors: ``(u0 v0 + u1 v1) + u2 v2`` (:func:`dot`)."""
    return dot(_vec(u), _vec(v))


def norm(v: ArrayLike) -> float:
    """Euclidean norm of a short vector: ``sqrt(dot(v, v))``, as ``np.linalg.norm`` computes it."""
    return math.sqrt(dot(v, v))


def norm3(v: ArrayLike) -> float:
    """Euclidean norm of a 3-vector (:func:`norm`)."""
    return math.sqrt(dot3(v, v))


def row_norms(v: ArrayLike) -> NDArray[np.float64]:
    """Euclidean norms over the last axis of an array of vectors (the axis kept, length 1):
    what ``np.linalg.norm(v, axis=-1, keepdims=True)`` computes, ``sqrt`` of an ``add.reduce``
    of the squares (exact ufuncs: no BLAS on that path), written out so that no ``np.linalg``
    call sits on the path of a suite's bits."""
    a = np.asarray(v, np.float64)
    return np.asarray(np.sqrt(np.add.reduce(a * a, axis=-1, keepdims=True)), np.float64)


def matvec(m: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """``M @ v`` as numpy computed it for a C-ordered ``M`` (OpenBLAS Haswell ``dgemv``,
    transposed in column-major terms): row i is ``fma(m_i2, v2, fma(m_i0, v0, m_i1 v1))``.
    (numpy hands an F-ordered ``M`` to another kernel; this is the C-ordered one's answer.)"""
    rows, x = _rows(m), _vec(v)
    # + 0.0: BLAS adds into a zeroed output, so a zero result is +0
    return np.array([fma(r[2], x[2], fma(r[0], x[0], r[1] * x[1])) + 0.0 for r in rows])


def tmatvec(m: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """``M.T @ v`` (OpenBLAS Haswell ``dgemv``, not transposed): ``(m_0i v0 + m_1i v1) + m_2i v2``."""
    rows, x = _rows(m), _vec(v)
    return np.array([((rows[0][i] * x[0] + rows[1][i] * x[1]) + rows[2][i] * x[2]) + 0.0 for i in range(3)])


def matmul3(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``A @ B`` for 3 x 3 matrices (OpenBLAS Haswell ``dgemm``): element (i, j) is
    ``fma(a_i2, b_2j, fma(a_i1, b_1j, a_i0 b_0j))``."""
    ra, rb = _rows(a), _rows(b)
    return np.array(
        [
            [fma(ra[i][2], rb[2][j], fma(ra[i][1], rb[1][j], ra[i][0] * rb[0][j])) + 0.0 for j in range(3)]
            for i in range(3)
        ]
    )


def det3(m: ArrayLike) -> float:
    """Determinant of a 3 x 3 matrix by cofactors along the first row (exact for small integers)."""
    r = _rows(m)
    return (
        r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1])
        - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
        + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0])
    )


def _lu(a: list[list[float]]) -> tuple[list[list[float]], list[int]]:
    """LU with partial pivoting, column by column (left-looking, as OpenBLAS's ``getf2``):
    L (unit, below the diagonal) and U share the returned matrix; row ``j`` was swapped with
    ``piv[j]``. The pivot is the first largest ``|value|``; L's column is scaled by the
    reciprocal of the pivot."""
    n = 3
    lu = [row[:] for row in a]
    piv: list[int] = []
    for j in range(n):
        b = [lu[i][j] for i in range(n)]
        for i in range(j):  # earlier row swaps, applied to this column
            b[i], b[piv[i]] = b[piv[i]], b[i]
        for i in range(1, j):  # U above the diagonal: forward substitution with L
            b[i] = b[i] - _sum_products([lu[i][k] for k in range(i)], b[:i])
        if j:
            for i in range(j, n):
                b[i] = b[i] - _sum_products([lu[i][k] for k in range(j)], b[:j])
        p = max(range(j, n), key=lambda i: (abs(b[i]), -i))
        if b[p] == 0.0:
            raise ZeroDivisionError("singular 3 x 3 matrix")
        piv.append(p)
        if p != j:
            b[j], b[p] = b[p], b[j]
            for k in range(j):
                lu[j][k], lu[p][k] = lu[p][k], lu[j][k]
        r = 1.0 / b[j]
        for i in range(j + 1, n):
            b[i] = b[i] * r
        for i in range(n):
            lu[i][j] = b[i]
    return lu, piv


def _sum_products(xs: list[float], ys: list[float]) -> float:
    t = 0.0
    for x, y in zip(xs, ys, strict=True):
        t = t + x * y
    return t


def inv3(m: ArrayLike) -> NDArray[np.float64]:
    """Inverse of a 3 x 3 matrix by LU with partial pivoting (:func:`_lu`), then for each
    column of the permuted identity a forward substitution with L and a backward one with U,
    each unknown times the reciprocal of its diagonal (LAPACK ``getrs`` as OpenBLAS's
    ``trsm`` kernels do it). For the pad layout's matrices (a column of ones and integer
    offsets) this is bit for bit what ``np.linalg.inv`` computed with OpenBLAS's Haswell and
    SSE3 kernels (checked on all 760,808 of them); for other matrices it is an inverse to
    rounding, not those kernels' bits. Raises ``ZeroDivisionError`` for a singular matrix."""
    lu, piv = _lu(_rows(m))
    n = 3
    x = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for i, p in enumerate(piv):
        x[i], x[p] = x[p], x[i]
    inv_diag = [1.0 / lu[i][i] for i in range(n)]
    out = np.empty((3, 3))
    for c in range(n):
        col = [x[i][c] for i in range(n)]
        for i in range(n):
            for k in range(i + 1, n):
                col[k] = col[k] - col[i] * lu[k][i]
        for i in range(n - 1, -1, -1):
            col[i] = col[i] * inv_diag[i]
            for k in range(i):
                col[k] = col[k] - col[i] * lu[k][i]
        out[:, c] = col
    return out
