"""Every hdabench 0.1 module path still imports (issue 35): the flat modules of 0.1 (read from
its tree, commit 0eab3ed^) are deprecated aliases that warn and give the same objects as the
modules their names moved to; where a path is a package now, its 0.1 names import from it."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

# 0.1 path, one of its names, where that name lives now (the deprecated aliases warn)
ALIASES = [
    ("hdabench.atomic", "write_text_atomic", "hdabench.util.atomic"),
    ("hdabench.cluster", "connect", "hdabench.exec.cluster"),
    ("hdabench.colmap_text", "read_images", "hdabench.io.colmap_text"),
    ("hdabench.crs", "local_metric_crs", "hdabench.model.crs"),
    ("hdabench.demo", "write_demo", "hdabench.datasets.demo"),
    ("hdabench.errors", "InputError", "hdabench.util.errors"),
    ("hdabench.evaluate", "evaluate", "hdabench.harness.evaluate"),
    ("hdabench.evaluate", "open_suite", "hdabench.datasets.suite_ref"),
    ("hdabench.fitting", "fitted_model", "hdabench.harness.fitting"),
    ("hdabench.fixedmath", "exp", "hdabench.util.fixedmath"),
    ("hdabench.interrupts", "on_signal", "hdabench.util.interrupts"),
    ("hdabench.landers", "get_lander", "hdabench.model.landers"),
    ("hdabench.lidar_cast", "cast_dem", "hdabench.lidar.perspective"),
    ("hdabench.memory", "release_freed_memory", "hdabench.util.memory"),
    ("hdabench.paths", "data_dir", "hdabench.util.paths"),
    ("hdabench.procs", "resolve_workers", "hdabench.exec.procs"),
    ("hdabench.registry", "load_method", "hdabench.methods.registry"),
    ("hdabench.scene_io", "read_scene", "hdabench.io.scene_io"),
    ("hdabench.scene_io", "sha256_file", "hdabench.util.hashing"),
    ("hdabench.show", "show_scene", "hdabench.harness.show"),
    ("hdabench.suites", "get_suite", "hdabench.datasets.catalog"),
    ("hdabench.suites", "build_suite", "hdabench.datasets.build"),
    ("hdabench.suites", "MOON_CLASSES", "hdabench.synth.classes"),
    ("hdabench.sweep", "sweep", "hdabench.harness.sweep"),
    ("hdabench.tomlfile", "read_toml", "hdabench.util.tomlfile"),
    ("hdabench.verify", "verify_suite", "hdabench.datasets.verify"),
    ("hdabench.workpool", "WorkerPool", "hdabench.exec.workpool"),
    ("hdabench.leaderboard.render", "render", "hdabench.leaderboard.publish"),
    ("hdabench.leaderboard.render", "collect", "hdabench.leaderboard.tables"),
    ("hdabench.loaders.ingest_tiles", "make_tile", "hdabench.loaders.ingest_scenes"),
    ("hdabench.loaders.tiling", "grid_tiles", "hdabench.loaders.cutting"),
    ("hdabench.loaders.tiling", "tile_windows", "hdabench.util.windows"),
]
# paths that are packages or live modules now, with 0.1 names that moved out of them
KEPT = [
    ("hdabench.lidar", "simulate_dem", "hdabench.lidar.simulate"),
    ("hdabench.lidar", "LidarProfile", "hdabench.lidar.profile"),
    ("hdabench.lidar", "VERSION", "hdabench.lidar.parallel"),
    ("hdabench.cli", "BODY_NAMES", "hdabench.util.constants"),
    ("hdabench.tiles", "clip_features", "hdabench.datasets.tile_layers"),
    ("hdabench.loaders.labels", "parse_pds4", "hdabench.loaders.pds4"),
    ("hdabench.leaderboard.html", "N_BOOT", "hdabench.leaderboard.stats"),
    ("hdabench.baselines.posada.sfm", "align_to_navigation", "hdabench.baselines.posada.bundle"),
]


@pytest.mark.parametrize(("old", "name", "new"), ALIASES)
def test_a_0_1_module_path_imports_with_a_deprecation_warning(old: str, name: str, new: str) -> None:
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=rf"{old.replace('.', '[.]')} is deprecated"):
        alias = importlib.import_module(old)
    assert getattr(alias, name) is getattr(importlib.import_module(new), name)


@pytest.mark.parametrize(("old", "name", "new"), KEPT)
def test_a_0_1_name_imports_from_its_package(old: str, name: str, new: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # hdabench.tiles is itself an alias
        got = getattr(importlib.import_module(old), name)
    assert got is getattr(importlib.import_module(new), name)


def test_an_unknown_name_of_an_alias_is_one_clear_error() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        alias = importlib.import_module("hdabench.registry")
    with pytest.raises(AttributeError, match=r"hdabench\.registry.*deprecated.*no attribute 'nope'"):
        alias.nope  # noqa: B018


def test_the_scripts_of_issue_35_run_as_written() -> None:
    code = "from hdabench.scene_io import read_scene\nfrom hdabench.registry import load_method\nprint('ok')"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
