"""Edited scene metadata is refused by name (issue 21): ``eval``, ``tiles`` and
``hdabench verify`` check suite.json against its own sha256 and every scene.json against
the sha256 suite.json records for it."""

from __future__ import annotations

import json
import shutil

import pytest

from hdabench.cli import main
from hdabench.datasets.tiles import write_tiles
from hdabench.harness.evaluate import evaluate, open_suite
from hdabench.io.scene_io import read_scene_input
from hdabench.util.errors import IntegrityError


@pytest.fixture
def copy(eval_suite, tmp_path):  # type: ignore[no-untyped-def]
    out = tmp_path / "copy"
    shutil.copytree(eval_suite, out)
    return out


def _first_scene(folder):  # type: ignore[no-untyped-def]
    return json.loads((folder / "suite.json").read_text())["scenes"][1]["id"]


def _edit(folder, sid, **changes):  # type: ignore[no-untyped-def]
    p = folder / "scenes" / sid / "scene.json"
    meta = json.loads(p.read_text())
    for k, v in changes.items():
        if k == "incidence_deg":
            meta["sun"]["incidence_deg"] = v
        else:
            meta[k] = v
    p.write_text(json.dumps(meta, indent=1, sort_keys=True))


def test_an_untouched_suite_verifies(copy, capsys):
    assert main(["verify", str(copy)]) == 0
    out = capsys.readouterr().out
    assert "files checked: OK" in out and "differs" not in out


def test_an_edited_sun_and_pixel_size_are_refused_by_name(copy, capsys, tmp_path):
    sid = _first_scene(copy)
    _edit(copy, sid, incidence_deg=60.0, gsd_m=0.12)
    with pytest.raises(IntegrityError, match=f"scene {sid}: scene.json has sha256"):
        evaluate("random", str(copy), split="all", out=tmp_path / "R", log=lambda m: None)
    assert not (tmp_path / "R").exists()  # refused before anything is written
    with pytest.raises(IntegrityError, match=f"scene {sid}"):
        write_tiles(str(copy), tmp_path / "T", split="all", size=128, stride=128)
    assert main(["eval", "random", "--suite", str(copy), "--split", "all", "--out", str(tmp_path / "R")]) == 2
    assert f"scene {sid}: scene.json" in capsys.readouterr().err
    assert main(["verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert f"differs: scene {sid}: scene.json" in out and "1 difference(s)" in out


@pytest.mark.parametrize("shape", [[1000000000, 1000000000], [0, 0], [-5, 256], [256]])
def test_an_edited_shape_is_refused(copy, tmp_path, shape):
    sid = _first_scene(copy)
    _edit(copy, sid, shape=shape)
    with pytest.raises(IntegrityError, match=f"scene {sid}"):
        evaluate("random", str(copy), split="all", out=tmp_path / "R", log=lambda m: None)
    # read on its own (no suite to compare with), the scene file is still checked
    with pytest.raises(Exception, match="shape"):
        read_scene_input(copy / "scenes" / sid)


def test_an_edited_suite_json_and_a_changed_layer_are_found(copy, capsys):
    meta = json.loads((copy / "suite.json").read_text())
    sid = meta["scenes"][0]["id"]
    meta["scenes"][0]["split"] = "test" if meta["scenes"][0]["split"] != "test" else "train"
    (copy / "suite.json").write_text(json.dumps(meta, indent=1))
    with pytest.raises(IntegrityError, match="was edited"):
        open_suite(str(copy))
    meta["scenes"][0]["scene_sha256"] = "0" * 64
    (copy / "suite.json").write_text(json.dumps(meta, indent=1))
    with pytest.raises(IntegrityError, match=r"suite\.json was edited"):
        open_suite(str(copy))
    other = meta["scenes"][2]["id"]
    with (copy / "scenes" / other / "safe.tif").open("r+b") as f:
        f.seek(-8, 2)
        f.write(b"\x01" * 8)
    assert main(["verify", str(copy)]) == 1
    out = capsys.readouterr().out
    assert "suite.json" in out and f"scene {sid}: scene.json" in out and f"scene {other}: safe.tif" in out
