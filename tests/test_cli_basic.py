"""The CLI's stable basics: version, module entry, landers list, demo."""

from __future__ import annotations

import subprocess
import sys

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
