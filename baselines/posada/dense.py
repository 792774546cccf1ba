"""Dense terrain from the descent frames: a multi-view plane sweep in object space.

The sparse cloud of :mod:`.sfm` holds a few thousand points over a landing area of 10^4 m^2,
too few for a DEM at the lander's scale. With the frames' poses refined by the bundle
adjustment, the height of every ground cell can be searched directly: for each candidate
height around a prior surface, every selected frame is resampled onto the ground grid at
that height (an orthoimage, cv2.remap), and the candidate is scored by the zero-mean
normalised cross-correlation (ZNCC) of the frames' orthoimages with the reference frame's
over a small window. The best height per cell, refined by a parabola through the costs
around it, is the DEM (Collins 1996, the space-sweep approach; Gallup et al. 2007 for
sweeping planes at heights rather than depths). Cells whose best correlation is weak
(shadow, no texture) or that too few frames see are left NaN, and so are cells far from
the median of their neighbourhood: in version 4 about 1 % of the cells were more than
0.5 m off and held half of the squared error, most of them at the edges of the
reconstructed area and of its holes, where the ZNCC window is half outside it.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from hdabench.baselines.posada.config import PosadaConfig
from hdabench.baselines.posada.terrain3d import grid_to_map, upsample_cells
from hdabench.model.scene import DescentFrame

Pose = tuple[NDArray[np.float64], NDArray[np.float64]]


def _norm_frame(image: NDArray[np.float32], blur_px: float) -> NDArray[np.float32]:
    """A frame as float32 in [0, 1] (0.5 / 99.5 percentiles), low-passed by ``blur_px`` (sigma)
    so that resampling it at a coarser ground spacing does not alias."""
    step = max(1, int(math.sqrt(image.size / 250_000)))
    lo, hi = np.percentile(image[::step, ::step], [0.5, 99.5])
    x = np.clip((image - lo) / max(float(hi - lo), 1e-12), 0.0, 1.0).astype(np.float32)
    if blur_px > 0.3:
        x = cv2.GaussianBlur(x, (0, 0), blur_px)
    return x


def _reference(
    frames: tuple[DescentFrame, ...],
    poses: list[Pose],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    Z: NDArray[np.float64],
) -> int:
    """The reference view: the last (closest, finest) frame that sees at least 98 % of the
    landing area; where none does, the one that sees most of it. (The last frames of a
    glide see only the middle of the area.)"""
    s = (slice(None, None, 16), slice(None, None, 16))
    pts = np.stack([X[s].ravel(), Y[s].ravel(), Z[s].ravel()])
    seen = []
    for f, (R, t) in zip(frames, poses, strict=True):
        pc = R @ pts + t[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = f.K[0, 0] * pc[0] / pc[2] + f.K[0, 2]
            v = f.K[1, 1] * pc[1] / pc[2] + f.K[1, 2]
        h, w = f.image.shape
        seen.append(float(np.mean((pc[2] > 0) & (u >= 0) & (u <= w) & (v >= 0) & (v <= h))))
    full = [i for i, s_ in enumerate(seen) if s_ >= 0.98]
    return full[-1] if full else int(np.argmax(seen))


def _box(a: NDArray[np.float32], k: int) -> NDArray[np.float32]:
    return np.asarray(
        cv2.boxFilter(a, cv2.CV_32F, (k, k), normalize=True, borderType=cv2.BORDER_REFLECT), np.float32
    )


def plane_sweep(
    frames: tuple[DescentFrame, ...],
    poses: list[Pose],
    prior_m: NDArray[np.float32],
    transform: tuple[float, ...],
    gsd_m: float,
    cfg: PosadaConfig,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """DEM (m, NaN = not reconstructed) and best ZNCC on the scene grid.

    ``prior_m``: a rough surface on the scene grid (no NaN), the centre of the search;
    heights from ``prior - dense_range_m`` to ``prior + dense_range_m`` in steps of
    ``dense_step_m`` are tried at cells of ``dense_cell_m``.
    """
    shape = prior_m.shape
    f = max(1, round(cfg.dense_cell_m / gsd_m))
    ch, cw = math.ceil(shape[0] / f), math.ceil(shape[1] / f)
    rows = (np.arange(ch) * f + (f - 1) / 2.0).astype(np.float64)
    cols = (np.arange(cw) * f + (f - 1) / 2.0).astype(np.float64)
    R, C = np.meshgrid(rows, cols, indexing="ij")
    X, Y = grid_to_map(R, C, transform)
    prior = cv2.resize(prior_m.astype(np.float32), (cw, ch), interpolation=cv2.INTER_AREA).astype(np.float64)
    sweeper = _Sweeper(frames, poses, X, Y, prior, f * gsd_m, cfg)

    # coarse to fine: the whole range at three steps, then one coarse step either side of
    # the coarse answer at the fine step
    coarse = 3 * cfg.dense_step_m
    z1, _, good1 = sweeper.sweep(
        prior, np.arange(-cfg.dense_range_m, cfg.dense_range_m + 1e-9, coarse), coarse
    )
    centre = np.where(good1, z1, prior)
    if cfg.dense_median:
        centre = cv2.medianBlur(centre.astype(np.float32), 3).astype(np.float64)
    z, zncc_best, good = sweeper.sweep(
        centre, np.arange(-coarse, coarse + 1e-9, cfg.dense_step_m), cfg.dense_step_m
    )
    good &= good1
    if cfg.dense_median:
        # spikes (a wrong correlation peak) are single cells: a 3 x 3 median removes them
        z = cv2.medianBlur(np.where(good, z, centre).astype(np.float32), 3).astype(np.float64)
    good = drop_outliers(z, good, prior, cfg)
    z32 = np.where(good, z, np.nan).astype(np.float32)
    # back to the scene grid: cell values at cell centres, bilinear between them
    dem = upsample_cells(z32, f, shape)
    score = upsample_cells(np.where(good, zncc_best, np.nan).astype(np.float32), f, shape)
    return dem, score


def drop_outliers(
    z: NDArray[np.float64], good: NDArray[np.bool_], prior: NDArray[np.float64], cfg: PosadaConfig
) -> NDArray[np.bool_]:
    """``good`` less the cells more than ``dense_outlier_m`` (m) from the median of their
    ``dense_outlier_cells`` square neighbourhood, cells not ``good`` taken at ``prior`` (a
    wrong correlation peak is a blob of a few cells; relief as wide as the window stays).

    The square's median is taken separably, the median along columns of the medians along
    rows (Tukey's median of medians; 5x faster than the square's own median, 0.09 s against
    0.44 s for 512 x 512 cells), which is as robust to a blob of a few cells."""
    if cfg.dense_outlier_m <= 0:
        return good
    k = cfg.dense_outlier_cells | 1
    filled = np.where(good, z, prior).astype(np.float32)
    rows = ndimage.median_filter(filled, size=(1, k), mode="nearest")
    med = ndimage.median_filter(rows, size=(k, 1), mode="nearest")
    return good & (np.abs(z - med) <= cfg.dense_outlier_m)


class _Sweeper:
    """The plane sweep over a grid of cells (map X, Y; m): the frames it matches, each
    normalised and blurred to the cell size, and each frame's camera coordinates of the
    cells at height 0."""

    def __init__(
        self,
        frames: tuple[DescentFrame, ...],
        poses: list[Pose],
        X: NDArray[np.float64],
        Y: NDArray[np.float64],
        prior: NDArray[np.float64],
        cell_m: float,
        cfg: PosadaConfig,
    ) -> None:
        n = len(frames)
        self.frames, self.poses, self.cfg = frames, poses, cfg
        self.last, self.wide = n - 1, _reference(frames, poses, X, Y, prior)
        k = min(n, cfg.dense_frames)
        spread = [round(i * (n - 1) / (k - 1)) for i in range(k)] if k > 1 else [0]
        self.pick = list(dict.fromkeys([*spread, self.wide, self.last]))
        self.imgs = {}
        for i in self.pick:
            Rm, t = poses[i]
            depth = float(
                np.median((Rm @ np.stack([X.ravel()[::97], Y.ravel()[::97], prior.ravel()[::97]]))[2] + t[2])
            )
            gsd_frame = depth / frames[i].K[0, 0]
            self.imgs[i] = _norm_frame(
                frames[i].image, 0.5 * cell_m / gsd_frame if gsd_frame < cell_m else 0.0
            )
        self.win = cfg.dense_window_cells | 1
        self.shape = X.shape
        # camera coordinates of the cells are R [X, Y, Z] + t; only Z changes between candidate
        # heights, so R [X, Y, 0] + t is computed once per frame
        xy = np.stack([X, Y])
        self.flat = {i: np.einsum("ij,jrc->irc", poses[i][0][:, :2], xy) + poses[i][1][:, None, None]
                     for i in self.pick}  # fmt: skip

    def ortho(self, i: int, Z: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
        """Frame ``i`` sampled at the cells at heights ``Z``, and where it sees them."""
        K = self.frames[i].K
        pc = self.flat[i] + self.poses[i][0][:, 2][:, None, None] * Z
        u = (K[0, 0] * pc[0] / pc[2] + K[0, 2] - 0.5).astype(np.float32)  # COLMAP to OpenCV pixels
        v = (K[1, 1] * pc[1] / pc[2] + K[1, 2] - 0.5).astype(np.float32)
        h, w = self.imgs[i].shape
        inside = (pc[2] > 0) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
        out = np.asarray(
            cv2.remap(self.imgs[i], u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), np.float32
        )
        return out, inside

    def cost(self, Z: NDArray[np.float64]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """The mean 1 - ZNCC of the frames against the reference at heights ``Z`` (2 where no
        frame compares) and the number of frames compared, per cell."""
        cfg, win, last, wide = self.cfg, self.win, self.last, self.wide
        views = {i: self.ortho(i, Z) for i in self.pick}
        # the reference of a cell: the last frame (the finest view) where it sees the
        # cell, else the last frame that sees the whole area
        use_last = views[last][1]
        a = np.where(use_last, views[last][0], views[wide][0])
        a_in = use_last | views[wide][1]
        ma = _box(a, win)
        va = _box(a * a, win) - ma * ma
        total = np.zeros(self.shape, np.float32)
        count = np.zeros(self.shape, np.float32)
        for i in self.pick:
            b, b_in = views[i]
            if i == last:
                b_in = b_in & ~use_last
            elif i == wide:
                b_in = b_in & use_last
            mb = _box(b, win)
            vb = _box(b * b, win) - mb * mb
            cov = _box(a * b, win) - ma * mb
            zncc = cov / np.sqrt(np.maximum(va * vb, 1e-12))
            ok = b_in & a_in & (vb > cfg.dense_min_var) & (va > cfg.dense_min_var)
            total += np.where(ok, 1.0 - zncc, 0.0)
            count += ok
        return np.where(count > 0, total / np.maximum(count, 1), 2.0), count

    def sweep(
        self, centre: NDArray[np.float64], offsets: NDArray[np.float64], step: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Heights centre + offsets per cell: best height (parabola-refined), its ZNCC, and
        whether it is a trusted interior minimum."""
        cfg = self.cfg
        ch, cw = self.shape
        costs = np.empty((len(offsets), ch, cw), np.float32)
        seen = np.zeros((len(offsets), ch, cw), np.uint8)
        for li, off in enumerate(offsets):
            costs[li], count = self.cost(centre + off)
            seen[li] = np.minimum(count, 255).astype(np.uint8)
        best = np.argmin(costs, axis=0)
        r_i, c_i = np.indices(best.shape)
        c0 = costs[best, r_i, c_i]
        lo = costs[np.maximum(best - 1, 0), r_i, c_i]
        hi = costs[np.minimum(best + 1, len(offsets) - 1), r_i, c_i]
        denom = lo - 2 * c0 + hi
        interior = (best > 0) & (best < len(offsets) - 1) & (denom > 1e-6)
        frac = np.where(interior, 0.5 * (lo - hi) / np.where(interior, denom, 1.0), 0.0)
        z = centre + offsets[best] + np.clip(frac, -0.5, 0.5) * step
        zncc_best = (1.0 - c0).astype(np.float64)
        good = (
            interior & (zncc_best >= cfg.dense_min_zncc) & (seen[best, r_i, c_i] >= cfg.dense_min_views - 1)
        )
        return z, zncc_best, good
