"""Camera model and perspective renderer (issue 11): analytic checks and the nadir renderer."""

from __future__ import annotations

import numpy as np
import pytest

from hdabench.datasets.demo import example_dem
from hdabench.render.camera import PinholeCamera, check_rotation, frame_camera, get_camera, look_at, project
from hdabench.render.perspective import HeightGrid, TerrainScene, render_radiance
from hdabench.render.photometry import mcewen_l, reflectance
from hdabench.render.shadows import cast_shadows
from hdabench.render.trajectory import GlideApproach, glide_poses, navigation_estimate
from hdabench.util.errors import InputError


def test_rpi_profile_scaled_keeps_field_of_view() -> None:
    p = get_camera("rpi-5mp")
    assert p.fov_x_deg == pytest.approx(33.3, abs=0.01)  # thesis Table 3.1
    assert p.fov_y_deg == pytest.approx(33.3, abs=0.01)
    cam = frame_camera(p, 1024)
    assert cam.fx == pytest.approx(512 / np.tan(np.radians(33.3 / 2)), rel=1e-4)
    assert (cam.cx, cam.cy) == (512.0, 512.0)
    assert p.sources["fx_px"].startswith("Posada 2020")


def test_projection_of_known_points() -> None:
    cam = PinholeCamera(101, 101, 1000.0, 1000.0, 50.5, 50.5)
    R, t = look_at([0.0, 0.0, 100.0], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))  # nadir, image top = north
    uv, depth = project(
        cam, R, t, np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [5.0, -5, 50]])
    )
    # hand-computed: f * X / Z + c, x to the east, y (down the image) to the south
    np.testing.assert_allclose(uv, [[50.5, 50.5], [150.5, 50.5], [50.5, -49.5], [150.5, 150.5]], atol=1e-9)
    np.testing.assert_allclose(depth, [100, 100, 100, 50], atol=1e-9)


def test_bad_rotation_and_camera_rejected() -> None:
    with pytest.raises(InputError, match="not a rotation"):
        check_rotation(np.diag([1.0, 1.0, -1.0]), "pose 3")
    with pytest.raises(InputError, match="focal"):
        PinholeCamera(10, 10, 0.0, 10.0, 5, 5)


def _flat_scene(n: int = 201, gsd: float = 0.5, albedo: float = 0.1) -> TerrainScene:
    half = (n - 1) / 2 * gsd
    return TerrainScene([HeightGrid(np.zeros((n, n)), np.full((n, n), albedo), -half, half, gsd)])


def test_flat_plane_gsd_and_radiance() -> None:
    scene = _flat_scene()
    h, f = 200.0, 1000.0
    cam = PinholeCamera(64, 64, f, f, 32.0, 32.0)
    R, t = look_at([0.0, 0.0, h], [0.0, 0.0, 0.0])
    inc = 60.0
    fr = render_radiance(scene, cam, R, t, inc, 90.0)
    assert not fr.missed.any() and not fr.shadow.any()
    # ground distance between neighbouring pixel centres = altitude / focal length
    from hdabench.render.camera import pixel_rays

    o, d = pixel_rays(cam, R, t)
    hits = o + d * fr.range_m[..., None]
    np.testing.assert_allclose(hits[..., 2], 0.0, atol=1e-3)
    gsd = np.diff(hits[32, :, 0])
    np.testing.assert_allclose(gsd, h / f, rtol=2e-3)
    # I/F at the centre (view along the normal, phase = incidence): McEwen's lunar-Lambert
    mu0, lw = np.cos(np.radians(inc)), mcewen_l(inc)
    expected = 0.1 * (2 * lw * mu0 / (mu0 + 1.0) + (1 - lw) * mu0)
    assert fr.radiance_if[31:33, 31:33].mean() == pytest.approx(expected, rel=2e-3)


