"""The 3D branch of posada (issue 11): plane fits, gauge alignment, slope recovered from a
rendered sequence over analytic surfaces, reconstruction metrics, fusion and its errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from hdabench.baselines.posada import Posada, PosadaConfig, bundle, sfm, terrain3d
from hdabench.methods.contract import Detection, MethodOutputError, validate_detection
from hdabench.metrics import recon_v1
from hdabench.model.scene import DescentFrame, TruthLayers
from hdabench.render.camera import PinholeCamera
from hdabench.render.perspective import HeightGrid, TerrainScene, render_radiance
from hdabench.render.trajectory import GlideApproach, glide_poses
from hdabench.util.errors import InputError


def test_plane_fit_recovers_an_analytic_plane_and_its_roughness() -> None:
    rng = np.random.default_rng(0)
    xy = rng.uniform(-2, 2, (400, 2))
    for slope in (0.0, 5.0, 12.0, 30.0):
        z = math.tan(math.radians(slope)) * (0.6 * xy[:, 0] + 0.8 * xy[:, 1]) + 1700.0
        fit = terrain3d.plane_fit(np.c_[xy, z])
        assert fit.slope_deg == pytest.approx(slope, abs=1e-6)
        assert fit.roughness_m == pytest.approx(0.0, abs=1e-6)
    pts = np.c_[xy, np.zeros(len(xy))]
    pts[0, 2] = 0.4  # one 0.4 m bump on a level plane: roughness is its distance to the plane
    assert terrain3d.plane_fit(pts).roughness_m == pytest.approx(0.4, rel=0.01)


def test_alignment_fixes_roll_about_a_straight_trajectory() -> None:
    """Camera centres on a line leave the roll about it free; attitudes fix it."""
    rng = np.random.default_rng(1)
    from hdabench.render.camera import look_at

    nav = [
        look_at(np.array([3.0 * k, 2.0 * k, 300.0 - 10 * k]), np.array([60.0, 40.0, 0.0])) for k in range(6)
    ]
    R_nav = np.array([R for R, _ in nav])
    C_nav = np.array([-R.T @ t for R, t in nav])
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    ang = 0.7
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    A = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K  # map_from_block rotation
    s, T = 2.5, np.array([10.0, -4.0, 7.0])
    C_block = ((C_nav - T) / s) @ A  # inverse similarity
    R_block = np.array([R @ A for R in R_nav])
    s2, A2, T2 = bundle.align_to_navigation(R_block, C_block, R_nav, C_nav)
    assert s2 == pytest.approx(s)
    np.testing.assert_allclose(A2, A, atol=1e-9)
    np.testing.assert_allclose(T2, T, atol=1e-6)


def _surface_sequence(
    kind: str, n_frames: int = 8, px: int = 320
) -> tuple[tuple[DescentFrame, ...], HeightGrid]:
    """Frames of a textured analytic surface seen along a small glide (true poses)."""
    gsd, n = 0.2, 351
    half = gsd * (n - 1) / 2
    x = np.linspace(-half, half, n)
    X, Y = np.meshgrid(x, -x)
    plane = math.tan(math.radians(8.0)) * X
    z = plane if kind == "plane" else np.sqrt(100.0**2 - X**2 - Y**2) - 100.0  # or a cap of radius 100 m
    rng = np.random.default_rng(5)
    albedo = 0.12 * (1 + 0.6 * gaussian_filter(rng.normal(size=(n, n)), 2.0) / 0.14)
    grid = HeightGrid(z, np.clip(albedo, 0.02, None), -half, half, gsd)
    scene = TerrainScene([grid])
    cam = PinholeCamera(px, px, px / 0.6, px / 0.6, px / 2, px / 2)
    poses = glide_poses(GlideApproach(60.0, 30.0, 20.0, 5.0), np.zeros(3), 30.0, n_frames)
    frames = []
    for p in poses:
        fr = render_radiance(scene, cam, p.R, p.t, 45.0, 120.0)
        assert fr.missed.mean() <= (0.0 if kind == "plane" else 0.05)  # the cap falls away at the corners
        img = fr.radiance_if / 0.2
        frames.append(DescentFrame(np.clip(img, 0, 1).astype(np.float32), cam.K, p.R, p.t))
    return tuple(frames), grid


@pytest.fixture(scope="module")
def plane_cloud() -> sfm.Cloud:
    frames, _ = _surface_sequence("plane")
    return sfm.reconstruct(frames, PosadaConfig(orb_features=1500, min_tri_angle_deg=2.0))


def test_tilted_plane_slope_recovered_within_half_a_degree(plane_cloud: sfm.Cloud) -> None:
    pts = plane_cloud.points
    assert len(pts) > 300
    near = np.hypot(pts[:, 0], pts[:, 1]) < 15.0
    fit = terrain3d.plane_fit(pts[near])
    assert abs(fit.slope_deg - 8.0) <= 0.5
    resid = pts[near, 2] - math.tan(math.radians(8.0)) * pts[near, 0]
    assert np.median(np.abs(resid - np.median(resid))) < 0.1


def test_spherical_cap_local_slopes_recovered_within_half_a_degree() -> None:
    frames, _ = _surface_sequence("cap")
    cloud = sfm.reconstruct(frames, PosadaConfig(orb_features=1500, min_tri_angle_deg=2.0))
    planes = terrain3d.SitePlanes(cloud.points, (0.2, 0.0, -35.1, 0.0, -0.2, 35.1))
    checked = 0
    for x0, y0 in ((0.0, 0.0), (8.0, 0.0), (0.0, -8.0), (-6.0, 6.0)):
        idx = planes.tree.query_ball_point([x0, y0], 5.0) if planes.tree is not None else []
        if len(idx) < 40:
            continue
        fit = terrain3d.plane_fit(cloud.points[idx])
        c = cloud.points[idx].mean(axis=0)
        want = math.degrees(math.asin(math.hypot(c[0], c[1]) / 100.0))
        assert abs(fit.slope_deg - want) <= 0.5, (x0, y0, fit.slope_deg, want)
        checked += 1
    assert checked >= 3


def test_grid_dem_puts_points_on_their_cells() -> None:
    transform = (0.5, 0.0, 100.0, 0.0, -0.5, 200.0)
    rows, cols = np.meshgrid(np.arange(0, 40, 2.0), np.arange(0, 40, 2.0), indexing="ij")
    x, y = terrain3d.grid_to_map(rows.ravel(), cols.ravel(), transform)
    rr, cc = terrain3d.map_to_grid(x, y, transform)
    np.testing.assert_allclose(rr, rows.ravel(), atol=1e-9)
    np.testing.assert_allclose(cc, cols.ravel(), atol=1e-9)
    rng = np.random.default_rng(3)
    x, y = x + rng.uniform(-0.3, 0.3, x.size), y + rng.uniform(-0.3, 0.3, y.size)  # uneven spacing
    z = 3.0 * x - 2.0 * y + 1500.0
    dem = terrain3d.grid_dem(np.c_[x, y, z], transform, (40, 40), 0.5, 1.0, 2.0)
    r2, c2 = np.mgrid[0:40, 0:40]
    xx, yy = terrain3d.grid_to_map(r2.astype(float), c2.astype(float), transform)
    got = np.isfinite(dem)
    assert got.mean() > 0.9
    # a local plane fit reproduces a plane exactly, however unevenly the points lie
    np.testing.assert_allclose(dem[got], (3.0 * xx - 2.0 * yy + 1500.0)[got], atol=2e-3)
    assert np.isnan(terrain3d.grid_dem(np.c_[x, y, z][:2], transform, (40, 40), 0.5, 1.0, 2.0)).all()


def _truth(dem: np.ndarray) -> TruthLayers:
    z = np.zeros(dem.shape, bool)
    return TruthLayers(dem.astype(np.float32), dem * 0, dem * 0, z, ~z, z, "nova-c", "plane")


def test_recon_metrics_against_hand_values() -> None:
    truth_dem = np.zeros((10, 10), np.float32)
    truth = _truth(truth_dem)
    rec = np.full((10, 10), np.nan, np.float32)
    rec[:5] = 2.0  # a pure offset on half the cells
    rec[0, 0] = 3.0
    m = recon_v1.score_dem(rec, truth)
    diff = np.r_[np.full(49, 2.0), 3.0]
    off = diff.mean()
    assert m["dem_coverage"] == pytest.approx(0.5)
    assert m["dem_offset_m"] == pytest.approx(off)
    assert m["dem_rmse_m"] == pytest.approx(np.sqrt(np.mean((diff - off) ** 2)))
    assert m["dem_p95_abs_m"] == pytest.approx(np.percentile(np.abs(diff - off), 95))
    none = recon_v1.score_dem(None, truth)
    assert none["dem_coverage"] == 0.0 and math.isnan(none["dem_rmse_m"])


def test_detection_dem_is_validated() -> None:
    ok = np.zeros((4, 4), np.float32)
    assert validate_detection(Detection(ok, dem=None), (4, 4)).dem is None
    d = validate_detection(Detection(ok, dem=np.full((4, 4), np.nan)), (4, 4))
    assert d.dem is not None and d.dem.dtype == np.float32
    with pytest.raises(MethodOutputError, match="dem has shape"):
        validate_detection(Detection(ok, dem=np.zeros((3, 4))), (4, 4))
    with pytest.raises(MethodOutputError, match="infinite"):
        validate_detection(Detection(ok, dem=np.full((4, 4), np.inf)), (4, 4))
    with pytest.raises(MethodOutputError, match="not real-valued"):
        validate_detection(Detection(ok, dem=np.full((4, 4), "a")), (4, 4))


def test_branch_parameter_errors() -> None:
    with pytest.raises(InputError, match="branches"):
        Posada(branches="4d")
    with pytest.raises(InputError, match="dense_window_cells"):
        Posada(dense_window_cells=2)
    from hdabench.baselines.posada.method import resolve_branches

    assert resolve_branches(PosadaConfig(), has_frames=True) == "2d+3d"
    assert resolve_branches(PosadaConfig(), has_frames=False) == "2d"
    with pytest.raises(InputError, match="needs descent frames"):
        resolve_branches(PosadaConfig(branches="3d"), has_frames=False)


def test_the_3d_branch_gives_the_same_cloud_on_a_rerun_with_one_ceres_thread(
    plane_cloud: sfm.Cloud, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Determinism (issue 27): every bundle adjustment runs on one Ceres thread (two threads
    gave other fifth decimals from run to run on synth-moon-descent-v1), and a rerun gives
    the same cloud and poses bit for bit."""
    import pycolmap

    seen: list[int] = []
    make = pycolmap.create_default_bundle_adjuster

    def spy(opts, config, rec):  # type: ignore[no-untyped-def]
        seen.append(int(opts.ceres.solver_options.num_threads))
        return make(opts, config, rec)

    monkeypatch.setattr(pycolmap, "create_default_bundle_adjuster", spy)
    frames, _ = _surface_sequence("plane")
    again = sfm.reconstruct(frames, PosadaConfig(orb_features=1500, min_tri_angle_deg=2.0))
    assert seen and set(seen) == {1}, f"bundle adjustment threads: {seen}"
    assert np.array_equal(again.points, plane_cloud.points)
    assert np.array_equal(again.centres_refined, plane_cloud.centres_refined)


def test_outlier_cells_are_dropped_and_relief_is_kept() -> None:
    """Version 5's filter: a wrong correlation peak (a 2 x 2 blob 1 m off a tilted plane) is
    left out; a hill as wide as the window, the plane, and cells next to holes (compared
    with the prior there) stay; version 4 (``dense_outlier_m=0``) keeps every cell."""
    from hdabench.baselines.posada.dense import drop_outliers

    r, c = np.mgrid[0:80, 0:90].astype(np.float64)
    plane = 0.02 * r - 0.01 * c
    z = plane + 0.4 * np.exp(-(((r - 50) ** 2 + (c - 60) ** 2) / (2 * 6.0**2)))  # a hill, 0.4 m
    z[20:22, 30:32] += 1.0
    good = np.ones(z.shape, bool)
    good[60:70, 10:20] = False  # a hole, its prior the plane
    kept = drop_outliers(z, good, plane, PosadaConfig())
    want = good.copy()
    want[20:22, 30:32] = False  # only the blob goes: the hill, the plane and the hole's rim stay
    assert np.array_equal(kept, want)
    assert (drop_outliers(z, good, plane, PosadaConfig(dense_outlier_m=0.0)) == good).all()
