"""Shared fixtures: small GeoTIFF DEMs written by code at test time."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

from hdabench.datasets.build import build_suite
from hdabench.datasets.catalog import get_suite
from hdabench.model.crs import local_metric_crs
from hdabench.model.landers import LanderProfile, get_lander

REALDATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "realdata"


def write_dem(path: Path, z: np.ndarray, gsd: float = 0.1, crs=None, transform=None, nodata=None) -> Path:
    """Write a float32 DEM GeoTIFF (local lunar metric frame by default)."""
    crs = local_metric_crs("moon", 0.0, 0.0) if crs is None else crs
    transform = Affine(gsd, 0, 0, 0, -gsd, 0) if transform is None else transform
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=z.shape[0],
        width=z.shape[1],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as dst:
        dst.write(z.astype(np.float32), 1)
    return path


def custom_lander(base: str = "alhat", **changes) -> LanderProfile:
    """A built-in profile with some fields changed."""
    import dataclasses

    return dataclasses.replace(get_lander(base), **changes)


@pytest.fixture
def alhat() -> LanderProfile:
    return get_lander("alhat")


# the one small variant of synth-moon-v1 the tests build (8 scenes of 384 px: 2 classes x 2 sun
# elevations x 2 replicates), once per session, shared by the build, eval and baseline tests
MINI = {"size": 384, "replicates": 2, "sun_elevations_deg": (10.0, 20.0)}


def mini_override():  # type: ignore[no-untyped-def]
    from hdabench.synth.classes import MOON_CLASSES

    return {**MINI, "classes": MOON_CLASSES[1:3]}


@pytest.fixture(scope="session")
def mini_build(tmp_path_factory):
    """(folder, build log) of the shared small suite."""

    out = tmp_path_factory.mktemp("suite") / "synth-moon-v1"
    logs: list[str] = []
    build_suite(replace(get_suite("synth-moon-v1"), **mini_override()), out, workers=1, log=logs.append)
    return out, logs


@pytest.fixture(scope="session")
def eval_suite(mini_build):
    """The shared small suite's folder (eval and baseline tests)."""
    return mini_build[0]
