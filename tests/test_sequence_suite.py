"""COLMAP text models, the descent suite and the sequence track (issue 11)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hdabench.datasets.build import build_suite
from hdabench.datasets.catalog import get_suite
from hdabench.io.colmap_text import (
    quaternion_to_rotation,
    read_cameras,
    read_images,
    rotation_to_quaternion,
    write_model,
)
from hdabench.render.camera import PinholeCamera, look_at
from hdabench.render.trajectory import GlideApproach
from hdabench.util.errors import InputError

TINY = {"size": 256, "frames": 3, "frame_px": 96, "sun_elevations_deg": (10.0, 20.0),
        "approach": GlideApproach(60.0, 25.0, 20.0, 5.0)}  # fmt: skip


def _tiny_override():  # type: ignore[no-untyped-def]
    from hdabench.synth.classes import MOON_CLASSES

    return {**TINY, "classes": MOON_CLASSES[1:2]}


@pytest.fixture(scope="module")
def descent(tmp_path_factory: pytest.TempPathFactory) -> Path:

    return build_suite(
        replace(get_suite("synth-moon-descent-v1"), **_tiny_override()), tmp_path_factory.mktemp("d") / "s", 1
    )


def test_quaternion_round_trip() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        R, _t = look_at(rng.normal(size=3) * 100, rng.normal(size=3), up=tuple(rng.normal(size=3)))
        np.testing.assert_allclose(quaternion_to_rotation(rotation_to_quaternion(R)), R, atol=1e-12)


def test_model_round_trip(tmp_path: Path) -> None:
    cam = PinholeCamera(64, 48, 100.0, 101.0, 32.0, 24.0)
    poses = [look_at([0, -10.0 * k, 100], [0, 0, 0]) for k in range(3)]
    write_model(tmp_path, cam, poses, ["a.png", "b.png", "c.png"])
    assert read_cameras(tmp_path / "cameras.txt") == {1: cam}
    ims = read_images(tmp_path / "images.txt")
    assert [i.name for i in ims] == ["a.png", "b.png", "c.png"]
    for im, (R, t) in zip(ims, poses, strict=True):
        np.testing.assert_allclose(im.R, R, atol=1e-12)
        np.testing.assert_allclose(im.t, t, atol=1e-12)


@pytest.mark.parametrize(
    ("file", "text", "match"),
    [
        ("cameras.txt", "1 PINHOLE 64 48 0 100 32 24\n", r"cameras.txt:1: singular camera"),
        ("cameras.txt", "1 OPENCV 64 48 1 1 1 1 0 0 0 0\n", r"cameras.txt:1: camera model OPENCV"),
        ("cameras.txt", "# only a comment\n1 PINHOLE 64\n", r"cameras.txt:2: expected"),
        ("images.txt", "1 2 0 0 0 0 0 0 1 a.png\n\n", r"images.txt:1: quaternion norm 2"),
        ("images.txt", "1 1 0 0 0 0 0 nan 1 a.png\n\n", r"images.txt:1: bad image line"),
        ("images.txt", "1 1 0 0 0 0 0 0 1 a.png\n\n1 1 0 0 0 0 0 0 1 b.png\n\n", r"given twice"),
    ],
)
def test_bad_model_files(tmp_path: Path, file: str, text: str, match: str) -> None:
    p = tmp_path / file
    p.write_text(text)
    reader = read_cameras if file == "cameras.txt" else read_images
    with pytest.raises(InputError, match=match):
        reader(p)


def test_descent_suite_layout_and_determinism(descent: Path, tmp_path: Path) -> None:
    from hdabench.io.scene_io import read_scene

    meta = json.loads((descent / "suite.json").read_text())
    assert (
        meta["complete"]
        and meta["frames"] == 3
        and sorted(s["split"] for s in meta["scenes"]) == ["test", "val"]
    )
    again = build_suite(replace(get_suite("synth-moon-descent-v1"), **_tiny_override()), tmp_path / "s2", 1)
    assert json.loads((again / "suite.json").read_text())["sha256"] == meta["sha256"]
    sd = descent / "scenes" / meta["scenes"][0]["id"]
    assert (sd / "frames" / "cameras.txt").read_text().splitlines()[-1].startswith("1 PINHOLE 96 96 ")
    scene = read_scene(sd)
    assert len(scene.frames) == 3 and len(scene.true_poses) == 3
    fr = scene.frames[0]
    assert fr.image.shape == (96, 96) and fr.bits == 11 and 0.05 < float(fr.image.mean()) < 0.95
    # navigation poses are the true ones plus errors of the stated size
    d = [
        np.linalg.norm(-f.R.T @ f.t + p.R.T @ p.t)
        for f, p in zip(scene.frames, scene.true_poses, strict=True)
    ]
    assert 0 < np.mean(d) < 5.0
    import cv2

    dn = cv2.imread(str(sd / "frames" / "frame_000.png"), cv2.IMREAD_UNCHANGED)
    assert dn.dtype == np.uint16 and dn.max() <= 2047
    np.testing.assert_array_equal((dn / 2047.0).astype(np.float32), fr.image)  # stored DN are exact


def test_sequence_track_gets_frames_and_2d_track_does_not(descent: Path, tmp_path: Path) -> None:
    from hdabench.harness.evaluate import evaluate

    method = tmp_path / "m.py"
    want = tmp_path / "want"
    method.write_text(
        "import numpy as np\nfrom hdabench.methods.contract import Detection\n"
        "def method(scene):\n"
        f"    want = int(open({str(want)!r}).read())\n"
        "    if len(scene.frames) != want:\n"
        "        raise ValueError(f'{len(scene.frames)} frames')\n"
        "    return Detection(safety=np.ones(scene.shape, np.float32))\n"
    )
    (tmp_path / "want").write_text("3")
    res = evaluate(
        f"{method}:method", str(descent), "all", 1, tmp_path / "r", track="sequence", log=lambda s: None
    )
    assert (res.table["status"] == "ok").all()
    (tmp_path / "want").write_text("0")
    res = evaluate(f"{method}:method", str(descent), "all", 1, tmp_path / "r", track="2d", log=lambda s: None)
    assert (res.table["status"] == "ok").all()
    assert res.folder.name == "default"


def test_sequence_track_needs_a_sequence_suite(tmp_path: Path) -> None:
    from hdabench.harness.evaluate import evaluate

    plain = build_suite(
        replace(get_suite("synth-moon-tiny"), size=128, sun_elevations_deg=(20.0,)), tmp_path / "t", 1
    )
    with pytest.raises(InputError, match="no descent frames"):
        evaluate("random", str(plain), "all", 1, tmp_path / "r", track="sequence", log=lambda s: None)


def test_frames_option_only_for_sequence_suites(tmp_path: Path) -> None:

    with pytest.raises(InputError, match="no descent frames"):
        build_suite("synth-moon-tiny", tmp_path / "x", 1, frames=5)
    with pytest.raises(InputError, match=r"2\.\.50"):
        build_suite("synth-moon-descent-v1", tmp_path / "y", 1, frames=51)


def test_posada_branches_on_the_sequence_track(descent: Path, tmp_path: Path) -> None:
    """All three variants run on a sequence suite; recon-v1 is scored beside hda-v1, whose
    figures for branches=2d are those of the 2d track (version 2 answers as version 1)."""
    from hdabench.harness.evaluate import evaluate

    out = {}
    for b in ("2d", "3d", "2d+3d"):
        res = evaluate("posada", str(descent), "all", 1, tmp_path / "r", run=b, track="sequence",
                       params={"branches": b}, log=lambda s: None)  # fmt: skip
        assert res.summary["n_failed"] == 0
        assert res.summary["metric_groups"] == ["hda-v1", "recon-v1"]
        assert 0.0 <= res.summary["dem_coverage"] <= 1.0
        out[b] = res.summary
    assert out["2d"]["dem_coverage"] == 0.0  # the 2D branch reconstructs nothing
    flat = evaluate("posada", str(descent), "all", 1, tmp_path / "r", run="flat", log=lambda s: None)
    assert "dem_rmse_m" not in flat.summary and "metric_groups" in flat.summary
    assert flat.summary["p_safe_top1"] == out["2d"]["p_safe_top1"]
    assert flat.summary["false_safe_rate"] == out["2d"]["false_safe_rate"]


def test_stage_figure_adds_the_3d_figure(
    descent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hdabench.cli import main

    scene_dir = next((descent / "scenes").iterdir())
    out = tmp_path / "st.png"
    assert main(["show", str(scene_dir), "--method", "posada", "--stages", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out), str(tmp_path / "st-3d.png")]
    assert out.stat().st_size > 10_000 and (tmp_path / "st-3d.png").stat().st_size > 10_000
