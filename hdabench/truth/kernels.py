"""Numba kernels for footprint truth: the hot loops of :mod:`.plane` and :mod:`.pads`.

Each kernel works on a height array ``z`` padded by the footprint radius ``r`` on
every side, so output pixel (i, j) is centred on ``z[i + r, j + r]``. Disk rows are
scanned as contiguous segments ``dx in [-w(dy), w(dy)]``. The inner loops run along
a chunk of neighbouring centres (not along the disk) so that LLVM turns them into
SIMD code: a max-reduction over the disk does not vectorise in numba, an element-wise
max across centres does.

Definitions and citations live in :mod:`.plane` and :mod:`.pads`; these functions
only evaluate them.

No kernel uses ``fastmath``: with it, LLVM fused multiply-adds where the CPU has FMA and
reassociated sums by the vector width, so the truth's float32 bits (and with them every
suite's sha256) depended on the machine that built it (seen: AVX-512, AVX2 and generic
x86-64 gave three different roughness maps). Plain IEEE arithmetic gives the same bits on
all of them (``tests/test_truth_properties.py``) for about 10 % more time.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

CHUNK = 128  # centres per vector run; fits L1 with the disk rows
PAD_CHUNK = 64  # centres per run when all orientations advance together


# The helpers slice ``row[off : off + n]`` before indexing it, never ``row[off + jj]``:
# numba wraps negative indices, and an index it cannot prove non-negative gets a select
# per element that stops LLVM from vectorising the loop (2.6x slower). They advance four
# ``dx`` per pass over the centres, so ``acc`` is loaded and stored once per four pixels
# (another 1.3x); each pixel's arithmetic is unchanged, so results are bit for bit the same.


@njit(fastmath=False, inline="always")
def _acc_row(row, off, w, base, a, acc, n, absolute):  # type: ignore[no-untyped-def]
    """``acc[jj] = max(acc[jj], f(row[off + dx + jj] - base[jj] - a[jj] * dx))`` over dx in [-w, w].

    ``f`` is ``abs`` when ``absolute``, else the identity.
    """
    dx = -w
    while dx + 3 <= w:
        s0 = row[off + dx : off + dx + n]
        s1 = row[off + dx + 1 : off + dx + 1 + n]
        s2 = row[off + dx + 2 : off + dx + 2 + n]
        s3 = row[off + dx + 3 : off + dx + 3 + n]
        d0, d1, d2, d3 = np.float32(dx), np.float32(dx + 1), np.float32(dx + 2), np.float32(dx + 3)
        if absolute:
            for jj in range(n):
                b, g = base[jj], a[jj]
                m01 = max(abs(s0[jj] - b - g * d0), abs(s1[jj] - b - g * d1))
                m23 = max(abs(s2[jj] - b - g * d2), abs(s3[jj] - b - g * d3))
                acc[jj] = max(acc[jj], max(m01, m23))
        else:
            for jj in range(n):
                b, g = base[jj], a[jj]
                m01 = max(s0[jj] - b - g * d0, s1[jj] - b - g * d1)
                m23 = max(s2[jj] - b - g * d2, s3[jj] - b - g * d3)
                acc[jj] = max(acc[jj], max(m01, m23))
        dx += 4
    while dx <= w:
        seg = row[off + dx : off + dx + n]
        d0 = np.float32(dx)
        if absolute:
            for jj in range(n):
                acc[jj] = max(acc[jj], abs(seg[jj] - base[jj] - a[jj] * d0))
        else:
            for jj in range(n):
                acc[jj] = max(acc[jj], seg[jj] - base[jj] - a[jj] * d0)
        dx += 1


@njit(fastmath=False, inline="always")
def _max_row(row, off, w, a, acc, n):  # type: ignore[no-untyped-def]
    """``acc[jj] = max(acc[jj], row[off + dx + jj] - a[jj] * dx)`` over dx in [-w, w]."""
    dx = -w
    while dx + 3 <= w:
        s0 = row[off + dx : off + dx + n]
        s1 = row[off + dx + 1 : off + dx + 1 + n]
        s2 = row[off + dx + 2 : off + dx + 2 + n]
        s3 = row[off + dx + 3 : off + dx + 3 + n]
        d0, d1, d2, d3 = np.float32(dx), np.float32(dx + 1), np.float32(dx + 2), np.float32(dx + 3)
        for jj in range(n):
            g = a[jj]
            m01 = max(s0[jj] - g * d0, s1[jj] - g * d1)
            m23 = max(s2[jj] - g * d2, s3[jj] - g * d3)
            acc[jj] = max(acc[jj], max(m01, m23))
        dx += 4
    while dx <= w:
        seg = row[off + dx : off + dx + n]
        d0 = np.float32(dx)
        for jj in range(n):
            acc[jj] = max(acc[jj], seg[jj] - a[jj] * d0)
        dx += 1


@njit(cache=True, parallel=True, fastmath=False)
def max_residual(z, half_w, c, a, b, absolute, out):  # type: ignore[no-untyped-def]
    """Max over the disk of ``z - (c + a*dx + b*dy)`` (or of its absolute value).

    ``c``, ``a``, ``b`` (float32, output shape) are the plane's height at the centre
    and its gradients in height units per pixel along columns and rows.
    """
    r = (half_w.shape[0] - 1) // 2
    n_rows, n_cols = out.shape
    for i in prange(n_rows):
        acc = np.empty(CHUNK, np.float32)
        base = np.empty(CHUNK, np.float32)
        for j0 in range(0, n_cols, CHUNK):
            n = min(CHUNK, n_cols - j0)
            acc[:] = 0.0 if absolute else -np.inf
            ai = a[i, j0 : j0 + n]
            for q in range(2 * r + 1):
                w = half_w[q]
                dy = np.float32(q - r)
                for jj in range(n):
                    base[jj] = c[i, j0 + jj] + b[i, j0 + jj] * dy
                _acc_row(z[i + q], j0 + r, w, base, ai, acc, n, absolute)
            out[i, j0 : j0 + n] = acc[:n]


@njit(cache=True, parallel=True, fastmath=False)
def pad_planes(zpad, r, pad_off, carries, solve, at_pads, tri, tie, h0, gx, gy, gx2, gy2, has2):  # type: ignore[no-untyped-def]
    """Resting plane at every centre for every orientation (upper-convex-hull facet).

    ``zpad`` is the pad-disk maximum of the padded heights. For orientation k the
    carrying facet is the pad triangle (among ``carries[k]``) whose plane is highest
    at the centre: the upper convex hull of the pad contacts. When the centre lies on
    a hull edge (opposite pads of an even layout) several triangles share the highest
    height; those within ``tie`` x (pad height spread) + float32 rounding of it count
    as tied, and among the tied ones that are true hull facets (no pad above their
    plane, ``at_pads``) the steepest is kept. The tolerance scales with the
    heights, so scaling z scales the result exactly.
    Writes h0 (plane height at the centre), gx, gy (per pixel) of shape (k, rows, cols).
    When ``gx2`` has rows (``pads-v2``), it and ``gy2`` get the gradient of a second tied
    hull facet with another plane (the centre on a hull edge: the lander may rock onto
    either facet) and ``has2`` is 1 there (0 where there is none); with zero rows they are
    not written (``pads-v1``). (No NaN flags: fastmath assumes there are none.)
    """
    second = gx2.shape[1] > 0
    n_orient = pad_off.shape[0]
    n_pads = pad_off.shape[1]
    n_tri = tri.shape[0]
    n_rows, n_cols = h0.shape[1], h0.shape[2]
    for i in prange(n_rows):
        best = np.empty(n_cols, np.float32)
        bg = np.empty(n_cols, np.float32)
        ht = np.empty((n_tri, n_cols), np.float32)
        hmax = np.empty(n_cols, np.float32)
        hmin = np.empty(n_cols, np.float32)
        for k in range(n_orient):
            best[:] = -np.inf
            hmax[:] = -np.inf
            hmin[:] = np.inf
            for m in range(pad_off.shape[1]):
                om = r + pad_off[k, m, 1]
                rm = zpad[i + r + pad_off[k, m, 0], om : om + n_cols]
                for j in range(n_cols):
                    hmax[j] = max(hmax[j], rm[j])
                    hmin[j] = min(hmin[j], rm[j])
            for j in range(n_cols):
                hmax[j] = tie * (hmax[j] - hmin[j]) + np.float32(4e-7) * max(abs(hmax[j]), abs(hmin[j]))
            for t in range(n_tri):
                if not carries[k, t]:
                    continue
                s = solve[k, t, 0]
                oa = r + pad_off[k, tri[t, 0], 1]
                ob = r + pad_off[k, tri[t, 1], 1]
                oc = r + pad_off[k, tri[t, 2], 1]
                ra = zpad[i + r + pad_off[k, tri[t, 0], 0], oa : oa + n_cols]
                rb = zpad[i + r + pad_off[k, tri[t, 1], 0], ob : ob + n_cols]
                rc = zpad[i + r + pad_off[k, tri[t, 2], 0], oc : oc + n_cols]
                htt = ht[t]
                for j in range(n_cols):
                    htt[j] = s[0] * ra[j] + s[1] * rb[j] + s[2] * rc[j]
                for j in range(n_cols):
                    best[j] = max(best[j], htt[j])
            bg[:] = -1.0
            xk = gx[k, i]
            yk = gy[k, i]
            xk[:] = 0.0
            yk[:] = 0.0
            if second:
                sx = gx2[k, i]
                sy = gy2[k, i]
                s2 = has2[k, i]
                sx[:] = 0.0
                sy[:] = 0.0
                s2[:] = 0
            else:  # unused (never written: ``second`` is false)
                sx = bg
                sy = bg
                s2 = np.zeros(1, np.uint8)
            for t in range(n_tri):
                if not carries[k, t]:
                    continue
                s = solve[k, t]
                oa = r + pad_off[k, tri[t, 0], 1]
                ob = r + pad_off[k, tri[t, 1], 1]
                oc = r + pad_off[k, tri[t, 2], 1]
                ra = zpad[i + r + pad_off[k, tri[t, 0], 0], oa : oa + n_cols]
                rb = zpad[i + r + pad_off[k, tri[t, 1], 0], ob : ob + n_cols]
                rc = zpad[i + r + pad_off[k, tri[t, 2], 0], oc : oc + n_cols]
                htt = ht[t]
                ap = at_pads[k, t]
                for j in range(n_cols):
                    if htt[j] < best[j] - hmax[j]:
                        continue  # not (tied for) the highest facet over the centre
                    ha = ra[j]
                    hb = rb[j]
                    hc = rc[j]
                    above = np.float32(-np.inf)
                    for m in range(n_pads):
                        hm = zpad[i + r + pad_off[k, m, 0], j + r + pad_off[k, m, 1]]
                        above = max(above, hm - (ap[m, 0] * ha + ap[m, 1] * hb + ap[m, 2] * hc))
                    if above > hmax[j]:
                        continue  # a pad stands above this plane: not a hull facet
                    px = s[1, 0] * ha + s[1, 1] * hb + s[1, 2] * hc
                    py = s[2, 0] * ha + s[2, 1] * hb + s[2, 2] * hc
                    g = px * px + py * py
                    if second and bg[j] >= 0.0:  # another tied facet was found before this one
                        same = abs(px - xk[j]) + abs(py - yk[j]) <= np.float32(1e-5) * (
                            abs(px) + abs(py) + abs(xk[j]) + abs(yk[j])
                        ) + np.float32(1e-12)
                        if not same:
                            if g > bg[j]:  # the old steepest becomes the second facet
                                sx[j], sy[j], s2[j] = xk[j], yk[j], 1
                            elif s2[j] == 0 or g > sx[j] * sx[j] + sy[j] * sy[j]:
                                sx[j], sy[j], s2[j] = px, py, 1
                    if g > bg[j]:
                        bg[j] = g
                        xk[j] = px
                        yk[j] = py
            for j in range(n_cols):
                if bg[j] < 0.0:  # rounding hid every facet: fall back to the steepest tied triangle
                    for t in range(n_tri):
                        if carries[k, t] and ht[t, j] >= best[j] - hmax[j]:
                            sv = solve[k, t]
                            ha = zpad[i + r + pad_off[k, tri[t, 0], 0], j + r + pad_off[k, tri[t, 0], 1]]
                            hb = zpad[i + r + pad_off[k, tri[t, 1], 0], j + r + pad_off[k, tri[t, 1], 1]]
                            hc = zpad[i + r + pad_off[k, tri[t, 2], 0], j + r + pad_off[k, tri[t, 2], 1]]
                            px = sv[1, 0] * ha + sv[1, 1] * hb + sv[1, 2] * hc
                            py = sv[2, 0] * ha + sv[2, 1] * hb + sv[2, 2] * hc
                            if px * px + py * py > bg[j]:
                                bg[j] = px * px + py * py
                                xk[j] = px
                                yk[j] = py
            h0[k, i, :] = best


@njit(cache=True, parallel=True, fastmath=False)
def pads_roughness(z, half_w, h0, gx, gy, cosk, gx2, gy2, cos2, has2, exact_v1, out):  # type: ignore[no-untyped-def]
    """Worst case over planes of the perpendicular terrain height above the plane.

    Plane k at a centre is ``h0[k] + gx[k] dx + gy[k] dy`` (k < K, the orientations); its
    value there is ``cosk[k] * max_disk(z - plane_k)``, clipped at 0; ``out`` gets the
    maximum over the planes. With ``gx2`` of K rows (``pads-v2``) the second tied facets
    ``h0[k] + gx2[k] dx + gy2[k] dy`` count too, where ``has2[k]`` is 1 (a run of centres
    without any skips them). All planes advance together so each disk row of ``z`` is read
    once per run of centres. ``exact_v1`` keeps the summation order of pads-v1 (its stored
    truth is reproduced bit for bit); otherwise each plane's row offset is taken out of the
    inner loop (faster, equal to rounding).
    """
    r = (half_w.shape[0] - 1) // 2
    n_orient = h0.shape[0]
    second = gx2.shape[1] > 0
    n_planes = 2 * n_orient if second else n_orient
    n_rows, n_cols = out.shape
    for i in prange(n_rows):
        acc = np.empty((n_planes, PAD_CHUNK), np.float32)
        rmax = np.empty((n_planes, PAD_CHUNK), np.float32)
        grad = np.empty((n_planes, PAD_CHUNK), np.float32)
        grady = np.empty((n_planes, PAD_CHUNK), np.float32)
        hh = np.empty((n_planes, PAD_CHUNK), np.float32)
        cc = np.empty((n_planes, PAD_CHUNK), np.float32)
        live = np.ones(n_planes, np.bool_)
        for j0 in range(0, n_cols, PAD_CHUNK):
            n = min(PAD_CHUNK, n_cols - j0)
            acc[:] = -np.inf
            for p in range(n_planes):
                k = p % n_orient
                if p < n_orient:
                    grad[p, :n] = gx[k, i, j0 : j0 + n]
                    grady[p, :n] = gy[k, i, j0 : j0 + n]
                    cc[p, :n] = cosk[k, i, j0 : j0 + n]
                else:
                    live[p] = False
                    for jj in range(n):
                        if has2[k, i, j0 + jj] != 0:
                            live[p] = True
                    grad[p, :n] = gx2[k, i, j0 : j0 + n]
                    grady[p, :n] = gy2[k, i, j0 : j0 + n]
                    for jj in range(n):  # a centre without a second facet: the first again
                        if has2[k, i, j0 + jj] == 0:
                            grad[p, jj] = gx[k, i, j0 + jj]
                            grady[p, jj] = gy[k, i, j0 + jj]
                            cc[p, jj] = cosk[k, i, j0 + jj]
                        else:
                            cc[p, jj] = cos2[k, i, j0 + jj]
                hh[p, :n] = h0[k, i, j0 : j0 + n]
            for q in range(2 * r + 1):
                w = half_w[q]
                dy = np.float32(q - r)
                row = z[i + q]
                if exact_v1:  # pads-v1's own float32 rounding, kept bit for bit (built suites)
                    for p in range(n_planes):
                        for jj in range(n):
                            rmax[p, jj] = hh[p, jj] + grady[p, jj] * dy
                    for p in range(n_planes):
                        _acc_row(row, j0 + r, w, rmax[p], grad[p], acc[p], n, False)
                    continue
                # per row: rmax_p = max_dx (z - gx_p dx); the plane's row offset h0 + gy dy is
                # constant along the row, so it is subtracted once per row, not per pixel
                rmax[:, :n] = -np.inf
                for p in range(n_planes):
                    if live[p]:
                        _max_row(row, j0 + r, w, grad[p], rmax[p], n)
                for p in range(n_planes):
                    if live[p]:
                        for jj in range(n):
                            acc[p, jj] = max(acc[p, jj], rmax[p, jj] - (hh[p, jj] + grady[p, jj] * dy))
            for jj in range(n):
                m = np.float32(0.0)
                for p in range(n_planes):
                    if live[p]:
                        m = max(m, acc[p, jj] * cc[p, jj])
                out[i, j0 + jj] = m
