"""``posada``: the seed thesis' HDA pipeline as an hdabench method: the 2D vision map, the
3D map from the descent frames (structure from motion and plane fits), and their fusion."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada import dense, sfm, stages, terrain3d
from hdabench.baselines.posada.config import PosadaConfig
from hdabench.baselines.posada.landing import frame_on_grid
from hdabench.baselines.posada.result import PosadaResult, Terrain3D
from hdabench.baselines.probability_sites import dispersion_sites, inside_footprint
from hdabench.methods.contract import Detection, Site
from hdabench.model.landers import get_lander
from hdabench.model.scene import SceneInput
from hdabench.util.errors import InputError

# the defaults that differ from the current ones, per selectable version (``--param version=``)
VERSION_DEFAULTS: dict[str, dict[str, Any]] = {
    "6": {},
    "5": {"dark_region_frac": None},
    "4": {"dark_region_frac": None, "dense_outlier_m": 0.0},
    "3": {
        "dark_region_frac": None,
        "dense_outlier_m": 0.0,
        "slic_work_px": 512,
        "redetect_below": 1.0,
        "ba_iterations": 30,
        "fuse_mode": "mask",
        "fuse_hazard_score": 0.3,
        "fuse_site_score": "plane-fit",
    },
}
# how the landing track's decisions pick sites: posada's own candidates (the thesis' ranking), or
# the reachable centres of highest dispersion-integrated free space (baselines/probability_sites.py)
# (keep-safe: pipeline's, but a current target that the new map calls safe stays)
LANDING_SITES = ("pipeline", "dispersion", "keep-safe")
# parameters added in version 6 that versions 3-5 did not have (nor record), with no effect
# while the dark-region rule is off
LATER_FIELDS = ("dark_region_frac", "dark_region_px")
PRIOR_SIGMA_M = 4.0  # the plane sweep searches about the sparse cloud smoothed at this scale


def run_terrain3d(scene: SceneInput, cfg: PosadaConfig) -> Terrain3D:
    """The 3D branch on a scene's descent frames (:mod:`.sfm`, :mod:`.terrain3d`)."""
    lander = get_lander(scene.lander)
    t = time.perf_counter()
    cloud = sfm.reconstruct(scene.frames, cfg)
    t1 = time.perf_counter()
    site_points = cloud.points
    prior = terrain3d.prior_surface(cloud.points, scene.transform, scene.shape, scene.gsd_m, PRIOR_SIGMA_M)
    if cfg.dense and prior is not None and cloud.poses_refined:
        dem, _ = dense.plane_sweep(
            scene.frames, cloud.poses_refined, prior, scene.transform, scene.gsd_m, cfg
        )
        site_points = terrain3d.dem_points(
            dem, scene.transform, max(1, round(cfg.dense_cell_m / scene.gsd_m))
        )
    else:
        weights = np.sin(np.radians(cloud.angle_deg)) ** 2  # depth error ~ 1 / sin(angle)
        dem = terrain3d.grid_dem(
            cloud.points,
            scene.transform,
            scene.shape,
            scene.gsd_m,
            cfg.dem_sigma_m,
            cfg.dem_min_support,
            weights,
        )
    slope, rough, score = terrain3d.hazard_score(dem, scene.gsd_m, lander)
    times = {**cloud.times_s, "dem": time.perf_counter() - t1, "sfm_total": t1 - t}
    planes = terrain3d.SitePlanes(site_points, scene.transform)
    return Terrain3D(cloud, dem, slope, rough, score, planes, times)


def resolve_branches(cfg: PosadaConfig, has_frames: bool) -> str:
    """``auto``: ``2d+3d`` with descent frames, else ``2d``; a 3D branch without frames is an error."""
    b = cfg.branches if cfg.branches != "auto" else ("2d+3d" if has_frames else "2d")
    if "3d" in b and not has_frames:
        raise InputError(
            f"posada branches={b}: the 3D branch needs descent frames "
            "(eval --track sequence on a sequence suite)"
        )
    return b


