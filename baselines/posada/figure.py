"""Stage figure of the reference pipeline, like the seed thesis' Figures 4.1-4.5."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle
from skimage.segmentation import find_boundaries

from hdabench.baselines.posada.result import PosadaResult
from hdabench.model.scene import TruthLayers
from hdabench.util.figure import save_figure


def stage_figure(res: PosadaResult, title: str, out: str | Path) -> Path:
    """Six panels: enhanced image, superpixels, labels, quadtree, occupancy grid, sites."""
    fig, axes = plt.subplots(2, 3, figsize=(15, 10.4), constrained_layout=True)
    ax = axes.ravel()
    h, w = res.enhanced.shape
    ax[0].imshow(res.image01, cmap="gray")
    ax[0].set_title("input frame (normalised)")
    ax[1].imshow(res.enhanced, cmap="gray")
    bnd = find_boundaries(res.labels, mode="thin")
    over = np.zeros((h, w, 4))
    over[bnd] = (1.0, 0.85, 0.0, 1.0)
    ax[1].imshow(over)
    ax[1].set_title(f"CLAHE + SLICO superpixels (k={res.labels.max() + 1}, S={res.grid_interval_px:.0f} px)")
    cls = np.zeros((h, w, 3))
    lab = res.labels
    cls[res.cond.accepted[lab]] = (0.2, 0.8, 0.3)
    cls[res.cond.dark[lab]] = (0.1, 0.1, 0.5)
    cls[res.cond.bright[lab]] = (1.0, 0.9, 0.3)
    cls[res.cond.small[lab] & ~res.cond.dark[lab] & ~res.cond.bright[lab]] = (0.5, 0.5, 0.5)
    ax[2].imshow(res.enhanced, cmap="gray")
    ax[2].imshow(cls, alpha=0.45)
    ax[2].set_title(
        f"labels: kept (green), dark < {res.cond.dark_threshold:.2f} (blue), bright > "
        f"{res.cond.bright_threshold:.2f} (yellow)"
    )
    ax[3].imshow(res.enhanced, cmap="gray")
    segs = []
    for r, c, s in res.quadtree.leaves(min_px=4):
        if r >= h or c >= w:
            continue
        segs += [[(c, r), (c + s, r)], [(c, r), (c, r + s)]]
    ax[3].add_collection(LineCollection(segs, colors="cyan", linewidths=0.3))
    ax[3].set_title(f"quadtree (dynamic range > {res.quadtree.limit:g} splits; leaves >= 4 px drawn)")
    ax[4].imshow(res.free, cmap="gray")
    ax[4].set_title(f"occupancy grid: free {res.free.mean():.1%} (white)")
    ax[5].imshow(res.image01, cmap="gray")
    safe = np.zeros((h, w, 4))
    safe[res.safety >= 0.5] = (0.1, 0.9, 0.2, 0.35)
    ax[5].imshow(safe)
    for n, site in enumerate(res.sites):
        ax[5].add_patch(Circle((site.col, site.row), res.vfde_radius_px, fill=False, ec="red", lw=1.2))
        ax[5].text(site.col, site.row, str(n + 1), color="red", ha="center", va="center", fontsize=10)
    ax[5].set_title(f"safe centres (green) and top {len(res.sites)} sites with VFDE (red)")
    for a in ax:
        a.set_xlim(0, w)
        a.set_ylim(h, 0)
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(f"{title}: posada 2D branch ({res.times_s.get('total', 0):.2f} s)")
    return save_figure(fig, out, dpi=90)


def terrain_figure(res: PosadaResult, title: str, out: str | Path, truth: TruthLayers | None = None) -> Path:
    """The 3D branch (like the seed thesis' Fig. 3.11 and 4.24-4.25): the point cloud from
    above and from the side with the camera centres, the reconstructed DEM, and the 3D
    slope and roughness maps beside the truth ones."""
    t3 = res.terrain
    if t3 is None:
        raise ValueError("no 3D branch in this result")
    cl = t3.cloud
    fig, axes = plt.subplots(2, 4, figsize=(20, 10), constrained_layout=True)
    ax = axes.ravel()
    p, cams = cl.points, cl.centres_refined
    sc = ax[0].scatter(p[:, 0], p[:, 1], c=p[:, 2], s=1, cmap="terrain")
    ax[0].plot(cams[:, 0], cams[:, 1], "r.-", ms=4, lw=0.8, label="camera centres")
    ax[0].set_aspect("equal")
    ax[0].legend(loc="lower right", fontsize=8)
    ax[0].set_title(f"sparse cloud, top view ({len(p)} points; x east, y north, m)")
    fig.colorbar(sc, ax=ax[0], shrink=0.7, label="z (m)")
    heading = cams[-1, :2] - cams[0, :2]
    heading = heading / (np.linalg.norm(heading) or 1.0)
    along = lambda xy: xy @ heading  # noqa: E731
    ax[1].scatter(along(p[:, :2]), p[:, 2], s=1, c="0.3")
    ax[1].plot(along(cams[:, :2]), cams[:, 2], "r.-", ms=4, lw=0.8)
    ax[1].set_title("side view along the flight (m)")
    ax[1].set_xlabel("distance along the ground track (m)")
    ax[1].set_ylabel("z (m)")

    def panel(a: Any, img: Any, name: str, cmap: str, vmax: float | None = None) -> None:
        im = a.imshow(img, cmap=cmap, vmin=0 if vmax is not None else None, vmax=vmax)
        a.set_title(name)
        a.set_xticks([])
        a.set_yticks([])
        fig.colorbar(im, ax=a, shrink=0.7)

    cov = float(np.isfinite(t3.dem).mean())
    panel(ax[2], t3.dem, f"3D DEM (m; {cov:.0%} of the grid reconstructed)", "terrain")
    panel(ax[3], t3.score, "3D safety score (>= 0.5 safe; NaN grey)", "RdYlGn", 1.0)
    lander_slope = 20.0
    panel(ax[4], t3.slope_deg, "3D footprint slope (deg)", "magma", lander_slope)
    panel(ax[5], t3.roughness_m, "3D footprint roughness (m)", "magma", 1.0)
    if truth is not None:
        panel(ax[6], truth.slope_deg, f"truth slope (deg, {truth.definition})", "magma", lander_slope)
        panel(ax[7], truth.roughness_m, "truth roughness (m)", "magma", 1.0)
    else:
        ax[6].axis("off")
        ax[7].axis("off")
    times = ", ".join(f"{k} {v:.1f} s" for k, v in t3.times_s.items())
    fig.suptitle(f"{title}: posada 3D branch ({times})")
    return save_figure(fig, out, dpi=80)
