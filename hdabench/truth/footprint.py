"""Discrete geometry of a lander footprint on a DEM grid.

All offsets are in pixels relative to the landing centre pixel; rows grow
southwards (down the image), columns eastwards. A disk of radius ``r`` px is the
set of integer offsets (dy, dx) with dx**2 + dy**2 <= r**2 (pixel centres inside
the circle). This set is symmetric under dx -> -dx, dy -> -dy and dx <-> dy, which
makes the least-squares plane fit over it diagonal (see :mod:`.plane`).

Pads sit on a circle of radius ``(footprint_d - pad_d) / 2``: the footprint disk is
the smallest disk that contains every pad. Pad m at orientation theta has its
centre at azimuth ``theta + m * 360 / n`` (clockwise from north), each offset
component truncated towards the centre, so every pad disk stays inside the footprint
disk (and the no-data test of the footprint covers the pads). Both the fast
kernels and the brute-force reference use exactly this discretisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from hdabench.util import fixedla
from hdabench.util import fixedmath as fm
from hdabench.util.errors import InputError


def disk_offsets(radius_px: float) -> NDArray[np.int64]:
    """Integer (dy, dx) offsets of pixel centres within ``radius_px`` of the origin.

    Returns an array of shape (N, 2), sorted by dy then dx.
    """
    r = int(np.floor(radius_px))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    inside = dx.astype(np.float64) ** 2 + dy.astype(np.float64) ** 2 <= radius_px**2 + 1e-9
    return np.stack([dy[inside], dx[inside]], axis=1).astype(np.int64)


def disk_mask(radius_px: float) -> NDArray[np.uint8]:
    """Square uint8 structuring element (1 inside) of the disk of ``radius_px``."""
    r = int(np.floor(radius_px))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    return (dx.astype(np.float64) ** 2 + dy**2 <= radius_px**2 + 1e-9).astype(np.uint8)


def disk_row_halfwidths(radius_px: float) -> NDArray[np.int64]:
    """Half width w(dy) of each disk row dy = -r..r: the row spans dx in [-w, w]."""
    r = int(np.floor(radius_px))
    dys = np.arange(-r, r + 1)
    return np.floor(np.sqrt(np.maximum(radius_px**2 + 1e-9 - dys**2, 0.0))).astype(np.int64)


@dataclass(frozen=True)
class PadLayout:
    """Pad positions for every orientation step, and the triangles that can carry the lander.

    Attributes:
        offsets: int array (n_orient, n_pads, 2) of (dy, dx) pad-centre offsets, px.
        orientations_deg: azimuth of pad 0 for each orientation, degrees clockwise from north.
        triangles: int array (n_tri, 3) of every pad-index triple.
        carries: bool array (n_orient, n_tri): the triangle's xy projection contains the
            landing centre (boundary included) at that orientation.
        solve: float array (n_orient, n_tri, 3, 3): for orientation k and triangle t,
            ``solve[k, t] @ (h_a, h_b, h_c)`` gives (h_centre, g_x, g_y) of the plane
            through the three pads, with g in height units per pixel (x east, y south).
        at_pads: float array (n_orient, n_tri, n_pads, 3): ``at_pads[k, t] @ (h_a, h_b, h_c)``
            is that plane's height at every pad, to test whether the triangle is a facet of
            the upper hull (no pad above its plane).
    """

    offsets: NDArray[np.int64]
    orientations_deg: NDArray[np.float64]
    triangles: NDArray[np.int64]
    carries: NDArray[np.bool_]
    solve: NDArray[np.float64]
    at_pads: NDArray[np.float64]


def pad_layout(footprint_radius_px: float, pad_radius_px: float, n_pads: int, step_deg: float) -> PadLayout:
    """Build the pad layout of a regular ``n_pads`` lander for orientation steps of ``step_deg``.

    Orientations cover [0, 360/n_pads): a regular layout repeats after that.
    """
    if n_pads < 3:
        raise InputError(f"a lander needs at least 3 pads, got {n_pads}")
    if not 0 < step_deg <= 360.0 / n_pads:
        raise InputError(f"orientation step must be in (0, {360.0 / n_pads:g}] deg, got {step_deg}")
    ring = footprint_radius_px - pad_radius_px
    if ring < 1.0:
        raise InputError(
            f"pad ring radius is {ring:.2f} px: the footprint is too small on this grid "
            "(use a finer DEM or a larger lander)"
        )
    period = 360.0 / n_pads
    n_orient = max(1, math.ceil(period / step_deg - 1e-9))
    orient = np.arange(n_orient) * step_deg
    az = np.deg2rad(orient[:, None] + np.arange(n_pads)[None, :] * period)
    # truncation (not rounding) keeps |offset| <= ring, so pad disks stay in the footprint
    dx = np.trunc(ring * fm.sin(az) + 0.0).astype(np.int64)  # fixedmath: CPU-independent bits
    dy = np.trunc(-ring * fm.cos(az) + 0.0).astype(np.int64)
    offsets = np.stack([dy, dx], axis=-1)

    tris = list(combinations(range(n_pads), 3))
    triangles = np.array(tris, dtype=np.int64)
    carries = np.array([[_contains_origin(offsets[k, list(tri)]) for tri in tris] for k in range(n_orient)])

    solve = np.zeros((n_orient, len(tris), 3, 3))
    for k in range(n_orient):
        for t, tri in enumerate(tris):
            pts = offsets[k, list(tri)]
            # h_i = h0 + gx * dx_i + gy * dy_i  ->  A @ (h0, gx, gy) = h
            a = np.column_stack([np.ones(3), pts[:, 1], pts[:, 0]]).astype(np.float64)
            if abs(fixedla.det3(a)) < 1e-9:  # integer entries: the determinant is exact
                carries[k, t] = False  # collinear pads on this grid carry nothing
                continue
            solve[k, t] = fixedla.inv3(a)  # fixed order, no LAPACK: the same bits on every CPU
    # plane height at pad m: (1, dx_m, dy_m) @ solve[k, t]
    design = np.concatenate([np.ones((n_orient, n_pads, 1)), offsets[..., ::-1].astype(np.float64)], axis=2)
    at_pads = np.einsum("kmi,ktij->ktmj", design, solve)
    if not carries.any(axis=1).all():
        raise InputError("no pad triangle contains the landing centre; use a finer DEM")
    return PadLayout(
        offsets=offsets,
        orientations_deg=orient.astype(np.float64),
        triangles=triangles,
        carries=carries,
        solve=solve,
        at_pads=at_pads,
    )


def _contains_origin(pts: NDArray[np.int64]) -> bool:
    """True when the xy triangle of three (dy, dx) points contains (0, 0), boundary included."""
    (y0, x0), (y1, x1), (y2, x2) = pts.astype(np.float64)
    d1 = (x1 - x0) * (0 - y0) - (y1 - y0) * (0 - x0)
    d2 = (x2 - x1) * (0 - y1) - (y2 - y1) * (0 - x1)
    d3 = (x0 - x2) * (0 - y2) - (y0 - y2) * (0 - x2)
    eps = 1e-9
    has_neg = d1 < -eps or d2 < -eps or d3 < -eps
    has_pos = d1 > eps or d2 > eps or d3 > eps
    return not (has_neg and has_pos)
