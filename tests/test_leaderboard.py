"""Leaderboard rendering from result folders."""

from __future__ import annotations

import csv
import io
import json

import pytest

from hdabench.cli import main
from hdabench.leaderboard.publish import collect, render
from hdabench.util.errors import InputError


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
    main_table = first.split("\n\n")[1]  # the group's table; its paired comparisons follow it
    rows = [line for line in main_table.splitlines() if line.startswith("| ") and "rank" not in line]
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

    from hdabench.cli.common import parse_params as _parse_params
    from hdabench.harness.record import RunRecord
    from hdabench.leaderboard.html import _command
    from hdabench.leaderboard.tables import Row

    params = {"branches": "2d+3d", "seed": 4, "label": "3", "note": "two words"}

    def row(suite: dict[str, str]) -> Row:
        run = {"method": {"spec": "no.such:method", "params": params}, "track": "sequence", "suite": suite}
        return Row(
            {"method": "posada", "split": "val"}, RunRecord.from_dict(run), "results/s/posada/val-b-sequence"
        )

    r = row({"folder": "/home/me/.cache/hdabench/suites/synth-moon-v1", "name": "synth-moon-v1"})
    cmd = _command(r)
    assert "--suite synth-moon-v1 --split val --run val-b --track sequence" in cmd and "/home/me" not in cmd
    words = shlex.split(cmd)
    got = _parse_params([words[i + 1] for i, w in enumerate(words) if w == "--param"])
    assert got == params
    r = row({"folder": "/data/my ingest", "name": "ingest-x"})
    assert "--suite '/data/my ingest'" in _command(r)  # an ingested folder keeps its path, quoted


def _built_run(path, method, p, sha, track="2d", version="0.1.1"):  # type: ignore[no-untyped-def]
    """A run on synth-moon-v1 (a suite built from its definition)."""
    _run(path, method, p, sha=sha, track=track)
    run = json.loads((path / "run.json").read_text())
    run["suite"] = {"name": "synth-moon-v1", "sha256": sha, "generator": "hdabench.synth",
                    "generator_version": version, "built_from": "synth-moon-v1"}  # fmt: skip
    (path / "run.json").write_text(json.dumps(run))
    s = json.loads((path / "summary.json").read_text())
    s["suite"] = "synth-moon-v1"
    (path / "summary.json").write_text(json.dumps(s))


def test_a_built_suite_groups_by_its_definition_and_flags_other_bits(tmp_path):
    """Issue 21: the same definition built on another CPU ranks with its group and is flagged
    (not split off); another generator version is another group; 2d comes before lidar."""
    _built_run(tmp_path / "r" / "lidar" / "a", "alhat", 0.9, "a" * 64, track="lidar")
    _built_run(tmp_path / "r" / "x" / "default", "x", 0.6, "a" * 64)
    _built_run(tmp_path / "r" / "y" / "default", "y", 0.7, "a" * 64)
    _built_run(tmp_path / "r" / "z" / "default", "z", 0.8, "c" * 64)  # a build with other bits
    _built_run(tmp_path / "r" / "old" / "default", "old", 0.5, "d" * 64, version="0.1.0")
    md = render(collect([tmp_path / "r"]), "md")
    titles = [line for line in md.splitlines() if line.startswith("### ")]
    assert len(titles) == 3, titles
    assert "2d track" in titles[0] and "generator 0.1.0" in titles[0]
    assert "2d track" in titles[1] and "generator 0.1.1" in titles[1] and "aaaaaaaaaaaa" in titles[1]
    assert "lidar track" in titles[2]
    group = md[md.index(titles[1]) : md.index(titles[2])]
    assert "| 1 | z | default ⚠ |" in group and "| 2 | y | default |" in group
    assert "_⚠ z / default: scored on suite sha256 cccccccccccc, not the group's aaaaaaaaaaaa" in group
    table = list(csv.DictReader(io.StringIO(render(collect([tmp_path / "r"]), "csv"))))
    flags = {r["method"]: r["suite_bits_match_group"] for r in table}
    assert flags == {"x": "True", "y": "True", "z": "False", "old": "True", "alhat": "True"}
    html = render(collect([tmp_path / "r"]), "html")
    assert html.index("group-0") < html.index("2d track") < html.index("lidar track")
    assert "<nav class='toc'>" in html and "scored on suite sha256 cccccccccccc" in html


def test_layer_differences_name_the_layers_and_how_far(eval_suite, tmp_path):
    import shutil

    import numpy as np
    import rasterio

    from hdabench.datasets.verify import layer_differences

    other = tmp_path / "other"
    shutil.copytree(eval_suite, other)
    assert layer_differences(eval_suite, other) == {}
    sj = sorted(other.glob("scenes/*/scene.json"))[0]
    tif = sj.parent / "image.tif"
    with rasterio.open(tif, "r+") as f:
        a = f.read(1)
        a[0, :4] += np.float32(0.25)
        f.write(a, 1)
    meta = json.loads(sj.read_text())
    meta["sha256"]["image.tif"] = "0" * 64
    sj.write_text(json.dumps(meta))
    diff = layer_differences(eval_suite, other)
    assert list(diff) == ["image.tif"]
    n = len(list(other.glob("scenes/*")))
    assert diff["image.tif"].startswith(f"1 of {n} scenes, max |diff| 0.25, ")


def test_the_model_card_says_what_a_fitted_run_was_trained_on() -> None:
    from types import SimpleNamespace

    from hdabench.leaderboard.transfer import model_card

    run = SimpleNamespace(
        model={"n_tiles": 384, "fit_s": 12.5, "report": {"n_samples": 1000, "n_scenes": 24,
                                                         "augmentation": {"gamma": [0.7, 1.4]}}},
        fitted_on={"name": "synth-moon-v2", "split": "train", "sha256": "1ef701817554abcd"},
    )  # fmt: skip
    card = model_card(run)
    assert card.startswith("fitted on synth-moon-v2 [train] (suite sha256 1ef701817554)")
    assert "384 tiles" in card and "1000 samples from 24 scenes" in card and '"gamma"' in card
    assert model_card(SimpleNamespace(model=None, fitted_on=None)) == ""
    assert "no augmentation" in model_card(SimpleNamespace(model={"report": {}}, fitted_on={"name": "a"}))


def test_a_signed_offset_is_shown_with_no_direction() -> None:
    """(issue 35) ``dem_offset_m`` is a signed offset: lower is not better."""
    from hdabench.leaderboard.tables import _label
    from hdabench.metrics import recon_v1

    defs = {d.name: d for d in recon_v1.METRICS}
    assert _label(defs["dem_offset_m"]) == "dem_offset_m (±)"
    assert _label(defs["dem_rmse_m"]) == "dem_rmse_m ↓" and _label(defs["dem_coverage"]) == "dem_coverage ↑"
