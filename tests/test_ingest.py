"""``hdabench ingest``: DEM products into tiled scenes that evaluate like a built suite."""

from __future__ import annotations

import json

import numpy as np
import pytest
import rasterio
from affine import Affine
from conftest import REALDATA, write_dem

from hdabench.cli import main
from hdabench.datasets.demo import example_dem
from hdabench.harness.evaluate import evaluate
from hdabench.io.scene_io import read_scene
from hdabench.loaders.ingest import ingest
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.util.errors import InputError


def _dem(tmp_path, nodata_block=False):
    z = example_dem(512, 0.1, seed=8)[:400, :460].astype(np.float32)
    if nodata_block:
        z[:200, :200] = -9999.0
    return write_dem(tmp_path / "dem.tif", z, nodata=-9999.0), z


def test_tiles_truth_and_provenance(tmp_path):
    dem, z = _dem(tmp_path)
    rep = ingest([dem], tmp_path / "suite", tile=200, overlap=40, log=lambda m: None)
    assert len(rep.scenes) == 2 * 2  # starts 0 and 160 in both directions
    s = read_scene(tmp_path / "suite" / "scenes" / rep.scenes[-1])
    r0, c0, h, w = s.provenance.params["window"]
    assert (r0, c0, h, w) == (160, 160, 200, 200)
    ref = compute_truth(z[r0 : r0 + h, c0 : c0 + w], 0.1, get_lander("nova-c"), "pads-v2")
    np.testing.assert_array_equal(s.truth.safe, ref.safe)
    np.testing.assert_allclose(s.truth.dem_m, z[r0 : r0 + h, c0 : c0 + w])
    with rasterio.open(dem) as src:
        assert s.transform[2] == pytest.approx(src.transform.c + c0 * 0.1)
    assert s.provenance.params["source_sha256"] and s.image.std() > 0
    meta = json.loads((tmp_path / "suite" / "suite.json").read_text())
    assert meta["complete"] and meta["splits"]["test"] == rep.scenes
    res = evaluate("oracle", str(tmp_path / "suite"), split="all", out=tmp_path / "res", log=lambda m: None)
    assert res.summary["false_safe_rate"] == 0 and res.summary["n_failed"] == 0


def test_nodata_tiles_skipped_and_counted(tmp_path):
    dem, _ = _dem(tmp_path, nodata_block=True)
    rep = ingest([dem], tmp_path / "suite", tile=200, overlap=0, log=lambda m: None)
    assert rep.skipped_nodata == 1 and len(rep.scenes) == 3


def test_ortho_image_is_resampled_onto_the_dem_grid(tmp_path):
    dem, _ = _dem(tmp_path)
    img = np.tile(np.linspace(0, 1, 230, dtype=np.float32), (200, 1))  # half resolution, same extent
    ortho = tmp_path / "ortho.tif"
    with rasterio.open(dem) as src:
        crs = src.crs
    with rasterio.open(
        ortho,
        "w",
        driver="GTiff",
        height=200,
        width=230,
        count=1,
        dtype="float32",
        crs=crs,
        transform=Affine(0.2, 0, 0, 0, -0.2, 0),
    ) as dst:
        dst.write(img, 1)
    rep = ingest([dem], tmp_path / "suite", image=ortho, tile=200, log=lambda m: None)
    s = read_scene(tmp_path / "suite" / "scenes" / rep.scenes[0])
    row = s.image[100]
    assert np.all(np.diff(row[5:-5]) >= -1e-6) and row[-5] > row[5]  # the west-east ramp survived


def test_ingest_bad_input(tmp_path, capsys):
    img = tmp_path / "img.tif"
    with rasterio.open(img, "w", driver="GTiff", height=64, width=64, count=1, dtype="uint8") as dst:
        dst.write(np.zeros((64, 64), np.uint8), 1)
    with pytest.raises(InputError):
        ingest([img], tmp_path / "s", tile=64, log=lambda m: None)
    dem, _ = _dem(tmp_path)
    assert main(["ingest", str(dem), "--tile", "8", "--out", str(tmp_path / "s2")]) == 2
    assert "--tile" in capsys.readouterr().err


@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is not present in this clone")
def test_real_lola_cube_flows_through(tmp_path):
    cube = REALDATA / "isis3" / "isis2pds" / "ldem_4_reduced.cub"
    assert (
        main(["ingest", str(cube), "--gsd", "0.1", "--tile", "120", "--out", str(tmp_path / "s"), "--quiet"])
        == 0
    )
    meta = json.loads((tmp_path / "s" / "suite.json").read_text())
    assert len(meta["scenes"]) == 2 * 4
    s = read_scene(tmp_path / "s" / "scenes" / meta["scenes"][0]["id"])
    assert s.body == "moon" and np.nanmax(np.abs(s.truth.dem_m)) < 20000  # heights, not radii


def test_a_bad_product_fails_before_anything_is_written(tmp_path):
    dem, _ = _dem(tmp_path)
    bad = tmp_path / "bad.lbl"
    bad.write_bytes(b"PDS_VERSION_ID = PDS3\n\x00\xff garbage = = =\n")
    out = tmp_path / "suite"
    with pytest.raises(InputError, match=r"bad\.lbl"):
        ingest([dem, bad], out, tile=200, log=lambda m: None)
    assert not (out / "scenes").exists() and not (out / "suite.json").exists()


