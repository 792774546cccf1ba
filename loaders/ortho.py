"""Ortho images on scene tiles: which bands make the grey image (an RGB or RGBA mosaic's
luminance, or one band; an alpha band is no data), and the image resampled onto a tile's
grid, area-averaged where it is finer than the grid."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from affine import Affine
from numpy.typing import NDArray
from rasterio.crs import CRS
from rasterio.enums import ColorInterp
from rasterio.warp import Resampling, reproject, transform_bounds
from rasterio.windows import Window, from_bounds

from hdabench.loaders.product import ProductInfo, open_product, read_physical
from hdabench.util.errors import InputError

LUMINANCE_709 = (0.2126, 0.7152, 0.0722)  # Rec. ITU-R BT.709 weights of R, G, B


@dataclass(frozen=True)
class Ortho:
    """An opened ortho image: the dataset (the caller closes it), value mapping, CRS, info,
    and how its bands make one grey image: ``bands`` weighted by ``weights``, ``alpha`` the
    band whose 0 is no data (or None), ``used`` saying so in words."""

    src: Any
    phys: Any
    crs: CRS
    info: ProductInfo
    bands: tuple[int, ...] = (1,)
    weights: tuple[float, ...] = (1.0,)
    alpha: int | None = None
    used: str = "band 1"


def image_bands(
    src: Any, choice: str | None, path: str | Path
) -> tuple[tuple[int, ...], tuple[float, ...], int | None, str]:
    """Which bands of an image make the grey image (see :class:`Ortho`): ``choice`` is a
    1-based band number, ``luminance`` (Rec. 709 weights of the red, green and blue bands),
    or None (the only band; luminance of an RGB or RGBA image). An alpha band is a no-data
    mask, never a band to average."""
    interp = list(src.colorinterp)
    alpha = next((i + 1 for i, c in enumerate(interp) if c == ColorInterp.alpha), None)
    colour = [b for b in range(1, src.count + 1) if b != alpha]
    rgb = [next((i + 1 for i, c in enumerate(interp) if c == want), None)
           for want in (ColorInterp.red, ColorInterp.green, ColorInterp.blue)]  # fmt: skip
    note = f" of {src.count}" + (f"; band {alpha} (alpha) is the no-data mask" if alpha else "")
    if choice is None and len(colour) == 1:
        return (colour[0],), (1.0,), alpha, f"band {colour[0]}{note}"
    if choice is None and None in rgb:
        raise InputError(
            f"{path}: {src.count} bands and none of them is marked red, green and blue; choose one with "
            "--image-band N (1-based), or --image-band luminance to weight bands 1-3 as R, G, B"
        )
    if choice is None or choice.strip().lower() == "luminance":
        bands = tuple(b for b in rgb if b is not None)
        if len(bands) < 3:
            if len(colour) < 3:
                raise InputError(f"{path}: --image-band luminance needs red, green and blue bands; "
                                 f"the image has {len(colour)} colour band(s)")  # fmt: skip
            bands = tuple(colour[:3])
        return bands, LUMINANCE_709, alpha, f"luminance (Rec. 709) of bands {bands}{note}"
    try:
        band = int(choice)
    except ValueError:
        raise InputError(f"--image-band must be a band number or 'luminance', got {choice!r}") from None
    if not 1 <= band <= src.count:
        raise InputError(f"{path}: --image-band {band}: the image has bands 1..{src.count}")
    if band == alpha:
        raise InputError(f"{path}: --image-band {band} is the alpha band (a no-data mask); choose another")
    return (band,), (1.0,), alpha, f"band {band}{note}"


def open_ortho(path: str | Path, band: str | None = None) -> Ortho:
    """Open an ortho image through the loaders (label, quirks, no-data); it must have a CRS.
    ``band`` chooses the band(s) of a multi-band image (:func:`image_bands`)."""
    src, info, phys = open_product(path)
    if info.crs is None:
        src.close()
        raise InputError(f"{path}: the ortho image has no CRS, so it cannot be placed on the DEM grid")
    try:
        bands, weights, alpha, used = image_bands(src, band, path)
    except BaseException:
        src.close()
        raise
    return Ortho(src, phys, CRS.from_wkt(info.crs), info, bands, weights, alpha, used)


def _grey(ortho: Ortho, window: Window) -> NDArray[np.float64]:
    """The grey image in a window: the chosen bands weighted, NaN at no data or alpha 0."""
    out = sum(w * read_physical(ortho.src, ortho.phys, window, b)
              for b, w in zip(ortho.bands, ortho.weights, strict=True))  # fmt: skip
    grey = np.asarray(out, np.float64)
    if ortho.alpha is not None:
        grey[ortho.src.read(ortho.alpha, window=window) == 0] = np.nan
    return grey


def ortho_tile(ortho: Ortho, tile_transform: Affine, crs: CRS, shape: tuple[int, int]) -> np.ndarray:
    """The ortho image resampled onto a tile grid, read in a window around the tile only:
    averaged over each tile pixel where the image is finer than the tile grid (no aliasing),
    bilinear where it is coarser; outside it, NaN -> 0; stretched to 0..1 between its 0.1
    and 99.9 percentiles."""
    src, icrs = ortho.src, ortho.crs
    h, w = shape
    left, top = tile_transform @ (0, 0)
    right, bottom = tile_transform @ (w, h)
    bounds = transform_bounds(
        crs, icrs, min(left, right), min(top, bottom), max(left, right), max(top, bottom)
    )
    win = from_bounds(*bounds, transform=src.transform)
    c0, r0 = max(math.floor(win.col_off) - 2, 0), max(math.floor(win.row_off) - 2, 0)
    c1 = min(math.ceil(win.col_off + win.width) + 2, src.width)
    r1 = min(math.ceil(win.row_off + win.height) + 2, src.height)
    if c1 <= c0 or r1 <= r0:
        raise InputError(f"{ortho.info.path}: the ortho image does not overlap the DEM tile")
    arr = _grey(ortho, Window(c0, r0, c1 - c0, r1 - r0))
    finer = abs(win.width) > w and abs(win.height) > h  # more image pixels than tile pixels
    dst = np.full(shape, np.nan, np.float64)
    reproject(
        source=arr, destination=dst, src_transform=src.transform @ Affine.translation(c0, r0),
        src_crs=icrs, dst_transform=tile_transform, dst_crs=crs, src_nodata=np.nan, dst_nodata=np.nan,
        resampling=Resampling.average if finer else Resampling.bilinear,
    )  # fmt: skip
    finite = np.isfinite(dst)
    if not finite.any():
        raise InputError(f"{ortho.info.path}: the ortho image does not overlap the DEM tile")
    lo, hi = np.percentile(dst[finite], [0.1, 99.9])
    out = np.clip((dst - lo) / (hi - lo), 0, 1) if hi > lo else np.zeros(shape)
    return np.where(finite, out, 0.0).astype(np.float32)
