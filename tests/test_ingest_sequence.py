"""``hdabench ingest DEM --frames DIR --poses DIR``: bring-your-own descent sequences (issue 11)."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import write_dem

from hdabench.cli import main
from hdabench.datasets.demo import example_dem
from hdabench.harness.evaluate import evaluate
from hdabench.io.colmap_text import write_model
from hdabench.io.scene_io import read_scene, read_scene_input
from hdabench.loaders.ingest import ingest
from hdabench.render.camera import PinholeCamera
from hdabench.render.perspective import HeightGrid, TerrainScene, render_radiance
from hdabench.render.trajectory import GlideApproach, glide_poses
from hdabench.util.errors import InputError

GSD = 0.1


def _sequence(tmp_path: Path, n: int = 4) -> tuple[Path, Path, Path, list]:  # type: ignore[type-arg]
    """A 256 x 256 DEM GeoTIFF (map x 0..25.6 m east, y 0..-25.6 m) and frames rendered over it."""
    z = example_dem(256, GSD, seed=4).astype(np.float32)
    dem = write_dem(tmp_path / "dem.tif", z)
    grid = HeightGrid(z, np.full(z.shape, 0.12), GSD / 2, -GSD / 2, GSD)
    cam = PinholeCamera(96, 96, 96 / 0.25, 96 / 0.25, 48.0, 48.0)
    aim = np.array([12.8, -12.8, float(z[128, 128])])
    poses = glide_poses(GlideApproach(50.0, 30.0, 10.0, 3.0), aim, 45.0, n)
    frames, posedir = tmp_path / "frames", tmp_path / "poses"
    frames.mkdir()
    names = [f"img_{k:02d}.png" for k in range(n)]
    scene = TerrainScene([grid])
    for p, name in zip(poses, names, strict=True):
        fr = render_radiance(scene, cam, p.R, p.t, 50.0, 100.0)
        cv2.imwrite(str(frames / name), np.clip(fr.radiance_if / 0.2 * 65535, 0, 65535).astype(np.uint16))
    write_model(posedir, cam, [(p.R, p.t) for p in poses], names)
    return dem, frames, posedir, poses


def test_ingested_sequence_round_trips_and_evaluates(tmp_path: Path) -> None:
    dem, frames, posedir, poses = _sequence(tmp_path)
    quiet = {"log": lambda m: None}
    rep = ingest([dem], tmp_path / "suite", tile=256, frames_dir=frames, poses_dir=posedir, **quiet)
    meta = json.loads((tmp_path / "suite" / "suite.json").read_text())
    assert meta["frames"] == 4 and meta["frame_px"] == [96, 96]
    si = read_scene_input(tmp_path / "suite" / "scenes" / rep.scenes[0], with_frames=True)
    assert len(si.frames) == 4 and si.frames[0].bits == 16
    for f, p, name in zip(si.frames, poses, sorted(frames.iterdir()), strict=True):
        np.testing.assert_allclose(f.R, p.R, atol=1e-12)
        np.testing.assert_allclose(f.t, p.t, atol=1e-9)
        dn = cv2.imread(str(name), cv2.IMREAD_UNCHANGED)
        np.testing.assert_array_equal(np.rint(f.image * 65535).astype(np.uint16), dn)
    assert read_scene(tmp_path / "suite" / "scenes" / rep.scenes[0]).true_poses == ()
    res = evaluate("random", str(tmp_path / "suite"), split="test", track="sequence",
                   out=tmp_path / "res", log=lambda m: None)  # fmt: skip
    assert res.summary["n_failed"] == 0 and res.summary["dem_coverage"] == 0.0
    assert "recon-v1" in res.summary["metric_groups"]
    # a rerun resumes (same key), other options would recompute
    rep2 = ingest([dem], tmp_path / "suite", tile=256, frames_dir=frames, poses_dir=posedir, **quiet)
    assert rep2.scenes == rep.scenes


def _cli(*args: str) -> int:
    return main(["ingest", *args])


@pytest.mark.parametrize(
    ("breakage", "message"),
    [
        ("missing_frame", r"images.txt:\d+: names 'img_02.png', which is not in"),
        ("not_rotation", r"images.txt:\d+: quaternion norm .* not a rotation"),
        ("singular_camera", r"cameras.txt:\d+: singular camera"),
        ("folder_in_name", r"images.txt:\d+: image name '../img_01.png' must be a file name"),
        ("wrong_size", r"img_00.png: 80x96 px, but its camera in cameras.txt is 96x96"),
        ("colour_frame", r"img_00.png: 3 bands"),
        ("far_poses", r"no tile of .* is seen by two frames"),
        ("unknown_camera", r"images.txt:\d+: image 'img_00.png' uses camera 7"),
    ],
)
def test_bad_sequences_fail_with_the_file_and_line(
    tmp_path: Path, breakage: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    dem, frames, posedir, _ = _sequence(tmp_path)
    images = posedir / "images.txt"
    lines = images.read_text().splitlines()
    data = [k for k, ln in enumerate(lines) if ln and not ln.startswith("#")]
    if breakage == "missing_frame":
        (frames / "img_02.png").unlink()
    elif breakage == "not_rotation":
        f = lines[data[1]].split()
        f[1] = "2.0"
        lines[data[1]] = " ".join(f)
    elif breakage == "singular_camera":
        (posedir / "cameras.txt").write_text("1 PINHOLE 96 96 0 384 48 48\n")
    elif breakage == "folder_in_name":
        lines[data[1]] = lines[data[1]].replace("img_01.png", "../img_01.png")
    elif breakage == "wrong_size":
        cv2.imwrite(str(frames / "img_00.png"), np.zeros((96, 80), np.uint16))
    elif breakage == "colour_frame":
        cv2.imwrite(str(frames / "img_00.png"), np.zeros((96, 96, 3), np.uint8))
    elif breakage == "far_poses":
        for k in data:
            f = lines[k].split()
            f[5] = str(float(f[5]) + 1e5)
            lines[k] = " ".join(f)
    elif breakage == "unknown_camera":
        f = lines[data[0]].split()
        f[8] = "7"
        lines[data[0]] = " ".join(f)
    images.write_text("\n".join(lines) + "\n")
    out = tmp_path / "suite"
    rc = _cli(str(dem), "--tile", "256", "--frames", str(frames), "--poses", str(posedir), "--out", str(out))
    err = capsys.readouterr().err
    assert rc == 2
    import re

    assert re.search(message, err), err
    assert "Traceback" not in err
    assert not (out / "suite.json").exists()


def test_frames_need_poses_and_one_product(tmp_path: Path) -> None:
    dem, frames, posedir, _ = _sequence(tmp_path, n=2)
    with pytest.raises(InputError, match="--frames and --poses go together"):
        ingest([dem], tmp_path / "s", frames_dir=frames, log=lambda m: None)
    with pytest.raises(InputError, match="one DEM product"):
        ingest([dem, dem], tmp_path / "s", frames_dir=frames, poses_dir=posedir, log=lambda m: None)


def test_times_txt_gives_the_landing_track_its_frame_times(tmp_path: Path) -> None:
    dem, frames, posedir, _ = _sequence(tmp_path)
    quiet = {"log": lambda m: None}
    ingest([dem], tmp_path / "plain", tile=256, frames_dir=frames, poses_dir=posedir, **quiet)
    with pytest.raises(InputError, match="carry no times"):
        evaluate("nominal", str(tmp_path / "plain"), "test", 1, tmp_path / "r0", track="landing", **quiet)
    assert not (tmp_path / "r0").exists()  # refused before anything is written
    (posedir / "times.txt").write_text("# name seconds\nimg_00.png 100.0\nimg_01.png 101.5\nimg_02.png 103\n")
    with pytest.raises(InputError, match=r"times.txt: no time for 1 frame\(s\), the first 'img_03.png'"):
        ingest([dem], tmp_path / "bad", tile=256, frames_dir=frames, poses_dir=posedir, **quiet)
    (posedir / "times.txt").write_text("img_00.png 100\nimg_01.png 101.5\nimg_02.png 103\nimg_03.png 104.5\n")
    rep = ingest([dem], tmp_path / "timed", tile=256, frames_dir=frames, poses_dir=posedir, **quiet)
    si = read_scene_input(tmp_path / "timed" / "scenes" / rep.scenes[0])
    assert [f.time_s for f in si.frames] == [0.0, 1.5, 3.0, 4.5]
    res = evaluate("nominal", str(tmp_path / "timed"), "test", 1, tmp_path / "r", track="landing", **quiet)
    assert res.summary["n_failed"] == 0 and res.summary["on_nominal"] == 1.0
