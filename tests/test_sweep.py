"""Robustness sweeps (issue 14): variants keep the terrain and change only the factor; the
sweep writes a row per value; variants are built once and reused."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from hdabench.harness.evaluate import open_suite
from hdabench.harness.sweep import parse_over, sweep
from hdabench.io.scene_io import read_scene
from hdabench.util.errors import InputError


def test_a_sun_sweep_keeps_the_terrain_and_changes_the_sun(
    eval_suite: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HDABENCH_DATA", str(tmp_path / "data"))
    logs: list[str] = []
    res = sweep("oracle", str(eval_suite), "test", "sun_elevation=5,30", out=tmp_path / "r", log=logs.append)
    rows = list(csv.DictReader((res.folder / "sweep.csv").open()))
    assert [float(r["value"]) for r in rows] == [5.0, 30.0]
    assert all(float(r["false_safe_rate"]) == 0.0 for r in rows)  # the oracle is exact on every variant
    assert (res.folder / "sweep.png").stat().st_size > 1000 and "| 5 |" in (
        res.folder / "sweep.md"
    ).read_text()
    base = open_suite(str(eval_suite))
    v5 = open_suite(
        str(tmp_path / "data" / "sweeps" / f"synth-moon-v1-{base.meta['sha256'][:12]}" / "sun_elevation=5")
    )
    v30 = open_suite(str(v5.folder.parent / "sun_elevation=30"))
    assert v5.meta["variant_of"]["factor"] == "sun_elevation" and v5.meta["sha256"] != v30.meta["sha256"]
    for sid, a, b in zip(base.scene_ids("test"), v5.scene_ids("test"), v30.scene_ids("test"), strict=True):
        s0, s5, s30 = (
            read_scene(f / "scenes" / i) for f, i in ((base.folder, sid), (v5.folder, a), (v30.folder, b))
        )
        np.testing.assert_array_equal(s0.truth.dem_m, s5.truth.dem_m)  # same terrain
        np.testing.assert_array_equal(s0.truth.slope_deg, s30.truth.slope_deg)
        assert s0.sun.azimuth_deg == s5.sun.azimuth_deg and s5.sun.incidence_deg == pytest.approx(85.0)
        assert s5.truth.shadow.mean() > s30.truth.shadow.mean()  # a lower sun casts more shadow
    # a second sweep reuses the variants (nothing rebuilt: same sha256) and the runs resume
    again = sweep(
        "oracle", str(eval_suite), "test", "sun_elevation=5", out=tmp_path / "r", log=lambda m: None
    )
    assert again.rows[0]["suite_sha256"] == v5.meta["sha256"]
    assert (
        json.loads((Path(again.rows[0]["results"]) / "run.json").read_text())["suite"]["sha256"]
        == v5.meta["sha256"]
    )


def test_bad_factors_are_refused() -> None:
    for bad in ("alt=1,2", "sun_elevation=", "sun_elevation=5,5", "sun_elevation=95", "noise=-1", "noise"):
        with pytest.raises(InputError, match="--over"):
            parse_over(bad)
    assert parse_over("noise=0,40") == ("noise", [0.0, 40.0])
    assert parse_over("gsd=0.1,0.4") == ("gsd", [0.1, 0.4])
    with pytest.raises(InputError, match="> 0 m"):
        parse_over("gsd=0")


def test_a_gsd_variant_blurs_the_image_and_keeps_the_truth(
    eval_suite: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hdabench.harness.sweep import build_variant

    monkeypatch.setenv("HDABENCH_DATA", str(tmp_path / "data"))
    base = open_suite(str(eval_suite))
    sid = base.scene_ids("test")[0]
    s0 = read_scene(base.folder / "scenes" / sid)
    with pytest.raises(InputError, match="finer than the scene"):
        build_variant(base, "test", "gsd", s0.gsd_m / 2, 1, lambda m: None)
    v = open_suite(str(build_variant(base, "test", "gsd", s0.gsd_m * 4, 1, lambda m: None)))
    s4 = read_scene(v.folder / "scenes" / v.scene_ids("test")[0])
    np.testing.assert_array_equal(s0.truth.safe, s4.truth.safe)  # the whole truth is kept
    np.testing.assert_array_equal(s0.truth.shadow, s4.truth.shadow)
    assert s4.shape == s0.shape and s4.gsd_m == s0.gsd_m
    hf = lambda im: float(np.abs(np.diff(im, axis=1)).mean())  # noqa: E731 - high-frequency content
    assert hf(s4.image) < 0.6 * hf(s0.image)  # coarser pixels: less fine detail
