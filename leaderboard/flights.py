"""Timeline figures of the ``landing`` track, one per scene (issue 38).

Each figure has two panels. The map: the method's last safety map of the flight (the run's
``maps/<scene>.npz`` thumbnail), the ground the guidance model would still accept as a new
target at each decision (:func:`~hdabench.model.flight.feasible_targets`, drawn as the
region's outline, shrinking as the ground comes closer), the target after each decision
(numbered, ``x`` where it was dropped as late), the nominal aim point, and the touchdown cloud
``p_safe_landing`` integrates (the estimator's fixed-seed draws about the final target). The
timeline: the vehicle's height against time, each decision's call and latency as a bar from
the decision point to when its answer was ready, coloured by what became of it, and the commit
and touchdown times.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

import numpy as np

from hdabench.leaderboard.figures import png
from hdabench.metrics.landing_v1 import LandingConfig, touchdowns
from hdabench.model.flight import DivertModel, Timeline, feasible_targets
from hdabench.model.landers import get_lander

COLOURS = {"retarget": "tab:blue", "kept": "tab:green", "refused": "tab:orange", "late": "tab:red"}


def timeline_figure(
    flight: dict[str, Any], safety: np.ndarray, shape: tuple[int, int], lander: str, gsd_m: float, title: str
) -> Any:
    """The two-panel figure of one flight (module docstring); ``safety`` a uint8 thumbnail."""
    import matplotlib.pyplot as plt

    s = flight["setup"]
    tl = Timeline.of(tuple(s["frame_times_s"]), tuple(s["frame_heights_m"]), 0.0)
    divert = DivertModel(s["divert_accel_m_s2"], s["divert_dv_m_s"])
    fy, fx = safety.shape[0] / shape[0], safety.shape[1] / shape[1]
    fig, (ax, at) = plt.subplots(1, 2, figsize=(8, 3.4), gridspec_kw={"width_ratios": [1, 1.3]})
    ax.imshow(safety, cmap="RdYlGn", vmin=0, vmax=255)
    rr, cc = np.mgrid[0 : safety.shape[0], 0 : safety.shape[1]]
    rows, cols = (rr + 0.5) / fy - 0.5, (cc + 0.5) / fx - 0.5
    aim = tuple(flight["aim"])
    spent = 0.0
    for d in flight["decisions"]:
        if d["outcome"] != "late":
            ttg = s["touchdown_s"] - d["ready_s"]
            ok = feasible_targets(rows, cols, aim, tuple(d["target_before"]), spent, divert, ttg, gsd_m)
            if ok.any():
                ax.contour(ok.astype(float), levels=[0.5], colors=[COLOURS[d["outcome"]]], linewidths=0.8)
        spent += d["dv_m_s"]
        tr, tc = d["target_after"]
        ax.annotate(str(d["index"]), (tc * fx, tr * fy), color="black", fontsize=8, ha="center", va="bottom")
        ax.plot(tc * fx, tr * fy, "x" if d["outcome"] == "late" else "o", color=COLOURS[d["outcome"]], ms=5)
    sigma = get_lander(lander).dispersion_sigma_m
    cloud = touchdowns(tuple(flight["final_target"]), gsd_m, sigma, LandingConfig())
    ax.plot(cloud[::8, 1] * fx, cloud[::8, 0] * fy, ",", color="navy", alpha=0.5)
    ax.plot(aim[1] * fx, aim[0] * fy, "+", color="black", ms=10, label="aim")
    ax.set_title("last map, reach at each decision, touchdowns", fontsize=9)
    ax.axis("off")
    t = np.linspace(0.0, tl.touchdown_s, 200)
    at.plot(t, [tl.height_at(x) for x in t], color="gray", lw=1)
    for d in flight["decisions"]:
        h = tl.height_at(d["time_s"])
        at.plot([d["time_s"], min(d["ready_s"], tl.touchdown_s)], [h, h], color=COLOURS[d["outcome"]], lw=4,
                solid_capstyle="butt", label=d["outcome"])  # fmt: skip
    for x, name in ((s["commit_s"], "commit"), (s["touchdown_s"], "touchdown")):
        at.axvline(x, color="black", ls=":", lw=0.8)
        at.text(x, at.get_ylim()[1] * 0.95, name, fontsize=8, rotation=90, va="top", ha="right")
    handles, labels = at.get_legend_handles_labels()
    keep = dict(zip(labels, handles, strict=True))
    at.legend(keep.values(), keep.keys(), fontsize=8, loc="upper right")
    at.set_xlabel("time (s from the first frame)")
    at.set_ylabel("height above the aim point (m)")
    at.set_title("decisions: call + latency", fontsize=9)
    fig.suptitle(title, fontsize=9)
    return fig


def flights_html(g: list[Any], method: str | None = None) -> str:
    """Timeline figures of one landing-track run of the group: ``method``'s, else the first complete
    run that is not the oracle's ('' when none has flights)."""
    import matplotlib

    matplotlib.use("Agg")
    runs = sorted((r for r in g if (Path(r.path) / "flights").is_dir()), key=lambda r: bool(r.get("partial")))
    pick = [r for r in runs if r.get("method") == method] or [r for r in runs if r.get("method") != "oracle"]
    if not pick:
        return ""
    r = pick[0]
    lander, gsd = (r.run.lander if r.run else None) or "nova-c", None
    cards = []
    for f in sorted((Path(r.path) / "flights").glob("*.json")):
        m = Path(r.path) / "maps" / f"{f.stem}.npz"
        if not m.is_file():
            continue
        flight = json.loads(f.read_text())
        with np.load(m) as z:
            safety, shape = z["safety"], (int(z["shape"][0]), int(z["shape"][1]))
        gsd = float(flight["setup"].get("gsd_m") or _gsd(r, f.stem))
        fig = timeline_figure(flight, safety, shape, str(lander), gsd, f"{r['method']}: {f.stem}")
        cards.append(f"<figure><img alt='{html.escape(f.stem)}' src='{png(fig, jpeg=True)}'></figure>")
    name = html.escape(f"{r['method']} / {Path(r.path).name}")
    return f"<h4>Flights: {name}</h4><div class='gallery'>" + "".join(cards) + "</div>" if cards else ""


def _gsd(r: Any, scene_id: str) -> float:
    """The pixel size (m) of a run's scene, from the suite on disk (0.1 m where it is not there)."""
    folder = r.run.suite.folder if r.run else None
    meta = Path(str(folder)) / "scenes" / scene_id / "scene.json" if folder else None
    if meta is None or not meta.is_file():
        return 0.1
    return float(json.loads(meta.read_text())["gsd_m"])
