"""``hdabench show``: a figure of one scene for a person to look at.

Panels: the rendered image, a hillshade of the DEM, the cast-shadow mask, the
truth safety overlay on the image, and the labelled rocks and craters; each map
has a scale bar.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Rectangle
from numpy.typing import NDArray

from hdabench.methods.contract import Site
from hdabench.model.scene import Scene
from hdabench.util.figure import save_figure


def _scale_bar(ax: Any, gsd_m: float, shape: tuple[int, int]) -> None:
    width_m = shape[1] * gsd_m
    bar_m = 10 ** np.floor(np.log10(width_m / 4))
    bar_m *= 5 if width_m / bar_m >= 20 else (2 if width_m / bar_m >= 8 else 1)
    px = bar_m / gsd_m
    x0, y0 = shape[1] * 0.05, shape[0] * 0.93
    ax.add_patch(Rectangle((x0, y0), px, shape[0] * 0.012, color="white", ec="black", lw=0.5))
    ax.text(
        x0 + px / 2,
        y0 - shape[0] * 0.02,
        f"{bar_m:g} m",
        color="white",
        ha="center",
        va="bottom",
        fontsize=8,
        bbox={"facecolor": "black", "alpha": 0.5, "pad": 1, "lw": 0},
    )


def hillshade(
    dem_m: NDArray[np.floating], gsd_m: float, azimuth_deg: float = 315.0, elevation_deg: float = 45.0
) -> NDArray[np.float64]:
    """Lambertian hillshade in [0, 1] of a DEM for display."""
    from hdabench.render.photometry import sun_vector, surface_normals

    n = surface_normals(np.nan_to_num(dem_m, nan=float(np.nanmean(dem_m))), gsd_m)
    return np.clip(n @ sun_vector(90.0 - elevation_deg, azimuth_deg), 0, 1)


def show_scene(scene: Scene, out: str | Path) -> Path:
    """Write a PNG figure of ``scene`` to ``out`` (atomically)."""
    t = scene.truth
    fig, axes = plt.subplots(2, 3, figsize=(15, 10.4), constrained_layout=True)
    ax = axes.ravel()
    img = scene.image
    lo, hi = np.percentile(img, [0.5, 99.5])
    ax[0].imshow(img, cmap="gray", vmin=lo, vmax=hi)
    ax[0].set_title(
        f"image (sun elevation {scene.sun.elevation_deg:.0f}°, azimuth {scene.sun.azimuth_deg:.0f}°)"
    )
    ax[1].imshow(hillshade(t.dem_m, scene.gsd_m), cmap="gray")
    ax[1].set_title("DEM hillshade")
    ax[2].imshow(t.shadow, cmap="gray_r")
    ax[2].set_title(f"cast shadow ({t.shadow.mean():.1%} of the scene)")
    ax[3].imshow(img, cmap="gray", vmin=lo, vmax=hi)
    over = np.zeros((*img.shape, 4))
    over[t.safe] = (0.1, 0.9, 0.2, 0.35)
    over[t.valid & ~t.safe] = (1.0, 0.1, 0.1, 0.35)
    ax[3].imshow(over)
    ax[3].set_title(
        f"truth for {t.lander} ({t.definition}): green safe {t.safe[t.valid].mean():.1%}, red unsafe"
    )
    slope = np.ma.masked_invalid(t.slope_deg)
    im = ax[4].imshow(slope, cmap="magma", vmin=0, vmax=20)
    fig.colorbar(im, ax=ax[4], shrink=0.7, label="footprint slope (deg)")
    ax[4].set_title("truth slope")
    ax[5].imshow(img, cmap="gray", vmin=lo, vmax=hi)
    for x, y, d in zip(scene.craters.x, scene.craters.y, scene.craters.diameter_m, strict=True):
        if d >= 1.0:
            ax[5].add_patch(Circle((x, y), d / 2 / scene.gsd_m, fill=False, ec="cyan", lw=0.6))
    ax[5].scatter(
        scene.rocks.x,
        scene.rocks.y,
        s=np.clip(scene.rocks.diameter_m * 20, 1, 40),
        c="yellow",
        marker="o",
        linewidths=0,
    )
    ax[5].set_title(f"labels: {len(scene.craters)} craters (>= 1 m circled), {len(scene.rocks)} rocks")
    for a in ax:
        a.set_xlim(0, img.shape[1])
        a.set_ylim(img.shape[0], 0)
        a.set_xticks([])
        a.set_yticks([])
        _scale_bar(a, scene.gsd_m, img.shape)
    fig.suptitle(f"{scene.id}  ({scene.body}, {scene.gsd_m:g} m/px, {img.shape[0]}x{img.shape[1]} px)")
    return save_figure(fig, out, dpi=90)


def show_detection(
    scene: Scene, safety: NDArray[np.floating], sites: tuple[Site, ...], method: str, out: str | Path
) -> Path:
    """Two panels: a method's safety map and sites, next to the truth, on the scene image."""
    t = scene.truth
    fig, axes = plt.subplots(1, 2, figsize=(14, 7.4), constrained_layout=True)
    img = scene.image
    lo, hi = np.percentile(img, [0.5, 99.5])
    for ax, mask, title in (
        (axes[0], safety >= 0.5, f"{method}: safety >= 0.5 (green) and its sites"),
        (axes[1], t.safe, f"truth ({t.lander}, {t.definition}): safe centres"),
    ):
        ax.imshow(img, cmap="gray", vmin=lo, vmax=hi)
        over = np.zeros((*img.shape, 4))
        over[mask] = (0.1, 0.9, 0.2, 0.35)
        ax.imshow(over)
        for n, s in enumerate(sites):
            ok = bool(
                t.safe[
                    min(max(round(s.row), 0), img.shape[0] - 1), min(max(round(s.col), 0), img.shape[1] - 1)
                ]
            )
            ax.plot(s.col, s.row, marker="o", ms=9, mfc="none", mec="lime" if ok else "red", mew=2)
            ax.text(s.col + 8, s.row, str(n + 1), color="white", fontsize=9)
        ax.set_title(title)
        ax.set_xticks([])
        ax.set_yticks([])
        _scale_bar(ax, scene.gsd_m, img.shape)
    fig.suptitle(f"{scene.id}: sites ringed green when truly safe, red when not")
    return save_figure(fig, out, dpi=80)
