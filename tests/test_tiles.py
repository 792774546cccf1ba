"""``hdabench tiles`` and ``TileDataset`` (issue 12, first part)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import rasterio

from hdabench.cli import main
from hdabench.datasets.tiles import TileDataset, hazard_classes, write_tiles
from hdabench.io.scene_io import read_scene
from hdabench.util.errors import InputError


@pytest.fixture(scope="module")
def tiles(eval_suite: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tiles") / "t"
    write_tiles(str(eval_suite), out, size=128, stride=128, workers=1)
    return out


def test_tile_layers_equal_the_scene_truth_windows(eval_suite: Path, tiles: Path) -> None:
    ds = TileDataset(tiles)
    manifest = pd.read_csv(tiles / "manifest.csv")
    assert len(ds) == len(manifest) == 8 * 9  # 8 scenes of 384 px, 3 x 3 tiles of 128
    for i in (0, 4, len(ds) - 1):
        t = ds[i]
        scene = read_scene(eval_suite / "scenes" / t.meta["scene"])
        r0, c0 = int(t.meta["row"]), int(t.meta["col"])
        win = (slice(r0, r0 + 128), slice(c0, c0 + 128))
        np.testing.assert_array_equal(t.arrays["safe"], scene.truth.safe[win])
        np.testing.assert_array_equal(t.arrays["valid"], scene.truth.valid[win])
        np.testing.assert_array_equal(t.arrays["shadow"], scene.truth.shadow[win])
        np.testing.assert_array_equal(t.arrays["image"], scene.image[win])
        np.testing.assert_array_equal(t.arrays["slope_deg"], scene.truth.slope_deg[win])
        np.testing.assert_array_equal(t.arrays["hazard"], hazard_classes(scene)[win])
        # every tile pixel lies where the scene has it
        files = json.loads(t.meta["files"])
        with rasterio.open(tiles / files["image"]) as src:
            x, y = src.transform @ (5.5, 7.5)  # centre of tile pixel (row 7, col 5)
            assert src.crs.to_wkt() == scene.crs_wkt or src.crs == rasterio.crs.CRS.from_wkt(scene.crs_wkt)
        a, b, c, d, e, f = scene.transform
        assert x == pytest.approx(a * (c0 + 5.5) + b * (r0 + 7.5) + c)
        assert y == pytest.approx(d * (c0 + 5.5) + e * (r0 + 7.5) + f)
        # features clipped to the tile, tile-relative positions
        inside = (scene.rocks.x - c0 >= -0.5) & (scene.rocks.x - c0 < 127.5)
        inside &= (scene.rocks.y - r0 >= -0.5) & (scene.rocks.y - r0 < 127.5)
        assert len(t.rocks) == int(inside.sum())
        np.testing.assert_allclose(t.rocks["x"], scene.rocks.x[inside] - c0)


def test_hazard_classes_agree_with_the_truth(eval_suite: Path) -> None:
    scene = read_scene(next((eval_suite / "scenes").iterdir()))
    h = hazard_classes(scene)
    np.testing.assert_array_equal(h == 0, scene.truth.safe)
    np.testing.assert_array_equal(h == 255, ~scene.truth.valid)
    unsafe = scene.truth.valid & ~scene.truth.safe
    assert np.isin(h[unsafe], [1, 2, 3, 4, 5]).all()
    assert (h == 3).any() or (h == 2).any() or (h == 1).any()  # rough terrain has geometric hazards


def test_no_tile_leaves_its_scenes_split(eval_suite: Path, tiles: Path) -> None:
    meta = json.loads((eval_suite / "suite.json").read_text())
    split_of = {s["id"]: s["split"] for s in meta["scenes"]}
    m = pd.read_parquet(tiles / "manifest.parquet")
    assert (m["split"] == m["scene"].map(split_of)).all()
    train = TileDataset(tiles, split="train")
    assert set(train.table["scene"]) <= {s for s, v in split_of.items() if v == "train"}
    assert 0 < len(train) < len(m)


def test_deterministic_resumable_and_npz(eval_suite: Path, tiles: Path, tmp_path: Path) -> None:
    head = json.loads((tiles / "tiles.json").read_text())
    again = tmp_path / "again"
    write_tiles(str(eval_suite), again, size=128, stride=128, workers=2)
    assert json.loads((again / "tiles.json").read_text())["sha256"] == head["sha256"]
    # an interrupted run: one scene half written, another missing; the rerun completes both
    scenes = sorted(p for p in (again / "scenes").iterdir() if p.is_dir())
    shutil.rmtree(scenes[0])
    (scenes[1] / "tiles.json").unlink()
    (again / "manifest.parquet").unlink()
    rep = write_tiles(str(eval_suite), again, size=128, stride=128, workers=1)
    assert rep.reused == len(scenes) - 2
    assert json.loads((again / "tiles.json").read_text())["sha256"] == head["sha256"]
    npz = tmp_path / "npz"
    write_tiles(str(eval_suite), npz, split="test", size=192, stride=96, fmt="npz", workers=1)
    ds = TileDataset(npz)
    assert len(ds) == 2 * 9 and (ds.table["split"] == "test").all()
    t = ds[3]
    assert t.arrays["image"].shape == (192, 192) and t.arrays["hazard"].dtype == np.uint8
    first = (npz / json.loads(ds.table.iloc[0]["files"])["npz"]).read_bytes()
    write_tiles(str(eval_suite), tmp_path / "npz2", split="test", size=192, stride=96, fmt="npz", workers=1)
    assert (tmp_path / "npz2" / json.loads(ds.table.iloc[0]["files"])["npz"]).read_bytes() == first


def test_torch_adapter(tiles: Path) -> None:
    torch = pytest.importorskip("torch", reason="PyTorch is an optional extra, not installed here")
    ds = TileDataset(tiles).torch(layers=("image", "shadow"))
    x, y = ds[0]
    assert isinstance(x, torch.Tensor) and tuple(x.shape) == (2, 128, 128) and tuple(y.shape) == (128, 128)


def test_bad_tile_options(eval_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InputError, match="unknown layer"):
        write_tiles(str(eval_suite), tmp_path / "x", layers=("image", "dem"))
    with pytest.raises(InputError, match=r"no scene .* holds a whole 4096 px tile"):
        write_tiles(str(eval_suite), tmp_path / "y", size=4096, workers=1)
    rc = main(["tiles", str(eval_suite), "--size", "4", "--out", str(tmp_path / "z")])
    assert rc == 2 and "--size must be >= 8" in capsys.readouterr().err
