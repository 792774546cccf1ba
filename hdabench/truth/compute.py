"""Footprint truth on an in-memory DEM: slope, roughness, validity and safety.

Two versioned definitions (DESIGN.md, "Truth"):

``plane`` (version ``plane-v1``)
    Least-squares plane over the footprint disk, after the seed thesis (Posada 2020,
    eqs. 2.9-2.14). The plane is written ``z = c + a*dx + b*dy`` in coordinates
    centred on the landing centre instead of the thesis' ``a x + b y + c z = 1``: the
    same least-squares fit, but independent of the height datum (adding a constant to
    z changes nothing). On the symmetric disk the normal equations are diagonal, so
    ``a = sum(dx z) / sum(dx^2)``, ``b = sum(dy z) / sum(dy^2)``, ``c = mean(z)``.
    Slope is the angle between the plane normal and local vertical (eq. 2.12);
    roughness is the largest perpendicular distance of a footprint point from the
    plane (eq. 2.14), in metres.

``pads`` (version ``pads-v1``)
    The ALHAT deterministic definition: each pad rests on the highest terrain under
    its disk; for each orientation step the lander rests on the facet of the upper
    convex hull of the pad contacts that lies over the centre; slope is that facet's
    tilt, roughness the largest perpendicular height of terrain above it inside the
    footprint (never below 0). The worst slope and the worst roughness over all
    orientations are reported (conservative: they may come from different
    orientations).

A centre is ``valid`` when its whole footprint lies on the grid and has data; it is
``safe`` when valid, slope <= max, roughness <= max and, if the profile treats shadow as
a hazard, at most ``max_shadow_fraction`` of the footprint area is shadowed (0: none).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.model.landers import LanderProfile
from hdabench.truth import kernels
from hdabench.truth.footprint import disk_mask, disk_row_halfwidths, pad_layout
from hdabench.util import fixedmath as fm
from hdabench.util.constants import TRUTH_DEFINITIONS
from hdabench.util.errors import InputError

DEFINITIONS = TRUTH_DEFINITIONS
DEFINITION_VERSIONS = {"plane": "plane-v1", "pads": "pads-v1", "pads-v2": "pads-v2"}
DEFAULT_STEP_DEG = 10.0
MIN_FOOTPRINT_RADIUS_PX = 2.0
_TIE_REL = 1e-4  # facet heights within this fraction of the pad height spread are ties


@dataclass(frozen=True)
class FootprintGrid:
    """A lander profile discretised on a grid of ``gsd_m`` metres per pixel."""

    radius_px: float
    pad_radius_px: float
    n_pads: int
    gsd_m: float

    @property
    def halo(self) -> int:
        """Pixels of context needed on each side of an output window."""
        return int(np.floor(self.radius_px))


def footprint_grid(lander: LanderProfile, gsd_m: float) -> FootprintGrid:
    """Discretise ``lander`` at ``gsd_m``; refuse grids too coarse for its footprint."""
    if not np.isfinite(gsd_m) or gsd_m <= 0:
        raise InputError(f"ground sample distance must be a positive number of metres, got {gsd_m}")
    radius_px = lander.footprint_diameter_m / 2.0 / gsd_m
    if radius_px < MIN_FOOTPRINT_RADIUS_PX:
        raise InputError(
            f"lander {lander.name!r} footprint ({lander.footprint_diameter_m} m) spans only "
            f"{2 * radius_px:.2f} px at {gsd_m:g} m/px; truth needs a DEM of at most "
            f"{lander.footprint_diameter_m / (2 * MIN_FOOTPRINT_RADIUS_PX):g} m/px"
        )
    return FootprintGrid(
        radius_px=radius_px,
        pad_radius_px=lander.pad_diameter_m / 2.0 / gsd_m,
        n_pads=lander.n_pads,
        gsd_m=gsd_m,
    )


@dataclass(frozen=True)
class TruthMaps:
    """Truth on the DEM grid. Invalid centres hold NaN in the float maps."""

    slope_deg: NDArray[np.float32]
    roughness_m: NDArray[np.float32]
    valid: NDArray[np.bool_]
    safe: NDArray[np.bool_]


def truth_padded(
    z_padded: NDArray[np.floating],
    lander: LanderProfile,
    grid: FootprintGrid,
    definition: str,
    shadow_padded: NDArray[np.bool_] | None = None,
    step_deg: float = DEFAULT_STEP_DEG,
) -> TruthMaps:
    """Truth for the centres of a padded height window.

    ``z_padded`` (metres, NaN = no data or off the grid) extends ``grid.halo`` pixels
    beyond the output window on every side; the result covers the inner window.
    ``shadow_padded`` (same shape, True = shadowed) is used when the profile treats
    shadow as a hazard.
    """
    if definition not in DEFINITIONS:
        raise InputError(f"unknown truth definition {definition!r}; use one of {DEFINITIONS}")
    h = grid.halo
    rows, cols = z_padded.shape[0] - 2 * h, z_padded.shape[1] - 2 * h
    if rows <= 0 or cols <= 0:
        raise InputError("window is smaller than the lander footprint")
    nodata = ~np.isfinite(z_padded)
    disk = disk_mask(grid.radius_px)
    inner = (slice(h, h + rows), slice(h, h + cols))
    valid = cv2.dilate(nodata.astype(np.uint8), disk)[inner] == 0

    z = np.asarray(z_padded, dtype=np.float64)
    ref = float(np.mean(z[~nodata])) if (~nodata).any() else 0.0
    zf = np.where(nodata, 0.0, z - ref).astype(np.float32)  # heights about a local datum

    if definition == "plane":
        slope, rough = _plane(zf, grid)
    else:
        slope, rough = _pads(zf, grid, step_deg, worst_tie=definition == "pads-v2")

    safe = valid & (slope <= lander.max_slope_deg) & (rough <= lander.max_roughness_m)
    if lander.shadow_is_hazard and shadow_padded is not None:
        kernel = disk.astype(np.float64) / float(disk.sum())
        frac = cv2.filter2D(shadow_padded.astype(np.float64), cv2.CV_64F, kernel)[inner]
        safe &= frac <= lander.max_shadow_fraction + 1e-9
    slope = np.where(valid, slope, np.nan).astype(np.float32)
    rough = np.where(valid, rough, np.nan).astype(np.float32)
    return TruthMaps(slope_deg=slope, roughness_m=rough, valid=valid, safe=safe)


def compute_truth(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    lander: LanderProfile,
    definition: str = "pads-v2",
    shadow: NDArray[np.bool_] | None = None,
    step_deg: float = DEFAULT_STEP_DEG,
) -> TruthMaps:
    """Truth for every pixel of ``dem_m`` (metres, NaN = no data) as a landing centre.

    Centres whose footprint leaves the grid or touches no-data are invalid and unsafe.
    """
    grid = footprint_grid(lander, gsd_m)
    h = grid.halo
    if min(dem_m.shape) < 2 * h + 1:
        raise InputError(
            f"DEM of {dem_m.shape[0]}x{dem_m.shape[1]} px is smaller than the "
            f"{2 * h + 1} px footprint of {lander.name!r}"
        )
    zp = np.pad(np.asarray(dem_m, dtype=np.float64), h, constant_values=np.nan)
    sp = None if shadow is None else np.pad(np.asarray(shadow, dtype=bool), h)
    return truth_padded(zp, lander, grid, definition, sp, step_deg)


def _disk_plane(
    zf: NDArray[np.float32], grid: FootprintGrid
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """Least-squares plane (c, a, b) at every inner centre, float32, per pixel units."""
    h = grid.halo
    disk = disk_mask(grid.radius_px).astype(np.float64)
    d = np.arange(-h, h + 1, dtype=np.float64)
    n = disk.sum()
    s2 = (disk * d[None, :] ** 2).sum()
    z64 = zf.astype(np.float64)
    inner = (slice(h, zf.shape[0] - h), slice(h, zf.shape[1] - h))

    def corr(kernel: NDArray[np.float64]) -> NDArray[np.float64]:
        # filter2D correlates: out(y, x) = sum kernel(dy, dx) * z(y + dy, x + dx)
        out = cv2.filter2D(z64, cv2.CV_64F, kernel, borderType=cv2.BORDER_REPLICATE)
        return np.asarray(out[inner], dtype=np.float64)

    c = corr(disk / n)
    a = corr(disk * d[None, :] / s2)
    b = corr(disk * d[:, None] / s2)
    return c.astype(np.float32), a.astype(np.float32), b.astype(np.float32)


def _plane(zf: NDArray[np.float32], grid: FootprintGrid) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    half_w = disk_row_halfwidths(grid.radius_px)
    c, a, b = _disk_plane(zf, grid)
    resid = np.empty_like(c)
    kernels.max_residual(zf, half_w, c, a, b, True, resid)
    g = np.hypot(a, b) / grid.gsd_m
    slope = np.degrees(fm.arctan(g))  # fixedmath: the same bits on every CPU
    rough = resid / np.sqrt(1.0 + g * g)
    return slope.astype(np.float32), rough.astype(np.float32)


def _pads(
    zf: NDArray[np.float32], grid: FootprintGrid, step_deg: float, worst_tie: bool = False
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    h = grid.halo
    lay = pad_layout(grid.radius_px, grid.pad_radius_px, grid.n_pads, step_deg)
    half_w = disk_row_halfwidths(grid.radius_px)
    zpad = cv2.dilate(zf, disk_mask(grid.pad_radius_px)) if grid.pad_radius_px >= 1 else zf
    rows, cols = zf.shape[0] - 2 * h, zf.shape[1] - 2 * h
    k = lay.offsets.shape[0]
    h0 = np.empty((k, rows, cols), np.float32)
    gx = np.empty_like(h0)
    gy = np.empty_like(h0)
    n2 = rows if worst_tie else 0
    gx2 = np.empty((k, n2, cols), np.float32)
    gy2 = np.empty_like(gx2)
    has2 = np.empty((k, n2, cols), np.uint8)
    kernels.pad_planes(
        zpad, h, lay.offsets, lay.carries, lay.solve, lay.at_pads, lay.triangles, _TIE_REL, h0, gx, gy,
        gx2, gy2, has2,
    )  # fmt: skip
    g2 = (gx * gx + gy * gy) / np.float32(grid.gsd_m**2)
    slope = np.degrees(fm.arctan(np.sqrt(g2.max(axis=0))))
    cosk = g2  # in place: 1 / sqrt(1 + g^2), no second array of the orientations' size
    cosk += 1.0
    np.sqrt(cosk, out=cosk)
    np.reciprocal(cosk, out=cosk)

    rough = np.empty((rows, cols), np.float32)
    if worst_tie:  # pads-v2: the second tied facets count too, where there are any
        cos2 = gx2 * gx2
        cos2 += gy2 * gy2
        cos2 /= np.float32(grid.gsd_m**2)
        cos2 += 1.0
        np.sqrt(cos2, out=cos2)
        np.reciprocal(cos2, out=cos2)
        kernels.pads_roughness(zf, half_w, h0, gx, gy, cosk, gx2, gy2, cos2, has2, False, rough)
    else:
        kernels.pads_roughness(zf, half_w, h0, gx, gy, cosk, gx2, gy2, gx2, has2, True, rough)
    return slope.astype(np.float32), rough