def test_nadir_perspective_frame_matches_nadir_renderer() -> None:
    n, gsd = 192, 0.1
    z = example_dem(n, gsd, seed=1).astype(np.float64)
    alb = np.random.default_rng(0).uniform(0.1, 0.14, z.shape)
    half = n * gsd / 2
    scene = TerrainScene([HeightGrid(z, alb, -half + gsd / 2, half - gsd / 2, gsd)])
    h = 20000.0  # far away: the perspective frame is orthographic to 1e-4 px over this relief
    m = n - 8
    cam = PinholeCamera(m, m, h / gsd, h / gsd, m / 2, m / 2)  # pixel centres on the DEM's
    R, t = look_at([0.0, 0.0, h], [0.0, 0.0, 0.0])
    inc, az = 70.0, 135.0
    fr = render_radiance(scene, cam, R, t, inc, az)
    inner = (slice(4, -4), slice(4, -4))
    ref = reflectance(z, gsd, inc, az, "lunar-lambert", alb)[inner]
    shadow = cast_shadows(z, gsd, inc, az)[inner]
    assert not fr.missed.any()
    assert (fr.shadow == shadow).mean() > 0.995
    lit = ~shadow & ~fr.shadow & (ref > 0)
    rel = np.abs(fr.radiance_if - ref)[lit] / ref[lit]
    assert np.median(rel) < 1e-3 and np.percentile(rel, 99) < 1e-2


def test_glide_keeps_the_aim_point_centred_and_has_parallax() -> None:
    ap = GlideApproach()
    poses = glide_poses(ap, np.array([0.0, 0.0, 5.0]), 30.0, 6)
    cam = frame_camera(get_camera("rpi-5mp"), 256)
    alts = [p.centre[2] - 5.0 for p in poses]
    assert alts[0] == pytest.approx(400.0) and alts[-1] == pytest.approx(150.0)
    for p in poses:
        uv, _ = project(cam, p.R, p.t, np.array([[0.0, 0.0, 5.0]]))
        np.testing.assert_allclose(uv[0], [128.0, 128.0], atol=1e-6)
    look = [p.R[2] for p in poses]  # optical axes: the view of the aim point swings by the stereo angle
    swing = np.degrees(np.arccos(np.clip(look[0] @ look[-1], -1, 1)))
    assert swing == pytest.approx(ap.start_off_nadir_deg - ap.end_off_nadir_deg, abs=1e-6)
    nav = navigation_estimate(poses, ap, np.random.default_rng(0))
    d = np.array([np.linalg.norm(a.centre - b.centre) for a, b in zip(nav, poses, strict=True)])
    assert 0 < d.mean() < 5 * ap.nav_position_sigma_m
    for p in nav:
        check_rotation(p.R, "nav")


def test_numba_shading_gives_the_numpy_renderer_bits() -> None:
    """The frame of two grids (a fine one inside a coarse one, an oblique view, shadows and a
    horizon with sky) is bit for bit 0.1's NumPy renderer (benchmarks/render_reference.py)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import render_reference

    rng = np.random.default_rng(3)
    fine = example_dem(96, 0.25, seed=2).astype(np.float64) * 4.0
    coarse = example_dem(80, 2.0, seed=4).astype(np.float64) * 6.0
    scene = TerrainScene([
        HeightGrid(fine, rng.uniform(0.08, 0.16, fine.shape).astype(np.float32), -11.875, 11.875, 0.25),
        HeightGrid(coarse, rng.uniform(0.08, 0.16, coarse.shape), -79.0, 79.0, 2.0),
    ])  # fmt: skip
    cam = PinholeCamera(97, 83, 90.0, 90.0, 48.3, 41.7)
    for eye, inc, az in (([30.0, -40.0, 25.0], 80.0, 135.0), ([0.0, 0.0, 60.0], 45.0, 10.0)):
        R, t = look_at(eye, [0.0, 0.0, 0.0])
        a = render_reference.render_radiance(scene, cam, R, t, inc, az)
        b = render_radiance(scene, cam, R, t, inc, az)
        for k in ("radiance_if", "shadow", "missed", "range_m"):
            assert np.array_equal(getattr(a, k).view(np.uint8), getattr(b, k).view(np.uint8)), k
        assert 0.05 < b.shadow.mean() < 0.5 and (b.radiance_if > 0).mean() > 0.5
    R, t = look_at([30.0, -40.0, 25.0], [0.0, 0.0, 0.0])
    assert 0.1 < render_radiance(scene, cam, R, t, 80.0, 135.0).missed.mean() < 0.3  # sky seen too


def test_an_albedo_of_another_shape_than_its_dem_is_refused() -> None:
    """The kernels index a grid's albedo with its DEM's cells: a mismatch is one clear error."""
    from hdabench.util.errors import HdabenchError

    z = np.zeros((8, 8))
    fine = HeightGrid(z, np.ones((8, 8)), 0.0, 0.0, 1.0)
    coarse = HeightGrid(z, np.ones((8, 7)), 0.0, 0.0, 2.0)
    with pytest.raises(HdabenchError, match=r"height grid 1: albedo \(8, 7\), DEM \(8, 8\)"):
        TerrainScene([fine, coarse])
