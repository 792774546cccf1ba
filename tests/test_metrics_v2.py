"""Metrics ``hda-v2`` (issue 36) against hand-computed cases: a map that calls nothing safe, a
constant map, a perfectly calibrated map, a map that is right only on rocks, the oracle, and
a failed scene; and through ``hdabench eval --metrics hda-v2`` on the tests' small suite."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hdabench.cli import main
from hdabench.harness.evaluate import evaluate
from hdabench.methods.contract import Detection
from hdabench.metrics import hda_v2
from hdabench.model.landers import get_lander
from hdabench.model.scene import FeatureTable, TruthLayers
from hdabench.truth.hazards import hazard_classes
from hdabench.util.errors import InputError

N = 40  # a 40 x 40 scene of 0.5 m pixels


def _empty() -> FeatureTable:
    z = np.zeros(0)
    return FeatureTable(z, z, z, z)


def _truth(safe: np.ndarray, slope: np.ndarray | None = None, rough: np.ndarray | None = None) -> TruthLayers:
    f = np.zeros(safe.shape, np.float32)
    return TruthLayers(
        dem_m=f, slope_deg=f if slope is None else slope.astype(np.float32),
        roughness_m=f if rough is None else rough.astype(np.float32), shadow=np.zeros(safe.shape, bool),
        valid=np.ones(safe.shape, bool), safe=safe, lander="nova-c", definition="pads",
    )  # fmt: skip


@pytest.fixture
def half() -> TruthLayers:
    """Left half safe, right half unsafe (too steep): 800 safe, 800 unsafe centres."""
    safe = np.zeros((N, N), bool)
    safe[:, : N // 2] = True
    return _truth(safe, slope=np.where(safe, 0.0, 20.0))


def _score(det_map: np.ndarray, truth: TruthLayers, **kw) -> dict[str, float]:
    lander = dataclasses.replace(get_lander("nova-c"), divert_m=2.0, dispersion_sigma_m=0.0)
    cfg = hda_v2.HdaV2Config(**kw)
    det = Detection(safety=det_map.astype(np.float32))
    return hda_v2.score_scene(det, truth, _empty(), _empty(), lander, 0.5, "s-0", cfg)


def test_a_map_that_calls_nothing_safe(half: TruthLayers) -> None:
    m = _score(np.zeros((N, N)), half)
    assert m["v2_n_called_safe"] == 0 and m["v2_n_false_safe"] == 0
    agg = hda_v2.aggregate([m])
    assert agg["pooled_false_safe_rate"] == 0.0  # nothing called safe: no false safe
    assert np.isnan(agg["fs_share_slope"])  # no false safe to share out
    # all centres tie: every threshold-free figure is the scene's share of unsafe centres
    assert m["fsr_at_recall_25"] == pytest.approx(0.5) and m["fsr_at_recall_50"] == pytest.approx(0.5)
    assert m["aurc"] == pytest.approx(0.5)
    assert m["brier"] == pytest.approx(0.5)  # (0 - 1)^2 on the safe half, 0 on the other
    assert m["ece"] == pytest.approx(0.5)  # one bin: |mean s - mean y| = |0 - 0.5|


def test_a_constant_map(half: TruthLayers) -> None:
    m = _score(np.full((N, N), 0.7), half)
    assert m["v2_n_called_safe"] == N * N and m["v2_n_false_safe"] == N * N / 2
    assert hda_v2.aggregate([m])["pooled_false_safe_rate"] == pytest.approx(0.5)
    assert m["fsr_at_recall_25"] == pytest.approx(0.5) and m["aurc"] == pytest.approx(0.5)
    assert m["brier"] == pytest.approx(0.5 * 0.3**2 + 0.5 * 0.7**2)
    assert m["ece"] == pytest.approx(0.2)
    assert m["v2_fs_n_slope"] == N * N / 2  # every false safe is a slope
    assert hda_v2.aggregate([m])["fs_share_slope"] == 1.0


def test_a_perfectly_calibrated_map() -> None:
    """Where the map says 0.25 a quarter of the centres is safe, where it says 0.75 three
    quarters: ECE 0, and the Brier score is the irreducible 0.25 * 0.75 = 0.1875."""
    safe = np.zeros((N, N), bool)
    s = np.zeros((N, N))
    s[: N // 2] = 0.25
    s[N // 2 :] = 0.75
    safe[: N // 2][:, : N // 4] = True  # 10 of 40 columns: a quarter of the top half
    safe[N // 2 :][:, : 3 * N // 4] = True  # three quarters of the bottom half
    m = _score(s, _truth(safe, slope=np.where(safe, 0.0, 20.0)))
    assert m["ece"] == pytest.approx(0.0, abs=1e-12)
    assert m["brier"] == pytest.approx(0.1875)
    # the 0.75 half first: recall 25 % and 50 % are reached inside it, a quarter unsafe there
    assert m["fsr_at_recall_25"] == pytest.approx(0.25) and m["fsr_at_recall_50"] == pytest.approx(0.25)


def test_the_oracle_map_ranks_perfectly(half: TruthLayers) -> None:
    m = _score(half.safe.astype(float), half)
    assert m["fsr_at_recall_25"] == 0 and m["fsr_at_recall_50"] == 0 and m["brier"] == 0 and m["ece"] == 0
    n, n_safe = N * N, N * N // 2
    # risk 0 while the safe half is taken, then (k - n_safe) / k: the least AURC any map can have
    k = np.arange(1, n + 1)
    assert m["aurc"] == pytest.approx(np.mean(np.maximum(k - n_safe, 0) / k))
    assert m["p_safe_query"] == pytest.approx(1 - m["no_safe_in_reach"])


def test_a_map_right_only_on_rocks() -> None:
    """Unsafe centres are rocks (near a rock, too rough) or slopes; the map calls everything
    safe but the rocks: every false safe is a slope."""
    truth_safe = np.ones((N, N), bool)
    rough = np.zeros((N, N))
    slope = np.zeros((N, N))
    rock_zone = np.zeros((N, N), bool)
    rock_zone[5:15, 5:15] = True
    rough[rock_zone] = 1.0
    slope[30:36, 20:30] = 20.0
    truth_safe[rock_zone | (slope > 10)] = False
    truth = _truth(truth_safe, slope=slope, rough=rough)
    rocks = FeatureTable(np.array([10.0]), np.array([10.0]), np.array([4.0]), np.array([0.5]))  # reach 8 px
    lander = dataclasses.replace(get_lander("nova-c"), divert_m=2.0, dispersion_sigma_m=0.0)
    classes = hazard_classes(truth, rocks, _empty(), lander, 0.5)
    assert set(np.unique(classes[rock_zone])) == {1} and set(np.unique(classes[slope > 10])) == {3}
    det = Detection(safety=np.where(rock_zone, 0.0, 1.0).astype(np.float32))
    m = hda_v2.score_scene(det, truth, rocks, _empty(), lander, 0.5, "s-0")
    agg = hda_v2.aggregate([m])
    assert agg["fs_share_rock"] == 0.0 and agg["fs_share_slope"] == 1.0 and agg["fs_share_shadow"] == 0.0
    assert agg["pooled_false_safe_rate"] == pytest.approx(60 / (N * N - 100))


def test_pooling_is_not_the_mean_of_ratios(half: TruthLayers) -> None:
    """One scene with 1 safe call, a false one; another with 799 right safe calls: the mean
    of ratios is 0.5, the pooled rate 1 / 800."""
    a = np.zeros((N, N))
    a[0, -1] = 1.0  # one call, on the unsafe half
    b = np.zeros((N, N))
    b[:, : N // 2] = 1.0
    b[0, 0] = 0.0  # 799 right calls
    agg = hda_v2.aggregate([_score(a, half), _score(b, half)])
    assert agg["pooled_false_safe_rate"] == pytest.approx(1 / 800)


def test_site_queries_choose_the_safest_centre_in_reach_and_break_ties_by_distance() -> None:
    s = np.zeros((9, 9), np.float32)
    s[4, 7] = 0.9
    s[4, 1] = 0.9  # equally safe, equally far: the first in row-major order, (4, 1)
    assert hda_v2.choose_in_reach(s, 4, 4, 3.0) == (4, 1)
    s[4, 6] = 0.9  # nearer
    assert hda_v2.choose_in_reach(s, 4, 4, 3.0) == (4, 6)
    s[0, 0] = 1.0  # safer but out of reach (5.7 px)
    assert hda_v2.choose_in_reach(s, 4, 4, 3.0) == (4, 6)
    t = hda_v2.query_targets((100, 120), 10.0, 16, 0, "scene-a")
    assert np.array_equal(t, hda_v2.query_targets((100, 120), 10.0, 16, 0, "scene-a"))  # seeded: same for all
    assert not np.array_equal(t, hda_v2.query_targets((100, 120), 10.0, 16, 0, "scene-b"))
    assert t[:, 0].min() >= 10 and t[:, 0].max() < 90 and t[:, 1].min() >= 10 and t[:, 1].max() < 110


def test_a_failed_scene_calls_everything_safe(half: TruthLayers) -> None:
    lander = dataclasses.replace(get_lander("nova-c"), divert_m=2.0)
    w = hda_v2.worst_on_scene(half, _empty(), _empty(), lander, 0.5, "s-0")
    assert w["v2_n_called_safe"] == N * N and w["v2_n_false_safe"] == N * N / 2
    assert w["p_safe_query"] == 0.0 and w["aurc"] == 1.0 and 0.0 <= w["no_safe_in_reach"] <= 1.0
    ok = _score(half.safe.astype(float), half)
    assert hda_v2.aggregate([ok, w])["pooled_false_safe_rate"] == pytest.approx(800 / (800 + 1600))


def test_a_lander_file_without_divert_m_keeps_working(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text(
        "[mine]\nfootprint_diameter_m = 3.0\npad_diameter_m = 0.3\nn_pads = 4\nmax_slope_deg = 10.0\n"
        "max_roughness_m = 0.3\ndispersion_sigma_m = 2.0\n"
    )
    mine = get_lander(str(f))
    assert mine.divert_m is None and "divert_m" not in mine.to_dict()
    assert hda_v2.query_reach_px(mine, 0.1, hda_v2.HdaV2Config()) == pytest.approx(100.0)  # the default 10 m
    f.write_text(f.read_text() + "divert_m = -4\n")
    with pytest.raises(InputError, match="divert_m must be a positive number"):
        get_lander(str(f))


def test_eval_with_hda_v2_beside_hda_v1(eval_suite: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    assert main(["eval", "oracle", "--suite", str(eval_suite), "--split", "test", "--out", str(out),
                 "--metrics", "hda-v2", "--quiet"]) == 0  # fmt: skip
    folder = out / "synth-moon-v1" / "oracle" / "default-hda-v2"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["metric_groups"] == ["hda-v1", "hda-v2"]
    assert summary["pooled_false_safe_rate"] == 0.0 and summary["brier"] == 0.0 and summary["ece"] == 0.0
    assert summary["false_safe_rate"] == 0.0  # hda-v1 unchanged beside it
    assert 0.0 < summary["p_safe_query"] <= 1.0
    assert summary["higher_is_better"]["fs_share_rock"] is None
    table = pd.read_csv(folder / "scenes.csv")
    assert {"v2_n_called_safe", "v2_fs_n_shadow", "aurc"} <= set(table.columns)
    plain = evaluate("oracle", str(eval_suite), "test", out=out, log=lambda m: None)
    assert plain.folder.name == "default" and "p_safe_query" not in plain.summary  # opt-in: yesterday's runs
    assert main(["leaderboard", str(out), "--format", "md"]) == 0
    page = tmp_path / "lb.html"
    assert main(["leaderboard", str(out), "--format", "html", "--out", str(page)]) == 0
    text = page.read_text(encoding="utf-8")
    assert "Reliability (hda-v2)" in text and "alt='reliability diagram" in text
    from hdabench.leaderboard.reliability import pooled_bins

    bins = pooled_bins(str(folder))
    assert bins is not None
    n, s, y = bins  # the oracle's map is 0 or 1: all its centres in the two end bins, each exact
    assert n[1:-1].sum() == 0 and s[0] == 0 and y[0] == 0 and s[-1] == 1 and y[-1] == 1
    assert pooled_bins(str(plain.folder)) is None
    with pytest.raises(InputError, match=r"unknown metric group 'hda-v3'.*did you mean"):
        evaluate("oracle", str(eval_suite), "test", out=out, metrics=("hda-v3",), log=lambda m: None)


def test_no_map_beats_the_oracle_on_the_site_queries() -> None:
    """With a dispersion, the oracle (its map the truth) lands where the truth's P(safe
    landing) is highest in reach: no map does better on any query."""
    rng = np.random.default_rng(8)
    safe = np.ones((N, N), bool)
    for _ in range(12):  # scattered hazards
        r, c = rng.integers(0, N, 2)
        safe[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = False
    truth = _truth(safe, slope=np.where(safe, 0.0, 20.0))
    lander = dataclasses.replace(get_lander("nova-c"), divert_m=4.0, dispersion_sigma_m=1.0)
    cfg = hda_v2.HdaV2Config(n_targets=32)

    def q(m: np.ndarray) -> float:
        det = Detection(safety=m.astype(np.float32))
        return hda_v2.score_scene(det, truth, _empty(), _empty(), lander, 0.5, "s-1", cfg)["p_safe_query"]

    best = q(safe.astype(float))
    others = [q(rng.random((N, N))) for _ in range(10)] + [q(np.ones((N, N))), q(1.0 - safe)]
    assert best >= max(others) and best > min(others)
