"""The evaluation harness: results layout, failures, resume, workers, registry, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from hdabench.cli import main
from hdabench.harness.evaluate import evaluate
from hdabench.methods.registry import load_method, registered
from hdabench.util.errors import InputError

METHODS = Path(__file__).parent / "methods" / "misbehaving.py"
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my_method.py"


def test_baselines_are_registered_entry_points():
    assert {"oracle", "random", "shadow"} <= set(registered())
    assert load_method("random", {"seed": 3}).params == {"seed": 3}
    with pytest.raises(InputError, match="did you mean 'shadow'"):
        load_method("shadw")
    with pytest.raises(InputError, match="no attribute"):
        load_method("hdabench.baselines.shadow:Nope")
    assert load_method(f"{METHODS}:Counting").version == "7"
    assert load_method("hdabench.baselines.shadow:ShadowBaseline").name == "ShadowBaseline"


def test_oracle_is_perfect_and_results_layout(eval_suite, tmp_path):
    res = evaluate("oracle", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)
    s = res.summary
    assert s["false_safe_rate"] == 0 and s["safe_recall"] == 1 and s["auc"] == 1 and s["top1_safe_rate"] == 1
    assert res.folder == tmp_path / "synth-moon-v1" / "oracle" / "default"
    run = json.loads((res.folder / "run.json").read_text())
    for key in (
        "method",
        "suite",
        "metrics",
        "truth_definition",
        "seeds",
        "packages",
        "git",
        "date",
        "partial",
    ):
        assert key in run
    assert run["suite"]["sha256"] == json.loads((eval_suite / "suite.json").read_text())["sha256"]
    assert run["metrics"]["version"] == "hda-v1" and run["partial"] is False
    # every package a row depends on (issue 35: pycolmap, open3d, scikit-learn were missing), and the CPU
    for pkg in ("numpy", "pycolmap", "open3d", "scikit-learn", "opencv-python-headless", "pyproj"):
        assert pkg in run["packages"], pkg
    assert run["machine"]["cpu"] and "numpy_simd" in run["machine"]
    table = pd.read_csv(res.folder / "scenes.csv")
    assert len(table) == 8 and (table["status"] == "ok").all()
    assert json.loads((res.folder / "summary.json").read_text())["n_scenes"] == 8


def test_random_and_shadow_sit_between(eval_suite, tmp_path):
    r = evaluate("random", str(eval_suite), split="all", out=tmp_path, log=lambda m: None).summary
    assert 0.45 < r["auc"] < 0.55 and 0.4 < r["safe_recall"] < 0.6 and r["false_safe_rate"] > 0.1
    s = evaluate("shadow", str(eval_suite), split="all", out=tmp_path, log=lambda m: None).summary
    assert s["n_failed"] == 0 and 0 < s["safe_recall"] < 1


def test_failures_are_isolated_and_scored_worst(eval_suite, tmp_path):
    logs: list[str] = []
    res = evaluate(
        f"{METHODS}:by_scene", str(eval_suite), split="all", workers=2, out=tmp_path, log=logs.append
    )
    t = res.table.set_index("scene")
    reasons = {sid.split("-")[3]: t.loc[sid, "reason"] for sid in t.index}
    assert "RuntimeError: boom" in reasons["000"]
    assert "shape (3, 3)" in reasons["001"]
    assert "NaN" in reasons["002"]
    assert "crashed" in reasons["003"]
    assert "at most 5" in reasons["004"]
    assert "outside" in reasons["005"]
    assert "str" in reasons["006"]
    assert t.loc[t.index[7], "status"] == "ok" and t.loc[t.index[7], "false_safe_rate"] < 1
    failed = t[t["status"] == "failed"]
    assert len(failed) == 7 and (failed["false_safe_rate"] == 1).all() and (failed["p_safe_top1"] == 0).all()
    assert res.summary["n_failed"] == 7


def test_resume_never_recomputes_and_limit_is_partial(eval_suite, tmp_path, monkeypatch):
    log = tmp_path / "seen.txt"
    monkeypatch.setenv("HDABENCH_TEST_LOG", str(log))
    first = evaluate(
        f"{METHODS}:Counting", str(eval_suite), split="all", out=tmp_path, limit=3, log=lambda m: None
    )
    assert first.summary["partial"] is True and json.loads((first.folder / "run.json").read_text())["partial"]
    full = evaluate(f"{METHODS}:Counting", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)
    seen = log.read_text().split()
    assert len(seen) == 8 and len(set(seen)) == 8  # the first 3 were not run again
    assert full.summary["partial"] is False and len(full.table) == 8
    evaluate(f"{METHODS}:Counting", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)
    assert len(log.read_text().split()) == 8


def test_results_never_mix_suites(eval_suite, tmp_path):
    evaluate("random", str(eval_suite), split="all", out=tmp_path, limit=1, log=lambda m: None)
    run = tmp_path / "synth-moon-v1" / "random" / "default" / "run.json"
    meta = json.loads(run.read_text())
    meta["suite"]["sha256"] = "0" * 64
    run.write_text(json.dumps(meta))
    with pytest.raises(InputError, match="suite sha256"):
        evaluate("random", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)


def test_workers_give_the_same_metrics(eval_suite, tmp_path):
    a = evaluate("shadow", str(eval_suite), split="all", out=tmp_path / "a", workers=1, log=lambda m: None)
    b = evaluate("shadow", str(eval_suite), split="all", out=tmp_path / "b", workers=2, log=lambda m: None)
    cols = ["false_safe_rate", "safe_recall", "auc", "p_safe_top1", "precision_at_5"]
    pd.testing.assert_frame_equal(a.table[cols], b.table[cols])


def test_method_never_sees_truth(eval_suite, tmp_path):
    res = evaluate(f"{METHODS}:Peeking", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)
    assert res.summary["n_failed"] == 0


def test_readme_example_method_via_cli(eval_suite, tmp_path, capsys):
    assert main(["eval", str(EXAMPLE), "--suite", str(eval_suite), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "false_safe_rate" in out and "p_safe_top1" in out
    assert (tmp_path / "synth-moon-v1" / "my_method" / "default" / "summary.json").exists()


def test_eval_bad_input(eval_suite, tmp_path, capsys):
    assert main(["eval", "oracel", "--suite", str(eval_suite), "--out", str(tmp_path)]) == 2
    assert "did you mean" in capsys.readouterr().err
    assert main(["eval", "random", "--suite", str(tmp_path / "missing"), "--out", str(tmp_path)]) == 2
    assert "hdabench build" in capsys.readouterr().err
    radar = ["--track", "radar", "--out", str(tmp_path)]
    assert main(["eval", "random", "--suite", str(eval_suite), *radar]) == 2
    assert "not available" in capsys.readouterr().err
    bad_lidar = ["--track", "lidar", "--lidar", "alhat-flash-lidr", "--out", str(tmp_path)]
    assert main(["eval", "random", "--suite", str(eval_suite), *bad_lidar]) == 2
    assert "did you mean" in capsys.readouterr().err
    assert (
        main(
            [
                "eval",
                "shadow",
                "--suite",
                str(eval_suite),
                "--param",
                "dark_fraction=2",
                "--out",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "dark_fraction" in capsys.readouterr().err


def test_function_with_params_attribute_runs(eval_suite, tmp_path):
    res = evaluate(f"{METHODS}:with_params", str(eval_suite), split="all", out=tmp_path, log=lambda m: None)
    assert res.summary["n_failed"] == 0
    assert json.loads((res.folder / "run.json").read_text())["method"]["params"] == {"window_m": 2.0}


def test_only_the_registered_oracle_sees_truth(eval_suite, tmp_path):
    with pytest.raises(InputError, match="only the registered 'oracle'"):
        evaluate(f"{METHODS}:Cheater", str(eval_suite), out=tmp_path, log=lambda m: None)
    with pytest.raises(InputError, match="needs_truth"):
        load_method("hdabench.baselines.oracle:Oracle")
    assert load_method("oracle").needs_truth


BROKEN = "def method(scene):\n    raise ValueError('not yet')\n"
FIXED = (
    "import numpy as np\nfrom hdabench.methods.contract import Detection\n\n"
    "def method(scene):\n    return Detection(np.ones(scene.shape, np.float32), ((5.0, 5.0, 1.0),))\n"
)


def test_all_failed_exits_nonzero_and_changed_source_is_a_new_run(eval_suite, tmp_path, capsys):
    m = tmp_path / "mine.py"
    m.write_text(BROKEN)
    args = ["eval", str(m), "--suite", str(eval_suite), "--out", str(tmp_path / "r"), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "every scene failed" in err and "ValueError: not yet" in err
    m.write_text(FIXED)  # the stored failures are not reused for another method source
    assert main(args) == 2
    assert "method source" in capsys.readouterr().err
    assert main([*args, "--run", "fixed"]) == 0


def test_retry_failed_reruns_only_the_failures(eval_suite, tmp_path, monkeypatch):
    flag = tmp_path / "fail.flag"
    flag.write_text("1")
    m = tmp_path / "flaky.py"
    m.write_text(
        "import pathlib\nimport numpy as np\nfrom hdabench.methods.contract import Detection\n\n"
        f"FLAG = pathlib.Path({str(flag)!r})\n\n"
        "def method(scene):\n"
        "    if FLAG.exists() and scene.id.endswith('e10'):\n        raise RuntimeError('transient')\n"
        "    return Detection(np.ones(scene.shape, np.float32), ((5.0, 5.0, 1.0),))\n"
    )
    first = evaluate(str(m), str(eval_suite), split="all", out=tmp_path, log=lambda x: None)
    assert 0 < first.summary["n_failed"] < 8
    flag.unlink()
    kept = evaluate(str(m), str(eval_suite), split="all", out=tmp_path, log=lambda x: None)
    assert kept.summary["n_failed"] == first.summary["n_failed"]  # a resume keeps stored rows
    again = evaluate(
        str(m), str(eval_suite), split="all", out=tmp_path, log=lambda x: None, retry_failed=True
    )
    assert again.summary["n_failed"] == 0


def test_each_scene_is_read_once_per_evaluation(eval_suite, tmp_path, monkeypatch):
    """The harness reads a scene once: the method's input and the truth it is scored against
    come from the same read (issue 22: it used to read it up to four times)."""
    import hdabench.harness.evaluate as harness
    import hdabench.io.scene_io as scene_io

    reads: list[str] = []
    real = scene_io.read_scene

    def counting(scene_dir, *args, **kwargs):  # type: ignore[no-untyped-def]
        reads.append(Path(scene_dir).name)
        return real(scene_dir, *args, **kwargs)

    monkeypatch.setattr(harness, "read_scene", counting)
    monkeypatch.setattr(scene_io, "read_scene_input", lambda *a, **k: pytest.fail("read the input again"))
    for method, track in (("oracle", "2d"), ("random", "2d"), ("alhat", "lidar")):
        reads.clear()
        res = evaluate(method, str(eval_suite), "test", out=tmp_path, log=lambda m: None, track=track)
        assert not res.all_failed
        assert sorted(reads) == sorted(res.table["scene"]), (method, reads)
