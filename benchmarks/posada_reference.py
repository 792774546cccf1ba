"""The posada 2D branch as 0.1.1 (version 3) computed it, in NumPy: the reference the
numba stages (``hdabench.baselines.posada.kernels``) must equal bit for bit, and the
"before" that ``bench_posada.py`` times in the same run.

Only the stages that changed are written out here; SLICO, the superpixel statistics,
the conditionals and the site scoring are the package's own (unchanged) functions.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada import stages
from hdabench.baselines.posada.config import PosadaConfig
from hdabench.model.landers import get_lander


def normalise(image: NDArray[Any]) -> tuple[NDArray[np.float32], bool]:
    x = np.asarray(image, dtype=np.float64)
    finite = np.isfinite(x)
    if not finite.any():
        return np.zeros(x.shape, np.float32), False
    if not finite.all():
        x = np.where(finite, x, np.median(x[finite]))
    step = max(1, int(math.sqrt(x.size / 250_000)))
    lo, hi = np.percentile(x[::step, ::step], [0.1, 99.9])
    if not hi > lo:
        return np.zeros(x.shape, np.float32), False
    return np.clip((x - lo) / (hi - lo), 0.0, 1.0).astype(np.float32), True


def enhance(img01: NDArray[np.float32], cfg: PosadaConfig) -> NDArray[np.float32]:
    clahe = cv2.createCLAHE(clipLimit=cfg.clahe_clip_limit, tileGridSize=(cfg.clahe_tiles, cfg.clahe_tiles))
    u16 = np.rint(img01 * 65535.0).astype(np.uint16)
    return (clahe.apply(u16).astype(np.float32) / 65535.0).astype(np.float32)


def _pool2(a: NDArray[np.float32], op: Any) -> NDArray[np.float32]:
    if a.shape[0] % 2 or a.shape[1] % 2:
        a = np.pad(a, ((0, a.shape[0] % 2), (0, a.shape[1] % 2)), mode="edge")
    return op(op(a[0::2, 0::2], a[0::2, 1::2]), op(a[1::2, 0::2], a[1::2, 1::2]))


def quadtree_ranges(enh: NDArray[np.float32], cfg: PosadaConfig) -> dict[int, NDArray[np.float32]]:
    h, w = enh.shape
    side = 1 << max(0, math.ceil(math.log2(max(h, w, cfg.quadtree_min_px))))
    mx = mn = np.asarray(enh, dtype=np.float32)
    s, ranges = 1, {}
    while True:
        if s >= cfg.quadtree_min_px:
            ranges[s] = mx - mn
        if s >= side:
            break
        mx, mn = _pool2(mx, np.maximum), _pool2(mn, np.minimum)
        s *= 2
    return ranges


def occupancy(
    ranges: dict[int, NDArray[np.float32]], limit: float, labels: NDArray[np.int32],
    cond: stages.Conditionals, enh: NDArray[np.float32], cfg: PosadaConfig,
) -> NDArray[np.bool_]:  # fmt: skip
    h, w = labels.shape
    want = cfg.free_leaf_px
    s = want if want in ranges else min(ranges, key=lambda k: abs(k - want))
    free = np.repeat(np.repeat(ranges[s] <= limit, s, axis=0), s, axis=1)[:h, :w] & cond.accepted[labels]
    if cfg.pixel_dark_mask:
        free &= enh >= cond.dark_threshold
    return free


def safety_and_peaks(
    free: NDArray[np.bool_], r_fp: float, r_vfde: float
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.int32], NDArray[np.int64], NDArray[np.bool_]]:
    """Safety, distance, safe-region labels and areas, and the peak mask (0.1.1's stage)."""
    padded = np.pad(free.astype(np.uint8), 1)
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
    safety = np.clip(dist / (2.0 * r_fp), 0.0, 1.0).astype(np.float32)
    fits = dist >= r_vfde
    _, safe_lab, st, _ = cv2.connectedComponentsWithStats((dist >= r_fp).astype(np.uint8), connectivity=4)
    peaks = fits & (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8)))
    return safety, dist.astype(np.float32), safe_lab, st[:, cv2.CC_STAT_AREA], peaks


def pipeline(image: NDArray[Any], gsd_m: float, lander_name: str = "nova-c") -> dict[str, Any]:
    """Version 3 of the 2D branch as 0.1.1 ran it: its maps and peak mask."""
    cfg = PosadaConfig(slic_work_px=512)
    lander = get_lander(lander_name)
    img01, _ = normalise(image)
    enh = enhance(img01, cfg)
    labels, _, work, work_labels = stages.superpixels(enh, cfg)
    st = stages.superpixel_stats(work, work_labels, labels.shape)
    cond = stages.conditionals(st, labels.size, cfg)
    free = occupancy(quadtree_ranges(enh, cfg), cfg.quadtree_range, labels, cond, enh, cfg)
    r_fp = lander.footprint_diameter_m / 2.0 / gsd_m
    r_vfde = r_fp + cfg.dispersion_sigmas * lander.dispersion_sigma_m / gsd_m
    safety, dist, _, _, peaks = safety_and_peaks(free, r_fp, r_vfde)
    maps = {"image01": img01, "enhanced": enh, "free": free, "safety": safety, "distance_px": dist}
    return {**maps, "peaks": peaks}
