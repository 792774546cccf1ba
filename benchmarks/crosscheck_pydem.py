"""Cross-check of hdabench ``pads`` truth against pydem's ALHAT-style ``dhd`` (issue 10).

    .venv/bin/python benchmarks/crosscheck_pydem.py [--size 384] [--seed 3] [--figure PNG]

pydem (``../shared/peers/pydem``, MIT, read-only; this script skips with a reason where it is
absent) is another team's implementation of deterministic hazard detection for a 4-pad
lander. On pydem's own rocky terrain (``rocky_terrain(shape, res=0.1, k=0.15, dmax=1.5,
dmin=0.15)``, ``RandomState(seed)``) with the ``alhat`` profile (3 m, 0.3 m pads, 10 deg,
0.3 m), it prints:

1. agreement of our safe map with dhd (``negative_rghns_unsafe=False``) on the centres both
   evaluate, each direction of disagreement, the slope class agreement and the slope
   differences;
2. the speed of both on the same DEM (after a warm-up compile), and their ratio;
3. the disagreement broken down by cause. The definitions differ in four choices:
   ``P`` pad placement and quantisation (ours: pad centres on a ring of (D - d) / 2 =
   13.5 px, truncated towards the centre; pydem: a midpoint circle of 14 px),
   ``O`` orientation set (ours: 10 deg steps; pydem: every point of that circle),
   ``R`` roughness region (ours: the footprint disk; pydem: inside the pad polygon),
   ``S`` resting plane (ours: the upper-hull facet over the centre, the steepest of tied ones;
   pydem: every triangle of pads with the fourth pad not above it).
   A configurable implementation here (written for this check, numba) evaluates every mix;
   with all four of pydem's choices it must reproduce dhd, and each choice switched back to
   ours shows what that choice alone changes. Each disagreeing centre of ours is attributed
   to the first choice (in the order P, O, R, S) whose switch to pydem's fixes it.
4. a figure of where the disagreements are, coloured by cause (``--figure``).

The decisions (defect or deliberate definition) are in ``docs/truth.md``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit, prange

from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.truth.footprint import disk_mask

PEERS = Path(__file__).resolve().parents[2] / "shared" / "peers" / "pydem"
GSD = 0.1
CAUSES = ("P", "O", "R", "S")
NAMES = {
    "P": "pad placement and quantisation",
    "O": "orientation set",
    "R": "roughness region",
    "S": "resting-plane choice",
}


def _midpoint_circle(radius: int) -> np.ndarray:
    """Integer (row, col) points of a rasterised circle, sorted by angle (midpoint algorithm;
    the same raster pydem uses, written here from the textbook algorithm)."""
    pts = set()
    x, y, d = 0, radius, 1 - radius
    while x <= y:
        for a, b in ((x, y), (y, x), (y, -x), (x, -y), (-x, -y), (-y, -x), (-y, x), (-x, y)):
            pts.add((a, b))
        if d < 0:
            d += 2 * x + 3
        else:
            d += 2 * (x - y) + 5
            y -= 1
        x += 1
    arr = np.array(sorted(pts, key=lambda p: math.atan2(p[1], p[0])), np.int64)
    return np.stack([-arr[:, 1], arr[:, 0]], axis=1)  # (row, col)


def pad_sets(placement: str, orientations: str) -> np.ndarray:
    """Pad offsets (n_orient, 4, 2) as (drow, dcol) for a choice of placement and orientations."""
    circle = _midpoint_circle(14)
    circle_az = np.array([math.atan2(c, -r) for r, c in circle])  # azimuth of each circle point
    angles = circle_az if orientations == "pydem" else np.radians(np.arange(0.0, 90.0, 10.0))
    out = []
    for a in angles:
        az = a + np.arange(4) * np.pi / 2
        if placement == "pydem":  # the circle point nearest each pad azimuth
            idx = [int(np.argmin(np.abs(np.angle(np.exp(1j * (circle_az - b)))))) for b in az]
            out.append(circle[idx])
        else:
            ring = 15.0 - 1.5
            out.append(np.stack([np.trunc(-ring * np.cos(az)), np.trunc(ring * np.sin(az))], axis=1))
    return np.asarray(out, np.int64)


@njit
def _inside_polygon(pads: np.ndarray, r: int) -> np.ndarray:
    """Offsets strictly inside the quadrilateral of the 4 pads (in pad order), as (m, 2)."""
    pts = []
    for i in range(-r, r + 1):
        for j in range(-r, r + 1):
            pos = neg = 0
            for m in range(4):
                y0, x0 = pads[(m + 3) % 4, 0], pads[(m + 3) % 4, 1]
                y1, x1 = pads[m, 0], pads[m, 1]
                cross = (x1 - x0) * (i - y0) - (y1 - y0) * (j - x0)
                pos += cross > 0
                neg += cross < 0
            if pos == 4 or neg == 4:
                pts.append((i, j))
    out = np.zeros((len(pts), 2), np.int64)
    for k in range(len(pts)):
        out[k, 0], out[k, 1] = pts[k]
    return out


def regions(pads: np.ndarray, region: str) -> list[np.ndarray]:
    """Roughness offsets per orientation: the footprint disk, or inside the pad polygon."""
    if region == "disk":
        m = disk_mask(15.0)
        d = np.argwhere(m > 0) - 15
        return [d.astype(np.int64)] * len(pads)
    return [_inside_polygon(p, 15) for p in pads]


@njit
def _carries(ya, xa, yb, xb, yc, xc):  # type: ignore[no-untyped-def]
    """The xy triangle contains the centre (0, 0), boundary included."""
    d1 = (xb - xa) * (0 - ya) - (yb - ya) * (0 - xa)
    d2 = (xc - xb) * (0 - yb) - (yc - yb) * (0 - xb)
    d3 = (xa - xc) * (0 - yc) - (ya - yc) * (0 - xc)
    eps = 1e-12
    return not ((d1 < -eps or d2 < -eps or d3 < -eps) and (d1 > eps or d2 > eps or d3 > eps))


@njit(parallel=True)
def _evaluate(z, zpad, pads, reg, reg_n, mode, out_slope, out_rough):  # type: ignore[no-untyped-def]
    """Worst slope (deg) and roughness (m) over orientations at every interior centre.

    z, zpad: float64 heights and pad-disk maxima (metres); pads (k, 4, 2) offsets; reg
    (k, m, 2) roughness offsets (first reg_n[k] used). ``mode`` 2 (pydem): every triangle
    of pads with the fourth pad not above its plane; else the highest triangle over the
    centre among those containing it (the upper-hull facet there): mode 0 (pads-v1) the
    steepest of tied ones, mode 1 (pads-v2) every tied one that is a hull facet.
    """
    nr, nc = z.shape
    r = 15
    k_n = pads.shape[0]
    for i in prange(r, nr - r):
        planes = np.zeros((4, 3))
        hull = np.zeros(4, np.bool_)
        carry = np.zeros(4, np.bool_)
        use = np.zeros(4, np.bool_)
        for j in range(r, nc - r):
            worst_s = -1.0
            worst_r = -1.0
            for k in range(k_n):
                zmax, zmin = -1e300, 1e300
                for m in range(4):
                    v = zpad[i + pads[k, m, 0], j + pads[k, m, 1]]
                    zmax, zmin = max(zmax, v), min(zmin, v)
                tol = 1e-4 * (zmax - zmin) + 1e-7
                for t in range(4):  # triangle t leaves out pad t
                    hull[t] = carry[t] = use[t] = False
                    a, b, c = (t + 1) % 4, (t + 2) % 4, (t + 3) % 4
                    ya, xa = pads[k, a, 0] * GSD_, pads[k, a, 1] * GSD_
                    yb, xb = pads[k, b, 0] * GSD_, pads[k, b, 1] * GSD_
                    yc, xc = pads[k, c, 0] * GSD_, pads[k, c, 1] * GSD_
                    za = zpad[i + pads[k, a, 0], j + pads[k, a, 1]]
                    zb = zpad[i + pads[k, b, 0], j + pads[k, b, 1]]
                    zc = zpad[i + pads[k, c, 0], j + pads[k, c, 1]]
                    det = (xb - xa) * (yc - ya) - (xc - xa) * (yb - ya)
                    if abs(det) < 1e-12:
                        continue
                    gx = ((zb - za) * (yc - ya) - (zc - za) * (yb - ya)) / det
                    gy = ((xb - xa) * (zc - za) - (xc - xa) * (zb - za)) / det
                    h = za - gx * xa - gy * ya
                    yt, xt = pads[k, t, 0] * GSD_, pads[k, t, 1] * GSD_
                    zt = zpad[i + pads[k, t, 0], j + pads[k, t, 1]]
                    planes[t, 0], planes[t, 1], planes[t, 2] = h, gx, gy
                    hull[t] = zt <= h + gx * xt + gy * yt + tol
                    carry[t] = _carries(ya, xa, yb, xb, yc, xc)
                if mode == 2:
                    for t in range(4):
                        use[t] = hull[t]
                else:
                    best = -1e300
                    for t in range(4):
                        if carry[t]:
                            best = max(best, planes[t, 0])
                    steep, pick, fallback, fsteep = -1.0, -1, -1, -1.0
                    for t in range(4):
                        if carry[t] and planes[t, 0] >= best - tol:
                            g = planes[t, 1] ** 2 + planes[t, 2] ** 2
                            if hull[t] and g > steep:
                                steep, pick = g, t
                            if g > fsteep:
                                fsteep, fallback = g, t
                    if pick < 0:
                        pick = fallback
                    if pick >= 0:
                        use[pick] = True
                    if mode == 1 and steep >= 0:
                        for t in range(4):
                            use[t] = use[t] or (carry[t] and hull[t] and planes[t, 0] >= best - tol)
                for t in range(4):
                    if not use[t]:
                        continue
                    h, gx, gy = planes[t, 0], planes[t, 1], planes[t, 2]
                    g = math.sqrt(gx * gx + gy * gy)
                    s = math.degrees(math.atan(g))
                    if s > worst_s:
                        worst_s = s
                    cosk = 1.0 / math.sqrt(1.0 + g * g)
                    for q in range(reg_n[k]):
                        di, dj = reg[k, q, 0], reg[k, q, 1]
                        v = (z[i + di, j + dj] - (h + gx * dj * GSD_ + gy * di * GSD_)) * cosk
                        if v > worst_r:
                            worst_r = v
            out_slope[i, j] = worst_s if worst_s >= 0 else np.nan
            out_rough[i, j] = max(worst_r, 0.0)


GSD_ = GSD


def variant(z: np.ndarray, choice: dict[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """Slope and roughness maps of one mix of the four choices ('ours' or 'pydem' each)."""
    pads = pad_sets(choice["P"], choice["O"])
    regs = regions(pads, "disk" if choice["R"] == "ours" else "polygon")
    m = max(len(x) for x in regs)
    reg = np.zeros((len(regs), m, 2), np.int64)
    reg_n = np.array([len(x) for x in regs], np.int64)
    for k, x in enumerate(regs):
        reg[k, : len(x)] = x
    import cv2

    zpad = cv2.dilate(z.astype(np.float32), disk_mask(1.5)).astype(np.float64)
    slope = np.full(z.shape, np.nan)
    rough = np.full(z.shape, np.nan)
    mode = {"v1": 0, "ours": 1, "pydem": 2}[choice["S"]]
    _evaluate(z.astype(np.float64), zpad, pads, reg, reg_n, mode, slope, rough)
    return slope, rough


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=384)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--figure", default="out/crosscheck_pydem.png")
    args = ap.parse_args()
    if not PEERS.is_dir():
        print(f"skipped: pydem is not at {PEERS} (../shared/peers is absent in this clone)")
        return 0
    sys.path.insert(0, str(PEERS))
    import pydem.HazardDetection as hd  # noqa: N813 (pydem's own module name)
    from pydem.SyntheticTerrain import rocky_terrain

    lander = get_lander("alhat")
    dem = rocky_terrain(
        shape=(args.size, args.size),
        res=GSD,
        k=0.15,
        dmax=1.5,
        dmin=0.15,
        rng=np.random.RandomState(args.seed),
    ).astype(np.float32)
    kw = dict(rmpp=GSD, negative_rghns_unsafe=False, lander_type="square", dl=3.0, dp=0.3,
              scrit=np.radians(10), rcrit=0.3)  # fmt: skip
    hd.dhd(dem[:64, :64].copy(), **kw)  # compile
    for d in ("pads", "pads-v2"):
        compute_truth(dem[:64, :64], GSD, lander, d)
    t0 = time.perf_counter()
    _, p_slope, _, _, p_safe, p_indef = hd.dhd(dem, **kw)
    t_pydem = time.perf_counter() - t0
    t0 = time.perf_counter()
    v1 = compute_truth(dem, GSD, lander, "pads")
    t_v1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    ours = compute_truth(dem, GSD, lander, "pads-v2")
    t_ours = time.perf_counter() - t0

    both = ours.valid & (p_indef == 0)
    safe_p = (p_safe == 1) & both
    ps = np.degrees(p_slope)
    print(f"pydem rocky terrain {args.size}x{args.size} at {GSD} m/px (k=0.15, seed {args.seed}), "
          "lander alhat")  # fmt: skip
    print(f"centres both evaluate: {int(both.sum())}")
    for name, t in (("pads-v1", v1), ("pads-v2", ours)):
        safe_o = t.safe & both
        dslope = np.abs(t.slope_deg[both] - ps[both])
        print(f"{name}: safe-map agreement with dhd {float((safe_o == safe_p)[both].mean()):.1%} "
              f"(ours unsafe, dhd safe: {float((~safe_o & safe_p)[both].mean()):.1%}; ours safe, dhd unsafe: "
              f"{float((safe_o & ~safe_p)[both].mean()):.1%}); slope class agreement "
              f"{float(((t.slope_deg <= 10) == (ps < 10))[both].mean()):.1%}; |slope difference| median "
              f"{np.median(dslope):.2f} deg, 90th percentile {np.percentile(dslope, 90):.2f} deg"
              )  # fmt: skip
    print(f"\n{'speed on the same DEM':<28} {'ours s':>8} {'pydem s':>8} {'ratio':>7}")
    print(f"{'pads-v1':<28} {t_v1:8.3f} {t_pydem:8.3f} {t_pydem / t_v1:6.1f}x")
    print(f"{'pads-v2':<28} {t_ours:8.3f} {t_pydem:8.3f} {t_pydem / t_ours:6.1f}x   (goal >= 10x)")

    def safe_of(sl: np.ndarray, ro: np.ndarray) -> np.ndarray:
        return (sl <= lander.max_slope_deg) & (ro <= lander.max_roughness_m)

    print("\nconfigurable implementation, agreement with dhd (P pads, O orientations, R region, S plane):")
    results: dict[tuple[str, ...], np.ndarray] = {}

    def run(combo: tuple[str, ...]) -> np.ndarray:
        if combo not in results:
            sl, ro = variant(dem, dict(zip(CAUSES, combo, strict=True)))
            results[combo] = safe_of(sl, ro)
        return results[combo]

    for c in CAUSES:  # one choice switched either way, and the attribution chain
        run(tuple("pydem" if x == c else "ours" for x in CAUSES))
        run(tuple("ours" if x == c else "pydem" for x in CAUSES))
    for k in range(5):
        run(tuple("pydem" if i < k else "ours" for i in range(4)))
    full_ours = results[("ours",) * 4]
    full_pydem = results[("pydem",) * 4]
    v1_variant = run(("ours", "ours", "ours", "v1"))
    print(f"  all ours, S as pads-v1:            {float((v1_variant == v1.safe)[both].mean()):.2%} "
          "agreement with pads-v1 (its ties follow float rounding)")  # fmt: skip
    print(f"  all ours:                          {float((full_ours == ours.safe)[both].mean()):.2%} "
          "agreement with pads-v2")  # fmt: skip
    deliberate = run(("pydem", "pydem", "pydem", "ours"))
    match = float((deliberate == safe_p)[both].mean())
    print(f"  where the definitions match (pydem's P, O, R; our S): {match:.2%} agreement with dhd "
          "(goal >= 98%)")  # fmt: skip
    print(f"  all pydem's choices:               {float((full_pydem == safe_p)[both].mean()):.2%} "
          "agreement with dhd")  # fmt: skip
    for c in CAUSES:
        only = tuple("pydem" if x == c else "ours" for x in CAUSES)
        but = tuple("ours" if x == c else "pydem" for x in CAUSES)
        print(f"  {NAMES[c]:<32} ours + pydem's {c}: {float((results[only] == safe_p)[both].mean()):.2%};"
              f"  pydem's + our {c}: {float((results[but] == safe_p)[both].mean()):.2%}")  # fmt: skip
    # attribution: switch choices to pydem's one at a time, in order, until the centre agrees
    cause = np.zeros(dem.shape, np.int8)  # 0 agree, 1..4 first fixing cause, 5 unexplained
    wrong = both & (full_ours != safe_p)
    current = ["ours"] * 4
    remaining = wrong.copy()
    for k in range(1, len(CAUSES) + 1):
        current[k - 1] = "pydem"
        fixed = remaining & (results[tuple(current)] == safe_p)
        cause[fixed] = k
        remaining &= ~fixed
    cause[remaining] = 5
    print("\ndisagreements of ours with dhd by first cause (share of centres both evaluate):")
    for k, c in enumerate(CAUSES, start=1):
        print(f"  {NAMES[c]:<32} {float((cause == k)[both].mean()):.2%}")
    print(f"  {'unexplained':<32} {float((cause == 5)[both].mean()):.2%}")
    if args.figure:
        _figure(dem, cause, both, Path(args.figure))
        print(f"figure: {args.figure}")
    return 0


def _figure(dem: np.ndarray, cause: np.ndarray, both: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 2, figsize=(11, 5.2))
    ax[0].imshow(dem, cmap="gray")
    ax[0].set_title("pydem rocky terrain (height)")
    colours = ["#ffffff", "#e41a1c", "#377eb8", "#4daf4a", "#984ea3", "#000000"]
    shown = np.where(both, cause, 0)
    ax[1].imshow(dem, cmap="gray", alpha=0.35)
    ax[1].imshow(np.ma.masked_equal(shown, 0), cmap=ListedColormap(colours), vmin=0, vmax=5,
                 interpolation="nearest")  # fmt: skip
    ax[1].set_title("where pads-v2 and dhd disagree, by first cause")
    from matplotlib.patches import Patch

    ax[1].legend(handles=[Patch(color=colours[k], label=NAMES[c]) for k, c in enumerate(CAUSES, start=1)]
                 + [Patch(color=colours[5], label="unexplained")], loc="lower right", fontsize=7)  # fmt: skip
    for a in ax:
        a.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
