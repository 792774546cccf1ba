"""Leaderboard rendering from result folders."""

from __future__ import annotations

import json

import pytest
from hdabench.leaderboard.render import collect, render

from hdabench.cli import main
from hdabench.errors import InputError


def _summary(path, method, p, fsr, suite="s1"):
    path.mkdir(parents=True)
    (path / "summary.json").write_text(
        json.dumps(
            {
                "method": method,
                "method_version": "1",
                "suite": suite,
                "split": "test",
                "metrics_version": "hda-v1",
                "n_scenes": 8,
                "n_failed": 0,
                "p_safe_top1": p,
                "false_safe_rate": fsr,
                "safe_recall": 0.5,
                "auc": 0.5,
                "f1_unsafe": 0.5,
                "top1_safe_rate": 0.5,
                "precision_at_5": 0.5,
                "margin_top1_m": 1.0,
                "time_per_scene_s": 0.1,
            }
        )
    )


def test_ranking_groups_and_formats(tmp_path, capsys):
    _summary(tmp_path / "a", "alpha", 0.7, 0.2)
    _summary(tmp_path / "b", "beta", 0.9, 0.3)
    _summary(tmp_path / "c", "gamma", 0.9, 0.1)
    _summary(tmp_path / "d", "delta", 0.99, 0.0, suite="other")
    md = render(collect([tmp_path]), "md")
    s1 = md[md.index("### s1") :]
    s1 = s1[: s1.index("### other")] if "### other" in s1 else s1
    assert s1.index("gamma") < s1.index("beta") < s1.index("alpha")  # p then fsr
    assert "### other [test]" in md and "### s1 [test]" in md
    csv = render(collect([tmp_path]), "csv")
    assert csv.splitlines()[0].startswith("suite,suite_sha256,split,track,metrics_version")
    assert "<table class='sortable'>" in render(collect([tmp_path]), "html")
    assert main(["leaderboard", str(tmp_path), "--format", "csv"]) == 0
    assert "gamma" in capsys.readouterr().out
    with pytest.raises(InputError, match=r"no summary\.json"):
        collect([_empty(tmp_path)])
    with pytest.raises(InputError, match="no such results"):
        collect([tmp_path / "missing"])


def _empty(tmp_path):
    d = tmp_path / "empty"
    d.mkdir()
    return d


def _run(path, method="alpha", p=0.5, sha="a" * 64, partial=False, params=None, track="2d", seed=2026):
    """A summary.json and run.json pair as hdabench eval writes them."""
    _summary(path, method, p, 0.1)
    s = json.loads((path / "summary.json").read_text())
    s.update({"suite_sha256": sha, "metrics_signature": "sig", "partial": partial, "iou_unsafe": 0.25,
              "time_per_mpx_s": 0.5})  # fmt: skip
    (path / "summary.json").write_text(json.dumps(s))
    run = {
        "method": {"name": method, "spec": "random", "version": "1", "params": params or {"seed": 0}},
        "suite": {"name": "s1", "sha256": sha}, "metrics": {"signature": "sig"}, "track": track,
        "truth_definition": "pads-v2", "seeds": {"suite": seed}, "partial": partial, "complete": True,
    }  # fmt: skip
    (path / "run.json").write_text(json.dumps(run))


def test_only_comparable_complete_runs_are_ranked_together(tmp_path):
    import csv
    import io

    _run(tmp_path / "r" / "x" / "default", "x", 0.6)
    _run(tmp_path / "r" / "y" / "default", "y", 0.7, sha="b" * 64)  # same name, other content
    _run(tmp_path / "r" / "z" / "lim", "z", 0.99, partial=True)  # a --limit run ranks nowhere
    _run(tmp_path / "r" / "w" / "lidar", "w", 0.8, track="lidar")
    _run(tmp_path / "r" / "random" / "s7", "random", 0.5, params={"seed": 7})
    md = render(collect([tmp_path / "r"]), "md")
    titles = [line for line in md.splitlines() if line.startswith("### ")]
    assert len(titles) == 3  # sha a / 2d, sha b / 2d, sha a / lidar
    first = md[md.index(titles[0]) : md.index(titles[1])]
    rows = [line for line in first.splitlines() if line.startswith("| ") and "rank" not in line]
    assert rows[-1].startswith("| partial | z |") and "not ranked" in first
    assert rows[0].startswith("| 1 | x |") and "| 2 | random | s7 | 1 | seed=7 |" in first
    assert "iou_unsafe ↑" in first and "time_per_mpx_s ↓" in first
    table = list(csv.DictReader(io.StringIO(render(collect([tmp_path / "r"]), "csv"))))
    z = next(r for r in table if r["method"] == "z")
    assert z["rank"] == "" and z["partial"] == "True" and z["method"] == "z"
    x = next(r for r in table if r["method"] == "x")
    assert float(x["p_safe_top1"]) == 0.6 and x["suite_sha256"] == "a" * 64 and x["rank"] == "1"


def test_the_reproduce_command_runs_where_the_reader_is() -> None:
    """A suite in a data dir is named (not the writer's absolute path); a parameter value
    is written so that ``--param`` reads it back as the same value through a shell."""
    import shlex

    from hdabench.leaderboard.html import _command

    from hdabench.cli import _parse_params

    params = {"branches": "2d+3d", "seed": 4, "label": "3", "note": "two words"}
    r = {
        "method": "posada", "split": "val", "_path": "results/s/posada/val-b-sequence",
        "_run": {"method": {"spec": "no.such:method", "params": params}, "track": "sequence",
                 "suite": {"folder": "/home/me/.cache/hdabench/suites/synth-moon-v1",
                           "name": "synth-moon-v1"}},
    }  # fmt: skip
    cmd = _command(r)
    assert "--suite synth-moon-v1 --split val --run val-b --track sequence" in cmd and "/home/me" not in cmd
    words = shlex.split(cmd)
    got = _parse_params([words[i + 1] for i, w in enumerate(words) if w == "--param"])
    assert got == params
    r["_run"]["suite"] = {"folder": "/data/my ingest", "name": "ingest-x"}
    assert "--suite '/data/my ingest'" in _command(r)  # an ingested folder keeps its path, quoted
