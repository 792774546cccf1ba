"""The CLI's stable basics: version, module entry, landers list, demo."""

from __future__ import annotations

import subprocess
import sys

import pytest
import rasterio

from hdabench import __version__
from hdabench.cli import main


def test_version_module_entry():
    out = subprocess.run([sys.executable, "-m", "hdabench", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"hdabench {__version__}"


def test_list_landers(capsys):
    assert main(["list", "landers"]) == 0
    text = capsys.readouterr().out
    for name in ("nova-c", "alhat", "apollo-lm"):
        assert name in text


def test_unknown_command_is_one_line_error(capsys):
    assert main(["frobnicate"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_demo_writes_dem_and_truth(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--size", "128"]) == 0
    for name in ("example_dem.tif", "truth_plane.tif", "truth_pads-v2.tif"):
        with rasterio.open(tmp_path / name) as src:
            assert src.shape == (128, 128)
    assert "safe" in capsys.readouterr().out


def test_list_terrains(capsys):
    assert main(["list", "terrains"]) == 0
    text = capsys.readouterr().out
    assert "rocky-mare" in text and "mars-rocky" in text and " mars " in text


def test_list_lidars(capsys):
    assert main(["list", "lidars"]) == 0
    text = capsys.readouterr().out
    assert "alhat-perspective-lidar  perspective" in text and "alhat-flash-lidar        parallel" in text


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["eval", "--help"], ["(default: test)", "(default: 1)", "(default: results)"]),
        (["ingest", "--help"], ["(default: 1024)", "(default: 0)", "(default: nova-c)", "else 10"]),
        (["truth", "--help"], ["(default: pads-v2)", "(default: 10.0)", "(default: 1024)"]),
        (["leaderboard", "--help"], ["(default: md)"]),
        (["fetch", "--help"], ["(default: .)"]),
    ],
)
def test_help_states_defaults(argv, needles, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for n in needles:
        assert n in out, (n, out)
    assert "(default: None)" not in out


def test_info_says_what_is_unknown(tmp_path, capsys):
    import numpy as np
    import rasterio

    img = tmp_path / "frame.tif"
    with rasterio.open(img, "w", driver="GTiff", width=40, height=30, count=1, dtype="uint8") as dst:
        dst.write(np.full((1, 30, 40), 7, np.uint8))
    assert main(["info", str(img)]) == 0
    out = capsys.readouterr().out
    assert "30 rows x 40 columns" in out
    assert "gsd unknown" in out and "--gsd METRES" in out
    assert "DN x 1 + 0 - 0" not in out and "stored DN" in out
