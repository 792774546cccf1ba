"""Paired comparisons of adjacent ranks and shared ranks (issue 36,
:mod:`hdabench.leaderboard.paired`): exact small cases, the test's level under the null, and
the leaderboard's Markdown and CSV built from real runs."""

from __future__ import annotations

import csv
import io
import itertools
from pathlib import Path

import numpy as np
import pytest

from hdabench.harness.evaluate import evaluate
from hdabench.leaderboard import paired
from hdabench.leaderboard.publish import render
from hdabench.leaderboard.tables import collect


def _scenes(values: list[float]) -> dict[str, float]:
    return {f"s{i}": v for i, v in enumerate(values)}


def test_identical_runs_do_not_differ() -> None:
    a = _scenes([0.2, 0.5, 0.9, 0.4])
    p = paired.compare(a, dict(a))
    assert p is not None and p.diff == 0 and p.lo == 0 and p.hi == 0 and p.p == 1.0 and p.n == 4


def test_a_run_better_on_every_scene_is_separated_exactly() -> None:
    a = _scenes([0.5 + 0.01 * i for i in range(8)])
    b = {k: v - 0.1 for k, v in a.items()}
    p = paired.compare(a, b)
    assert p is not None and p.diff == pytest.approx(0.1) and p.lo == pytest.approx(0.1)
    assert p.p == pytest.approx(2 / 256)  # of the 2^8 sign flips only +all and -all are as extreme


def test_only_common_scenes_are_compared() -> None:
    p = paired.compare(_scenes([1.0, 1.0, 0.0]), {"s0": 0.0, "s1": 0.0, "other": 5.0})
    assert p is not None and p.n == 2
    assert paired.compare({"x": 1.0}, {"y": 1.0}) is None


def test_shared_ranks_follow_the_chain_of_ties() -> None:
    def pr(p: float) -> paired.Paired:
        return paired.Paired(0.0, 0.0, 0.0, p, 8)

    assert paired.shared_ranks([pr(0.5), pr(0.01), pr(0.3)]) == [1, 1, 3, 3]
    assert paired.shared_ranks([pr(0.01), None]) == [1, 2, 3]  # no comparison: separated
    assert paired.shared_ranks([]) == [1]


def test_the_permutation_test_holds_its_level_under_the_null() -> None:
    """A/A: differences drawn symmetric about 0; rejected about 5 % of the time at 0.05."""
    rng = np.random.default_rng(3)
    rejected = 0
    for _ in range(300):
        base = rng.uniform(0, 1, 24)
        noise = rng.normal(0, 0.1, 24)
        a, b = _scenes(list(base + noise)), _scenes(list(base - noise))
        p = paired.compare(a, b, seed=int(rng.integers(1e6)))
        rejected += p is not None and p.p < 0.05
    assert 5 <= rejected <= 27, rejected  # 300 x 0.05 = 15, binomial 99.9 % range


def test_the_leaderboard_compares_adjacent_ranks(eval_suite: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    for m in ("oracle", "random", "shadow"):
        evaluate(m, str(eval_suite), "all", out=out, log=lambda s: None)
    md = render(collect([out]), "md")
    assert "Paired comparisons of adjacent ranks on `p_safe_top1`" in md
    assert "| oracle (default) − " in md
    rows = list(csv.DictReader(io.StringIO(render(collect([out]), "csv"))))
    by = {r["method"]: r for r in rows}
    ranks = [int(by[m]["rank"]) for m in ("oracle", "random", "shadow")]
    ordered = sorted(rows, key=lambda r: -float(r["p_safe_top1"]))
    for up, down in itertools.pairwise(ordered):  # a rank is shared exactly where p >= 0.05
        p = float(up["vs_next_p"])
        assert (int(down["rank"]) == int(up["rank"])) == (p >= 0.05)
        lo, d, hi = float(up["vs_next_lo"]), float(up["vs_next_difference"]), float(up["vs_next_hi"])
        assert lo <= d <= hi
    assert min(ranks) == 1 and all(r["primary_metric"] == "p_safe_top1" for r in rows)
    # each run as a fraction of the oracle's figure on the same scenes
    assert float(by["oracle"]["primary_of_oracle"]) == 1.0
    want = float(by["random"]["p_safe_top1"]) / float(by["oracle"]["p_safe_top1"])
    assert float(by["random"]["primary_of_oracle"]) == pytest.approx(want)
    assert "As a fraction of the oracle's p_safe_top1 on the same scenes: oracle (default) 1.000" in md
