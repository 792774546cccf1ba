"""The wheel holds every module and data file the checkout has (what the tests import)."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# installed namespace -> folder in the repository (DESIGN.md, "Layout")
MAPPED = {
    "hdabench": "hdabench",
    "hdabench/loaders": "loaders",
    "hdabench/baselines": "baselines",
    "hdabench/metrics": "metrics",
    "hdabench/leaderboard": "leaderboard",
}
DATA_SUFFIXES = (".toml", ".typed")


def _expected() -> set[str]:
    """Wheel paths of every .py and data file in the mapped folders of the checkout."""
    out = set()
    for installed, folder in MAPPED.items():
        base = ROOT / folder
        for f in base.rglob("*"):
            if "__pycache__" in f.parts or not f.is_file():
                continue
            if f.suffix == ".py" or f.suffix in DATA_SUFFIXES:
                rel = f.relative_to(base).as_posix()
                # a mapped folder nested in another (loaders/ is not inside hdabench/) never overlaps
                out.add(f"{installed}/{rel}")
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    dist = tmp_path_factory.mktemp("dist")
    # build from a copy: an in-tree build reuses build/lib, which would hide a missing package
    src = tmp_path_factory.mktemp("src") / "hdabench"
    skip = (".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "results", "out")
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(*skip))
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist),
         str(src)],
        capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    if proc.returncode != 0:
        pytest.fail(f"building the wheel failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    (whl,) = dist.glob("hdabench-*.whl")
    return whl


def test_wheel_has_every_module_and_data_file(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = sorted(_expected() - names)
    assert not missing, f"missing from the wheel: {missing}"
    for must in (
        "hdabench/synth/terrain.py",
        "hdabench/render/photometry.py",
        "hdabench/data/landers.toml",
        "hdabench/data/recipes/isis3-testdata.toml",
        "hdabench/baselines/posada/stages.py",
    ):
        assert must in names


def test_wheel_registers_the_cli_and_methods(wheel: Path) -> None:
    z = zipfile.ZipFile(wheel)
    ep = next(n for n in z.namelist() if n.endswith(".dist-info/entry_points.txt"))
    text = z.read(ep).decode()
    assert "hdabench = hdabench.cli:entry_point" in text
    for name in ("oracle", "posada", "random", "shadow"):
        assert f"{name} = hdabench.baselines." in text