def test_rerun_resumes_and_changed_options_recompute(tmp_path):
    dem, _ = _dem(tmp_path)
    out = tmp_path / "suite"
    msgs: list[str] = []
    first = ingest([dem], out, tile=200, log=msgs.append)
    sha = json.loads((out / "suite.json").read_text())["sha256"]
    victim = out / "scenes" / first.scenes[1]
    import shutil

    shutil.rmtree(victim)  # as if the first run had been killed before this scene
    again = ingest([dem], out, tile=200, log=msgs.append)
    assert again.scenes == first.scenes and "(3 already done)" in msgs[-1]
    assert json.loads((out / "suite.json").read_text())["sha256"] == sha  # the same suite
    ingest([dem], out, tile=200, lander="alhat", log=msgs.append)  # another lander: all recomputed
    assert "(0 already done)" in msgs[-1]
    assert read_scene(out / "scenes" / first.scenes[0]).lander == "alhat"


def test_rendered_images_use_the_one_renderer_and_defaults_are_said(tmp_path):
    """A flat DEM rendered without noise would be one grey level; the one renderer (albedo
    field, sensor noise) gives texture like synthetic scenes; the default sun is printed."""
    dem = write_dem(tmp_path / "flat.tif", np.zeros((256, 256), np.float32))
    logs: list[str] = []
    rep = ingest([dem], tmp_path / "s", tile=256, log=logs.append)
    s = read_scene(tmp_path / "s" / "scenes" / rep.scenes[0])
    assert s.image.std() > 0.003 and 0.02 < s.image.mean() < 0.5  # flat ground at 10 deg sun: dim
    assert s.provenance.params["renderer"] == "nadir-1"
    assert any("default sun elevation 10 deg, azimuth 270 deg" in m for m in logs), logs


def test_splits_and_name(tmp_path):
    z = example_dem(512, 0.1, seed=3)
    dem = write_dem(tmp_path / "d.tif", z)
    argv = ["ingest", str(dem), "--tile", "128", "--splits", "0.5,0.25,0.25", "--name", "my-site", "--quiet"]
    assert main([*argv, "--split-seed", "4", "--out", str(tmp_path / "a")]) == 0
    a = json.loads((tmp_path / "a" / "suite.json").read_text())
    assert a["name"] == "my-site"
    assert [len(a["splits"][k]) for k in ("train", "val", "test")] == [8, 4, 4]
    assert {e["split"] for e in a["scenes"]} == {"train", "val", "test"}
    assert main([*argv, "--split-seed", "1", "--out", str(tmp_path / "b")]) == 0
    b = json.loads((tmp_path / "b" / "suite.json").read_text())
    assert a["splits"] != b["splits"] and a["sha256"] != b["sha256"]  # membership is part of the suite
    assert main([*argv[:3], "--tile", "128", "--splits", "0.5,0.5,0.5", "--out", str(tmp_path / "c")]) == 2


def test_upsampling_more_than_10x_warns(tmp_path):
    dem = write_dem(tmp_path / "c.tif", example_dem(64, 1.0, seed=1)[:24, :24], gsd=1.0)
    logs: list[str] = []
    ingest([dem], tmp_path / "s", tile=256, target_gsd_m=0.08, log=logs.append)
    assert any("upsamples" in m and "posts 12x" in m for m in logs), logs


def _augmented_ingest(tmp_path, out, **kw):
    """A 1 m DEM with a no-data corner, resampled to 0.25 m and augmented: every tile's
    scene draws craters, rocks and image noise from its own seeded stream."""
    z = example_dem(128, 1.0, seed=5).astype(np.float32)
    z[:40, :40] = -9999.0
    dem = write_dem(tmp_path / "dem1m.tif", z, gsd=1.0, nodata=-9999.0)
    return ingest(
        [dem], tmp_path / out, tile=128, target_gsd_m=0.25, augment="rocky-mare", seed=3,
        max_nodata=0.3, log=lambda m: None, **kw,
    )  # fmt: skip


def test_parallel_ingest_makes_the_sequential_suite(tmp_path):
    one = _augmented_ingest(tmp_path, "one")
    two = _augmented_ingest(tmp_path, "two", workers=2)
    meta = [json.loads((tmp_path / d / "suite.json").read_text()) for d in ("one", "two")]
    assert two.scenes == one.scenes and two.skipped_nodata == one.skipped_nodata > 0
    assert meta[0]["sha256"] == meta[1]["sha256"]  # every layer of every scene identical
    s = read_scene(tmp_path / "two" / "scenes" / two.scenes[0])
    assert len(s.rocks.x) > 0 and s.provenance.params["augment"]["n_rocks"] == len(s.rocks.x)
    with pytest.raises(InputError, match="--workers"):
        _augmented_ingest(tmp_path, "bad", workers=-1)
    assert not (tmp_path / "bad").exists()