def run_pipeline(
    image: NDArray[Any],
    gsd_m: float,
    lander_name: str = "nova-c",
    cfg: PosadaConfig | None = None,
    terrain: Terrain3D | None = None,
    branches: str = "2d",
    site_mask: NDArray[np.bool_] | None = None,
) -> PosadaResult:
    """Run the pipeline on the scene image; returns all stages with per-stage times.

    ``branches`` ``2d``: the image map alone. With the 3D branch's ``terrain``:
    ``2d+3d`` frees a cell only where the 2D occupancy grid frees it and the 3D score does
    not call it a hazard (cells the cloud does not cover keep the 2D verdict); ``3d`` frees
    the cells the 3D score calls safe. Sites are then scored with the plane fits.
    ``site_mask``: sites only where True (the landing track's reach; the map stays whole)."""
    cfg = cfg or PosadaConfig()
    lander = get_lander(lander_name)
    times: dict[str, float] = {}
    t = time.perf_counter()

    def tick(name: str) -> None:
        nonlocal t
        now = time.perf_counter()
        times[name] = now - t
        t = now

    img01, usable = stages.normalise(image)
    enh = stages.enhance(img01, cfg)
    tick("clahe")
    labels, s_px, work, work_labels = stages.superpixels(enh, cfg)
    tick("slic")
    st = stages.superpixel_stats(work, work_labels, labels.shape)
    cond = stages.conditionals(st, labels.size, cfg)
    tick("conditionals")
    qt = stages.quadtree(enh, cfg)
    free = stages.occupancy(qt, labels, cond, enh, cfg) if usable else np.zeros(labels.shape, bool)
    if usable and cfg.dark_region_frac is not None:
        free &= ~stages.dark_regions(img01, cfg)
    tick("quadtree")
    r_fp = lander.footprint_diameter_m / 2.0 / gsd_m
    r_vfde = r_fp + cfg.dispersion_sigmas * lander.dispersion_sigma_m / gsd_m
    measured = None
    if terrain is not None and "3d" in branches:
        with np.errstate(invalid="ignore"):
            hazard3d = terrain.score < cfg.fuse_hazard_score  # NaN (not reconstructed) compares False
            safe3d = terrain.score >= 0.5
        if branches == "3d":
            free = safe3d
        elif cfg.fuse_mode == "mask":
            free = free & ~hazard3d
        usable = usable or branches == "3d"
        radius_m = lander.footprint_diameter_m / 2.0

        def plane_fit(r: int, c: int) -> tuple[float, float, float, float] | None:
            fit = terrain.planes.at(r, c, radius_m, cfg.site_min_points)
            if fit is None:
                return None
            return fit.slope_deg, fit.roughness_m, lander.max_slope_deg, lander.max_roughness_m

        measured = plane_fit if branches == "3d" or cfg.fuse_site_score == "plane-fit" else None

    safety, dist, cands = stages.safety_and_sites(free, img01, usable, r_fp, r_vfde, gsd_m, cfg, measured)
    if site_mask is not None:
        cands = stages.safety_and_sites(free & site_mask, img01, usable, r_fp, r_vfde, gsd_m, cfg)[2]
    if terrain is not None and branches == "2d+3d" and cfg.fuse_mode == "veto":
        # the 2D map's free space and candidates, vetoed where the 3D score is low
        s3 = np.where(np.isfinite(terrain.score), terrain.score, 1.0).astype(np.float32)
        safety = np.minimum(safety, np.where(s3 < cfg.fuse_hazard_score, s3, 1.0)).astype(np.float32)
        cands = [c for c in cands if s3[c.row, c.col] >= 0.5]
    sites = tuple(
        Site(float(c.row), float(c.col), float((cfg.k_slope + cfg.k_roughness + cfg.k_area) / c.cost))
        for c in cands[: cfg.n_sites]
    )
    tick("safety_sites")
    times["total"] = sum(times.values())
    return PosadaResult(
        img01, usable, enh, labels, s_px, st, cond, qt, free, safety, dist, cands, sites, r_fp, r_vfde, times,
        branches, terrain,
    )  # fmt: skip


