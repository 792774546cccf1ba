"""The ``learned`` baseline's features, version 2: the same 32 features as
:mod:`.features`, computed only on a grid of landing centres every ``step`` pixels.

Version 1 computed every feature at every pixel (scikit-image's multi-scale features in
float64, footprint discs as 45 x 45 filters at 0.1 m), then predicted on every second
pixel: about 1 s of features and 1.2 s of trees per 1024^2 scene (issue 27). Here:

* the multi-scale block (Gaussian intensity, gradient magnitude, Hessian eigenvalues at
  ``N_SIGMA`` scales from ``SIGMA_MIN_M`` to a quarter of the footprint radius) is OpenCV's
  Gaussian and 3 x 3 Sobel derivatives, in float32, sampled at the grid;
* the footprint statistics are taken on ``step`` x ``step`` blocks: block means (for the
  mean, standard deviation, dark fractions and sun-facing derivative), block minima and
  maxima (for the extremes of the fine image and of its gradient and Laplacian), then a
  disc of the footprint radius over the block grid (the disc is the footprint's to within
  a block);
* the grid point of block (i, j) is its centre pixel (i step + step // 2, j step + step // 2).

The image is padded by reflection to a multiple of ``step`` first. Features are the same
function in training and prediction, so a model fitted on them applies as in version 1.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.learned.features import DARK_LEVELS, N_SIGMA, SIGMA_MIN_M, normalise


def grid_shape(shape: tuple[int, int], step: int) -> tuple[int, int]:
    """Rows and columns of the landing-centre grid of a ``shape`` image."""
    return math.ceil(shape[0] / step), math.ceil(shape[1] / step)


def grid_pixels(n: int, step: int) -> NDArray[np.int64]:
    """The image pixel (row or column) of each of ``n`` grid points along an axis."""
    return np.arange(n, dtype=np.int64) * step + step // 2


def _blocks(a: NDArray[np.float32], step: int, how: str) -> NDArray[np.float32]:
    """Block ``mean``, ``min`` or ``max`` of ``step`` x ``step`` blocks (sizes divide by step)."""
    h, w = a.shape
    if how == "mean":
        return np.asarray(cv2.resize(a, (w // step, h // step), interpolation=cv2.INTER_AREA), np.float32)
    kernel = np.ones((step, step), np.uint8)
    op = cv2.erode if how == "min" else cv2.dilate
    return np.ascontiguousarray(op(a, kernel, anchor=(0, 0))[::step, ::step])


def _disc(radius: float) -> NDArray[np.float32]:
    r = max(1, round(radius))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return ((yy**2 + xx**2) <= r * r).astype(np.float32)


def _disc_mean(a: NDArray[np.float32], disc: NDArray[np.float32]) -> NDArray[np.float32]:
    out = cv2.filter2D(a, cv2.CV_32F, disc / disc.sum(), borderType=cv2.BORDER_REFLECT)
    return np.asarray(out, np.float32)


def _sobel(a: NDArray[np.float32], dx: int, dy: int) -> NDArray[np.float32]:
    """Derivative in pixels (the 3 x 3 Sobel operator divided by its weight)."""
    scale = 1.0 / 8.0 if dx + dy == 1 else 1.0 / 4.0
    return np.asarray(cv2.Sobel(a, cv2.CV_32F, dx, dy, ksize=3, scale=scale, borderType=cv2.BORDER_REFLECT))


def _derivatives_at(g: NDArray[np.float32], step: int) -> tuple[NDArray[np.float32], ...]:
    """gx, gy, gxx, gyy, gxy of ``g`` at the grid points only: :func:`_sobel` at those pixels,
    from strided views of ``g`` padded by one (reflected) pixel."""
    p = cv2.copyMakeBorder(g, 1, 1, 1, 1, cv2.BORDER_REFLECT)
    o = step // 2 + 1

    def v(dr: int, dc: int) -> NDArray[np.float32]:
        return np.asarray(p[o + dr :: step, o + dc :: step][: (g.shape[0] // step), : (g.shape[1] // step)])

    col = [v(-1, dc) + 2 * v(0, dc) + v(1, dc) for dc in (-1, 0, 1)]  # vertical smoothing
    row = [v(dr, -1) + 2 * v(dr, 0) + v(dr, 1) for dr in (-1, 0, 1)]
    gx, gy = (col[2] - col[0]) / 8.0, (row[2] - row[0]) / 8.0
    gxx, gyy = (col[0] - 2 * col[1] + col[2]) / 4.0, (row[0] - 2 * row[1] + row[2]) / 4.0
    gxy = ((v(1, 1) - v(1, -1)) - (v(-1, 1) - v(-1, -1))) / 4.0
    return tuple(np.asarray(a, np.float32) for a in (gx, gy, gxx, gyy, gxy))


def grid_features(
    image: NDArray[np.floating],
    gsd_m: float,
    footprint_radius_m: float,
    sun_elevation_deg: float,
    sun_azimuth_deg: float,
    step: int,
) -> NDArray[np.float32]:
    """The (grid rows, grid cols, 32) features of the landing centres every ``step`` px
    (module docstring; names and order as :func:`.features.feature_names`)."""
    img = normalise(image)
    h0, w0 = img.shape
    gh, gw = grid_shape((h0, w0), step)
    if (gh * step, gw * step) != (h0, w0):
        img = np.pad(img, ((0, gh * step - h0), (0, gw * step - w0)), mode="reflect")
    at = np.ix_(grid_pixels(gh, step), grid_pixels(gw, step))
    r_px = footprint_radius_m / gsd_m
    s_min = max(0.5, SIGMA_MIN_M / gsd_m)
    s_max = max(s_min * 2.0, r_px / 4.0)
    out: list[NDArray[np.float32]] = []
    for s in np.geomspace(s_min, s_max, N_SIGMA):
        g = cv2.GaussianBlur(img, (0, 0), float(s), borderType=cv2.BORDER_REFLECT)
        gx, gy, hxx, hyy, hxy = _derivatives_at(g, step)
        half, root = (hxx + hyy) / 2.0, np.sqrt(((hxx - hyy) / 2.0) ** 2 + hxy**2)
        out += [g[at], np.hypot(gx, gy), half + root, half - root]
    disc = _disc(r_px / step)
    u8 = disc.astype(np.uint8)
    mean = _disc_mean(_blocks(img, step, "mean"), disc)
    sq = _disc_mean(_blocks(img * img, step, "mean"), disc)
    std = np.sqrt(np.maximum(sq - mean * mean, 0.0))
    fine = cv2.GaussianBlur(img, (0, 0), s_min, borderType=cv2.BORDER_REFLECT)
    fp_min = cv2.erode(_blocks(fine, step, "min"), u8, borderType=cv2.BORDER_REFLECT)
    fp_max = cv2.dilate(_blocks(fine, step, "max"), u8, borderType=cv2.BORDER_REFLECT)
    dark = [_disc_mean(_blocks((img < lv).astype(np.float32), step, "mean"), disc) for lv in DARK_LEVELS]
    grad = np.hypot(_sobel(fine, 1, 0), _sobel(fine, 0, 1))
    log = np.abs(cv2.Laplacian(cv2.GaussianBlur(img, (0, 0), 2 * s_min), cv2.CV_32F))
    fp_grad = cv2.dilate(_blocks(grad, step, "max"), u8, borderType=cv2.BORDER_REFLECT)
    fp_log = cv2.dilate(_blocks(log, step, "max"), u8, borderType=cv2.BORDER_REFLECT)
    # image axes: column = +x (east), row = -y (north up); azimuth clockwise from north
    az = math.radians(sun_azimuth_deg)
    ux, uy = math.sin(az), -math.cos(az)  # towards the sun in (col, row) steps
    deriv = []
    for s in (s_min, r_px / 2.0):
        sm = cv2.GaussianBlur(img, (0, 0), max(s, 0.5), borderType=cv2.BORDER_REFLECT)
        deriv.append(((_sobel(sm, 1, 0) * ux + _sobel(sm, 0, 1) * uy) * float(s)).astype(np.float32))
    fp_deriv = _disc_mean(_blocks(deriv[1], step, "mean"), disc)  # the coarse one's footprint mean
    sun = np.full((gh, gw), sun_elevation_deg, np.float32)
    out += [mean, std, fp_min, fp_max, *dark, fp_grad, fp_log, deriv[0][at], deriv[1][at], fp_deriv, sun]
    return np.stack(out, axis=-1).astype(np.float32)
