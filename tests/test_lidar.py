"""The lidar track (issue 12): sensor model statistics, the ``alhat`` baseline, evaluation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from hdabench.baselines.alhat import Alhat
from hdabench.datasets.demo import example_dem
from hdabench.harness.evaluate import evaluate
from hdabench.lidar.profile import get_lidar, lidar_profiles
from hdabench.lidar.simulate import simulate_dem
from hdabench.model.landers import get_lander
from hdabench.model.scene import SceneInput, Sun
from hdabench.truth import compute_truth
from hdabench.util.errors import InputError


def test_profiles_have_sources() -> None:
    p = get_lidar("alhat-flash-lidar")
    assert p.array_px == 128 and p.sources["range_sigma_m"].startswith("Amzajerdian")
    assert p.post_spacing_m == pytest.approx(0.1)
    assert set(lidar_profiles()) >= {"alhat-flash-lidar", "ideal-lidar"}
    with pytest.raises(InputError, match="did you mean"):
        get_lidar("alhat-flash-lidr")


def test_noise_and_dropout_statistics_match_the_profile() -> None:
    flat = np.zeros((400, 400))
    prof = dataclasses.replace(get_lidar("alhat-flash-lidar"), off_nadir_deg=0.0, ifov_mrad=0.0)
    dem = simulate_dem(flat, 0.1, prof, 270.0, np.random.default_rng(0))
    got = np.isfinite(dem)
    assert abs(1 - got.mean() - prof.dropout_fraction) < 0.003
    assert abs(float(np.mean(dem[got]))) < 0.002
    assert float(np.std(dem[got])) == pytest.approx(prof.range_sigma_m, rel=0.02)
    # off nadir: vertical noise is cos(off-nadir) of the range noise; a wall hides the cells behind it
    tilted = dataclasses.replace(prof, off_nadir_deg=30.0, dropout_fraction=0.0)
    d2 = simulate_dem(flat, 0.1, tilted, 270.0, np.random.default_rng(1))
    assert float(np.nanstd(d2)) == pytest.approx(prof.range_sigma_m * np.cos(np.radians(30)), rel=0.03)
    wall = flat.copy()
    wall[:, 200:205] = 5.0
    d3 = simulate_dem(
        wall, 0.1, dataclasses.replace(tilted, range_sigma_m=0.0), 90.0, np.random.default_rng(2)
    )
    # west of a 5 m wall seen from the east at 30 deg off nadir: 5 m x tan(30 deg) = 2.9 m hidden
    assert np.isnan(d3[10:390, 175:198]).all()
    assert np.isfinite(d3[10:390, 150:165]).all() and np.isfinite(d3[10:390, 230:]).all()
    # coarser posts than the grid: interpolated between posts
    d4 = simulate_dem(np.tile(np.arange(400.0) * 0.05, (400, 1)), 0.1,
                      dataclasses.replace(prof, range_sigma_m=0.0, dropout_fraction=0.0, ifov_mrad=0.6),
                      270.0, np.random.default_rng(3))  # fmt: skip
    np.testing.assert_allclose(d4[:, :390], np.tile(np.arange(390.0) * 0.05, (400, 1)), atol=1e-4)


def _input(dem: np.ndarray, gsd: float, lander: str) -> SceneInput:
    return SceneInput(
        id="t", body="moon", gsd_m=gsd, crs_wkt="", transform=(gsd, 0, 0, 0, -gsd, 0), sun=Sun(80.0, 270.0),
        image=np.zeros(dem.shape, np.float32), lidar_dem_m=dem.astype(np.float32), lander=lander,
    )  # fmt: skip


@pytest.mark.parametrize("definition", ["pads-v2", "plane"])
def test_alhat_equals_the_truth_on_a_clean_dem(definition: str) -> None:
    dem = example_dem(256, 0.1, seed=3).astype(np.float32)
    lander = get_lander("alhat")
    assert not lander.shadow_is_hazard
    det = Alhat(definition=definition, noise_sigma_m=0.0, smooth_m=0.0)(_input(dem, 0.1, "alhat"))
    truth = compute_truth(dem, 0.1, lander, definition)
    np.testing.assert_array_equal(det.safety > 0.5, truth.safe)
    for s in det.sites:
        assert truth.safe[int(s.row), int(s.col)]
    # a noise margin only removes safe centres
    det2 = Alhat(definition=definition, noise_sigma_m=0.05, smooth_m=0.0)(_input(dem, 0.1, "alhat"))
    assert not ((det2.safety > 0.5) & ~truth.safe).any()


def test_alhat_needs_the_lidar_track() -> None:
    si = dataclasses.replace(_input(np.zeros((64, 64)), 0.1, "alhat"), lidar_dem_m=None)
    with pytest.raises(InputError, match="--track lidar"):
        Alhat()(si)


def test_lidar_track_end_to_end(eval_suite: Path, tmp_path: Path) -> None:
    res = evaluate("alhat", str(eval_suite), "test", 1, tmp_path / "r", track="lidar", log=lambda m: None)
    assert res.summary["n_failed"] == 0
    assert res.folder.name == "default-lidar"
    import json

    meta = json.loads((res.folder / "run.json").read_text())
    assert meta["lidar"]["name"] == "alhat-flash-lidar" and meta["lidar"]["version"] == "lidar-1"
    ideal = evaluate("alhat", str(eval_suite), "test", 1, tmp_path / "r", run="ideal", track="lidar",
                     lidar="ideal-lidar", log=lambda m: None,
                     params={"noise_sigma_m": 0.0, "definition": "pads", "smooth_m": 0.0},
)  # fmt: skip
    # the ideal lidar sees the truth DEM: every truly safe centre is found (its false safes
    # are the shadowed centres Nova-C's truth adds, which a lidar cannot see)
    assert ideal.summary["n_failed"] == 0 and ideal.summary["safe_recall"] == 1.0
    assert res.summary["safe_recall"] < ideal.summary["safe_recall"]  # the noise margin costs recall
    # a method on the 2d track gets no lidar DEM
    two_d = evaluate("alhat", str(eval_suite), "test", 1, tmp_path / "r", run="2d", log=lambda m: None)
    assert two_d.all_failed and "--track lidar" in two_d.first_failure()


def _clean(name: str = "alhat-perspective-lidar", **kw: float):  # type: ignore[no-untyped-def]
    return dataclasses.replace(get_lidar(name), **{"range_sigma_m": 0.0, "dropout_fraction": 0.0, **kw})


def test_perspective_lidar_geometry_is_exact_on_planes() -> None:
    """Beams cast from the sensor's pose and gridded back give a plane's heights exactly (a
    beam placed wrong would show as a height error on the tilted plane)."""
    p = get_lidar("alhat-perspective-lidar")
    assert p.model == "perspective" and p.version == "lidar-perspective-1"
    assert p.to_dict()["model"] == "perspective" and "model" not in get_lidar("alhat-flash-lidar").to_dict()
    flat = np.zeros((300, 300))
    d = simulate_dem(flat, 0.1, _clean(), 270.0, np.random.default_rng(0))
    assert np.isfinite(d[3:-3, 3:-3]).all() and float(np.nanmax(np.abs(d))) < 2e-3
    yy, xx = np.mgrid[0:300, 0:300] * 0.1
    plane = 0.5 * xx - 0.2 * yy  # 28 deg of slope
    for az in (0.0, 135.0, 290.0):
        d = simulate_dem(plane, 0.1, _clean(), az, np.random.default_rng(0))
        inner = d[5:-5, 5:-5]
        assert np.isfinite(inner).mean() > 0.99, az
        assert float(np.nanmax(np.abs(inner - plane[5:-5, 5:-5]))) < 2e-3, az


def test_perspective_lidar_noise_and_occlusion() -> None:
    flat = np.zeros((400, 400))
    # range noise sigma along a beam 30 deg off nadir is sigma cos(30) vertically; a cell takes
    # the barycentric mean of three returns, whose weights (uniform in the triangle) have
    # E[sum w^2] = 3 x 1/6 = 1/2, so the gridded noise is sigma cos(30) / sqrt(2)
    noisy = _clean(range_sigma_m=0.05)
    d = simulate_dem(flat, 0.1, noisy, 270.0, np.random.default_rng(1))
    assert abs(float(np.nanmean(d))) < 0.002
    assert float(np.nanstd(d)) == pytest.approx(0.05 * np.cos(np.radians(30)) / np.sqrt(2), rel=0.04)
    again = simulate_dem(flat, 0.1, noisy, 270.0, np.random.default_rng(1))
    np.testing.assert_array_equal(d, again)  # seeded
    # a 5 m wall seen from the east at 30 deg off nadir hides 5 x tan(30) = 2.9 m west of it
    wall = flat.copy()
    wall[:, 200:205] = 5.0
    d3 = simulate_dem(wall, 0.1, _clean(), 90.0, np.random.default_rng(2))
    assert np.isnan(d3[10:390, 172:200]).all()
    assert np.isfinite(d3[10:390, 150:166]).all() and np.isfinite(d3[10:390, 206:390]).all()
    np.testing.assert_allclose(d3[10:390, 201:204], 5.0, atol=2e-3)  # the wall's top is seen
    # dropouts and no-data cells return nothing
    holes = flat.copy()
    holes[100:150, 100:150] = np.nan
    d4 = simulate_dem(holes, 0.1, _clean(dropout_fraction=0.05), 270.0, np.random.default_rng(3))
    assert np.isnan(d4[102:148, 102:148]).all() and 0.5 < np.isfinite(d4).mean() < 0.97
    with pytest.raises(InputError, match="beams"):
        simulate_dem(flat, 0.1, _clean(ifov_mrad=0.001), 270.0, np.random.default_rng(0))


def test_lidar_track_with_the_perspective_profile(eval_suite: Path, tmp_path: Path) -> None:
    import json

    runs = {lidar: evaluate("alhat", str(eval_suite), "test", 1, tmp_path / "r", track="lidar",
                            lidar=lidar, log=lambda m: None)
            for lidar in ("alhat-perspective-lidar", "alhat-flash-lidar")}  # fmt: skip
    res = runs["alhat-perspective-lidar"]
    assert res.summary["n_failed"] == 0
    # one run name, two profiles: two folders (the default profile's keeps its old name)
    assert res.folder.name == "default-lidar-alhat-perspective-lidar"
    assert runs["alhat-flash-lidar"].folder.name == "default-lidar"
    # the two sensor models of one lidar see the same terrain: the same hazards, nearly
    assert abs(res.summary["auc"] - runs["alhat-flash-lidar"].summary["auc"]) < 0.05, [
        r.summary["auc"] for r in runs.values()
    ]
    meta = json.loads((res.folder / "run.json").read_text())
    assert meta["lidar"]["version"] == "lidar-perspective-1" and meta["lidar"]["model"] == "perspective"
    assert meta["run"] == "default"