class Posada:
    """Reference HDA pipeline of the seed thesis (Posada 2020): 2D map, 3D map, fusion.

    ``version`` 2 adds the 3D branch; on the 2d track (``branches`` resolving to ``2d``)
    its answers are those of version 1. ``version`` 3 runs the bundle adjustment on one
    thread: with two Ceres threads the 3D branch's results varied from run to run in the
    fifth decimal (seen on synth-moon-descent-v1); now a rerun gives the same rows. The 2D
    answers are unchanged.


    ``version`` 4 runs SLICO on a 256 px working frame (512 before): at the thesis' 2560 px
    frame the superpixels take a quarter of the time, and on the 32 train, val and test
    scenes of synth-moon-v1 the scores are those of version 3 within one scene's flip
    (docs/posada.md). Its other 2D stages give version 3's pixels bit for bit, faster
    (:mod:`.kernels`). In the 3D branch it tops the tracks up with new keypoints only when
    fewer than 80 % of them are live (``redetect_below``; every frame before) and runs 15
    bundle-adjustment iterations (30 before): half the time at 50 frames, the same DEM
    error on the benchmark's descent. Its fusion (``2d+3d``) keeps the 2D map's safe
    centres and sites, ranked as the 2D map ranks them, and removes those the 3D score
    calls hazards (``veto`` at 0.4, sites by the image stand-ins; chosen on val, where it
    is the first rule at least as good as the better branch on both p_safe_top1 and the
    false-safe rate). ``--param version=3`` gives version 3 (its defaults,
    its version in the run record).

    ``version`` 6 (issue 36) marks dark areas themselves occupied (``dark_region_frac``: below
    0.6 of the frame's median brightness, in regions of at least 16 px), whatever the superpixel
    around them: version 5's dark conditional judged superpixel means, so a black area whose
    superpixel also held a lit rim passed it, and 62 % of its false safes on synth-moon-v3
    val lay in shadow. Chosen on v3 val only; ``--param version=5`` gives version 5.
    """

    version = "6"
    # seconds per landing-track decision on the reference CPU (2-core AMD EPYC Zen 5; the 2D branch
    # on one 1024 px frame mapped to a 1024 px grid): the 90th percentile of the calls that
    # benchmarks/goals_landing.py records; landing_sites=dispersion takes twice as long (on val)
    decision_cost_s = 0.3

    def __init__(self, **params: Any) -> None:
        version = str(params.pop("version", type(self).version))
        if version not in VERSION_DEFAULTS:
            raise InputError(
                f"posada version {version!r} is not available; choose one of {', '.join(VERSION_DEFAULTS)}"
            )
        self.version = version
        self.landing_sites = str(params.pop("landing_sites", LANDING_SITES[0]))
        if self.landing_sites not in LANDING_SITES:
            choices = ", ".join(LANDING_SITES)
            raise InputError(f"posada landing_sites: one of {choices}, not {self.landing_sites!r}")
        self.config = PosadaConfig.from_params({**VERSION_DEFAULTS[version], **params})
        self.params = self.config.to_dict()
        if self.config.dark_region_frac is None:  # the rule is off: record what versions 3-5 recorded,
            for name in LATER_FIELDS:  # so their runs resume and compare as before version 6
                self.params.pop(name)
        if self.landing_sites != LANDING_SITES[0]:  # the default records what runs always recorded
            self.params["landing_sites"] = self.landing_sites
        if self.landing_sites == "dispersion":
            self.decision_cost_s = 2 * type(self).decision_cost_s

    def __call__(self, scene: SceneInput) -> Detection:
        if scene.landing is not None:
            return self.decide(scene)
        res = self.run(scene)
        dem = res.terrain.dem if res.terrain is not None else None
        return Detection(safety=res.safety, sites=res.sites, dem=dem)

    def decide(self, scene: SceneInput) -> Detection:
        """A decision point of the landing track: the 2D branch on the latest frame mapped onto the
        grid (:mod:`.landing`), sites only on the ground its answer can still reach (with its own
        latency, ``decision_cost_s`` x the flight factor), centres the frame does not see unsafe."""
        ctx = scene.landing
        if ctx is None or not scene.frames:
            raise InputError(f"scene {scene.id}: posada's landing decision needs the frames so far")
        image, seen = frame_on_grid(scene.frames[-1], scene.transform, scene.shape, ctx.aim_xyz_m[2])
        reach = ctx.feasible_mask(scene.shape, self.decision_cost_s * ctx.flight_factor)
        res = run_pipeline(image, scene.gsd_m, scene.lander, self.config, site_mask=reach & seen)
        safety = np.where(seen, res.safety, 0.0).astype(np.float32)
        if self.landing_sites == "keep-safe" and safety[ctx.target] >= 0.5:
            r, c = ctx.target
            return Detection(safety=safety, sites=(Site(float(r), float(c), 1.0), *res.sites[:4]))
        if self.landing_sites in ("pipeline", "keep-safe"):
            return Detection(safety=safety, sites=res.sites)
        lander = get_lander(scene.lander)
        ok = reach & seen & inside_footprint(scene.shape, lander, scene.gsd_m)
        sites = dispersion_sites((safety >= 0.5).astype(np.float32), ok, lander, scene.gsd_m)
        return Detection(safety=safety, sites=sites)

    def run(self, scene: SceneInput) -> PosadaResult:
        """Every stage of the pipeline on one scene."""
        branches = resolve_branches(self.config, bool(scene.frames))
        terrain = run_terrain3d(scene, self.config) if "3d" in branches else None
        return run_pipeline(scene.image, scene.gsd_m, scene.lander, self.config, terrain, branches)

    def draw_stages(
        self, image: Any, gsd_m: float, lander: str, title: str, out: Any, scene: SceneInput | None = None,
        truth: Any = None,
    ) -> Any:  # fmt: skip
        """Stage figure (enhanced image, superpixels, labels, quadtree, occupancy, sites); for
        a scene with descent frames and a 3D branch, also the 3D figure (``OUT-3d.png``: the
        point cloud with the camera centres, the DEM, 3D slope and roughness beside
        ``truth``'s). Returns the figure paths."""
        from pathlib import Path

        from hdabench.baselines.posada.figure import stage_figure, terrain_figure

        if scene is None:
            return stage_figure(run_pipeline(image, gsd_m, lander, self.config), title, out)
        res = self.run(scene)
        paths = [stage_figure(res, title, out)]
        if res.terrain is not None:
            o = Path(out)
            paths.append(terrain_figure(res, title, o.with_name(f"{o.stem}-3d.png"), truth))
        return paths
