"""Per-pixel loops of the posada 2D branch, compiled with numba (parallel over rows).

Each kernel computes exactly what the NumPy expression in its docstring computes, bit
for bit (IEEE arithmetic, no ``fastmath``), in one pass over the frame instead of one
temporary array per operation: at 2560 x 2560 the NumPy chains spent ~0.1 s of the
branch's time on float64 copies (tests/test_posada_kernels.py checks the identity).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

_U16 = np.float32(65535.0)


@njit(cache=True, parallel=True)
def _scale01(x, lo, span, out):  # type: ignore[no-untyped-def]
    rows, cols = x.shape
    for i in prange(rows):
        for j in range(cols):
            v = (np.float64(x[i, j]) - lo) / span
            out[i, j] = np.float32(min(max(v, 0.0), 1.0))


@njit(cache=True, parallel=True)
def _n_finite(x):  # type: ignore[no-untyped-def]
    rows, cols = x.shape
    n = 0
    for i in prange(rows):
        for j in range(cols):
            n += 1 if np.isfinite(x[i, j]) else 0
    return n


def count_finite(x: NDArray[np.floating]) -> int:
    """``np.isfinite(x).sum()`` of a 2-D float array, in one parallel pass."""
    return int(_n_finite(np.ascontiguousarray(x)))


@njit(cache=True, parallel=True)
def _to_u16(a, out):  # type: ignore[no-untyped-def]
    rows, cols = a.shape
    for i in prange(rows):
        for j in range(cols):
            out[i, j] = np.uint16(np.rint(a[i, j] * _U16))


@njit(cache=True, parallel=True)
def _from_u16(u, out):  # type: ignore[no-untyped-def]
    rows, cols = u.shape
    for i in prange(rows):
        for j in range(cols):
            out[i, j] = np.float32(u[i, j]) / _U16


def scale01(x: NDArray[np.generic], lo: float, hi: float) -> NDArray[np.float32]:
    """``np.clip((x.astype(float64) - lo) / (hi - lo), 0, 1).astype(float32)`` for a finite 2-D ``x``."""
    out = np.empty(x.shape, np.float32)
    _scale01(np.ascontiguousarray(x), float(lo), float(hi) - float(lo), out)
    return out


def to_u16(a: NDArray[np.float32]) -> NDArray[np.uint16]:
    """``np.rint(a * 65535.0).astype(uint16)`` for a float32 ``a`` in [0, 1]."""
    out = np.empty(a.shape, np.uint16)
    _to_u16(np.ascontiguousarray(a, np.float32), out)
    return out


def from_u16(u: NDArray[np.uint16]) -> NDArray[np.float32]:
    """``u.astype(float32) / 65535.0`` (float32 arithmetic)."""
    out = np.empty(u.shape, np.float32)
    _from_u16(np.ascontiguousarray(u), out)
    return out


@njit(cache=True, parallel=True)
def _free(ok, s, accepted, labels, enh, dark_t, use_dark, out):  # type: ignore[no-untyped-def]
    rows, cols = labels.shape
    for i in prange(rows):
        qi = i // s
        for j in range(cols):
            f = ok[qi, j // s] and accepted[labels[i, j]]
            if use_dark and f:
                f = enh[i, j] >= dark_t
            out[i, j] = f


def free_cells(
    ok: NDArray[np.bool_],
    leaf_px: int,
    accepted: NDArray[np.bool_],
    labels: NDArray[np.int32],
    enh: NDArray[np.float32],
    dark_threshold: float | None,
) -> NDArray[np.bool_]:
    """``repeat(ok, leaf_px)[:h, :w] & accepted[labels]`` (``& (enh >= dark_threshold)`` when
    given, compared in float32 as NumPy compares a float32 array with a Python float)."""
    out = np.empty(labels.shape, np.bool_)
    use_dark = dark_threshold is not None
    dark_t = np.float32(dark_threshold if use_dark else 0.0)
    _free(ok, int(leaf_px), accepted, labels, enh, dark_t, use_dark, out)
    return out


@njit(cache=True, parallel=True)
def _safety(dist, two_r, r_fp, r_vfde, safety, inner, peak, row_peaks):  # type: ignore[no-untyped-def]
    rows, cols = dist.shape
    for i in prange(rows):
        n = 0
        for j in range(cols):
            d = dist[i, j]
            safety[i, j] = min(max(d / two_r, np.float32(0.0)), np.float32(1.0))
            inner[i, j] = 1 if d >= r_fp else 0
            p = d >= r_vfde
            if p:  # a local maximum: no in-grid 8-neighbour is deeper (cv2.dilate 3 x 3)
                for a in range(max(i - 1, 0), min(i + 2, rows)):
                    for b in range(max(j - 1, 0), min(j + 2, cols)):
                        if dist[a, b] > d:
                            p = False
                            break
                    if not p:
                        break
            peak[i, j] = p
            n += 1 if p else 0
        row_peaks[i] = n


@njit(cache=True, parallel=True)
def _gather_peaks(peak, row_peaks, start, out):  # type: ignore[no-untyped-def]
    rows, cols = peak.shape
    for i in prange(rows):
        if row_peaks[i] == 0:
            continue
        n = start[i]
        for j in range(cols):
            if peak[i, j]:
                out[n, 0] = i
                out[n, 1] = j
                n += 1


def safety_maps(
    dist: NDArray[np.float32], footprint_radius_px: float, vfde_radius_px: float
) -> tuple[NDArray[np.float32], NDArray[np.uint8], tuple[NDArray[np.int64], NDArray[np.int64]]]:
    """From the distance to occupied cells (px): the safety ``clip(dist / (2 r_fp), 0, 1)``,
    the mask ``dist >= r_fp`` (uint8) and the (rows, cols) in raster order of the candidate
    peaks: ``dist >= r_vfde`` and no 8-neighbour deeper (``dist >= cv2.dilate(dist)``).
    Thresholds are float32, as NumPy applies a Python float to a float32 array."""
    h, w = dist.shape
    safety, inner, peak = np.empty((h, w), np.float32), np.empty((h, w), np.uint8), np.empty((h, w), np.bool_)
    row_peaks = np.empty(h, np.int64)
    _safety(
        dist, np.float32(2.0 * footprint_radius_px), np.float32(footprint_radius_px),
        np.float32(vfde_radius_px), safety, inner, peak, row_peaks,
    )  # fmt: skip
    start = np.concatenate([[0], np.cumsum(row_peaks)[:-1]]).astype(np.int64)
    out = np.empty((int(row_peaks.sum()), 2), np.int64)
    _gather_peaks(peak, row_peaks, start, out)
    return safety, inner, (out[:, 0], out[:, 1])


@njit(cache=True)
def _region_size(mask, r, c, cap, stamp, mark, queue):  # type: ignore[no-untyped-def]
    rows, cols = mask.shape
    stamp[r, c] = mark
    queue[0] = r * cols + c
    head, tail = 0, 1
    while head < tail and head < cap:
        p = queue[head]
        head += 1
        i, j = p // cols, p % cols
        for a, b in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
            if 0 <= a < rows and 0 <= b < cols and mask[a, b] and stamp[a, b] != mark:
                stamp[a, b] = mark
                queue[tail] = a * cols + b
                tail += 1
    return min(tail, cap)


def region_sizes(mask: NDArray[np.uint8], seeds: list[tuple[int, int]], cap: int) -> list[int]:
    """Pixel count of the 4-connected region of nonzero ``mask`` around each seed, counted up
    to ``cap`` (a region of ``cap`` or more pixels gives ``cap``): a flood fill that stops at
    the cap, so a seed in a large region costs ``cap`` pixels, not the region."""
    cap = max(1, int(cap))
    stamp = np.zeros(mask.shape, np.int32)  # calloc: only the pages a fill touches are written
    queue = np.empty(min(4 * cap + 8, mask.size + 1), np.int64)  # a pixel is queued once
    return [int(_region_size(mask, r, c, cap, stamp, k + 1, queue)) for k, (r, c) in enumerate(seeds)]


@njit(cache=True, parallel=True)
def _minmax_pool2(mx, mn, omx, omn):  # type: ignore[no-untyped-def]
    rows, cols = mx.shape
    orows, ocols = omx.shape
    for i in prange(orows):
        a, b = 2 * i, min(2 * i + 1, rows - 1)  # an odd size repeats the edge
        for j in range(ocols):
            c, d = 2 * j, min(2 * j + 1, cols - 1)
            omx[i, j] = max(max(mx[a, c], mx[a, d]), max(mx[b, c], mx[b, d]))
            omn[i, j] = min(min(mn[a, c], mn[a, d]), min(mn[b, c], mn[b, d]))


def minmax_pool2(
    mx: NDArray[np.float32], mn: NDArray[np.float32]
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """2 x 2 block maximum of ``mx`` and minimum of ``mn`` (odd sizes repeat the edge row/column)."""
    shape = ((mx.shape[0] + 1) // 2, (mx.shape[1] + 1) // 2)
    omx, omn = np.empty(shape, np.float32), np.empty(shape, np.float32)
    _minmax_pool2(mx, mn, omx, omn)
    return omx, omn
