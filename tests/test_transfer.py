"""The transfer protocol (issue 24): a method fitted on one suite's train split, scored on any
suite (``--model`` from another suite, ``--fit-suite``), the record of what it was fitted on,
sweeps that fit once, the transfer view, and the lidar track scored on geometry."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import write_dem

from hdabench.cli import main
from hdabench.datasets.demo import example_dem
from hdabench.harness.evaluate import evaluate
from hdabench.harness.sweep import sweep
from hdabench.harness.tracks import get_track
from hdabench.leaderboard.publish import render
from hdabench.leaderboard.tables import collect
from hdabench.leaderboard.transfer import cell_of, transfer_table
from hdabench.model.landers import get_lander
from hdabench.model.scene import TruthLayers
from hdabench.truth.views import view_truth
from hdabench.util.errors import InputError

SPY = '''
import os
from pathlib import Path

import numpy as np
from hdabench.methods.contract import Detection


class Spy:
    """Counts its fits (one line per fit in $SPY_FITS) and predicts its train safe fraction."""

    fit_on = "tiles"
    fit_tile_size = 128

    def fit(self, tiles):
        with open(os.environ["SPY_FITS"], "a") as f:
            f.write(",".join(sorted(set(tiles.table["scene"]))) + "\\n")
        self.p = float(np.mean([tiles[i].arrays["safe"].mean() for i in range(len(tiles))]))

    def __call__(self, scene):
        return Detection(safety=np.full(scene.shape, self.p, np.float32))
'''


@pytest.fixture
def spy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[str, Path]:
    """(method spec, fit counter file) of a fitted method that counts its fits, with a
    private data dir (the tiles and model caches)."""
    monkeypatch.setenv("HDABENCH_DATA", str(tmp_path / "data"))
    fits = tmp_path / "fits.txt"
    fits.write_text("")
    monkeypatch.setenv("SPY_FITS", str(fits))
    (tmp_path / "spy.py").write_text(SPY)
    return f"{tmp_path / 'spy.py'}:Spy", fits


def _n_fits(fits: Path) -> int:
    return len(fits.read_text().splitlines())


@pytest.fixture
def real_suite(tmp_path: Path) -> Path:
    """An ingested DEM: 4 scenes, all in the test split (no train split, as every ingest)."""
    dem = write_dem(tmp_path / "dem.tif", example_dem(256, 0.1, seed=5).astype(np.float32))
    out = tmp_path / "real"
    assert main(["ingest", str(dem), "--tile", "128", "--out", str(out), "--quiet"]) == 0
    return out


def test_fit_on_one_suite_and_score_another(eval_suite: Path, real_suite: Path, spy: tuple[str, Path],
                                            tmp_path: Path) -> None:  # fmt: skip
    method, fits = spy
    out = tmp_path / "r"
    quiet = {"log": lambda m: None}
    home = evaluate(method, str(eval_suite), "test", out=out, **quiet)
    assert _n_fits(fits) == 1
    home_rec = json.loads((home.folder / "run.json").read_text())
    assert home_rec["fitted_on"]["sha256"] == home_rec["suite"]["sha256"] and home.folder.name == "default"
    assert home_rec["fitted_on"]["tiles_sha256"] == home_rec["model"]["tiles_sha256"]

    with pytest.raises(InputError, match=r"no train scenes .* --fit-suite SUITE or --model RUN"):
        evaluate(method, str(real_suite), "all", out=out, **quiet)
    moved = evaluate(method, str(real_suite), "all", out=out, model=home.folder, **quiet)
    rec = json.loads((moved.folder / "run.json").read_text())
    assert moved.folder.name == "default-fit-synth-moon-v1" and _n_fits(fits) == 1
    assert rec["fitted_on"] == home_rec["fitted_on"] and rec["suite"]["name"] != "synth-moon-v1"
    assert rec["model"]["sha256"] == home_rec["model"]["sha256"] and moved.summary["n_failed"] == 0

    fitted = evaluate(method, str(real_suite), "all", out=out, run="f", fit_suite=str(eval_suite), **quiet)
    again = evaluate(method, str(real_suite), "all", out=out, run="g", fit_suite=str(eval_suite), **quiet)
    assert _n_fits(fits) == 1  # the first run's fit is in the model cache: neither fits again
    f_rec = json.loads((fitted.folder / "run.json").read_text())
    g_rec = json.loads((again.folder / "run.json").read_text())
    assert f_rec["fitted_on"]["sha256"] == home_rec["suite"]["sha256"] == g_rec["fitted_on"]["sha256"]
    assert (
        f_rec["model"]["sha256"] == g_rec["model"]["sha256"] and fitted.folder.name == "f-fit-synth-moon-v1"
    )

    with pytest.raises(InputError, match="not both"):
        evaluate(method, str(real_suite), "all", out=out, model=home.folder, fit_suite=str(eval_suite))
    with pytest.raises(InputError, match="is not fitted"):
        evaluate("random", str(real_suite), "all", out=out, fit_suite=str(eval_suite))
    spy_file = Path(method.split(":")[0])
    spy_file.write_text(spy_file.read_text() + "\n# edited\n")
    with pytest.raises(InputError, match="another method source"):
        evaluate(method, str(real_suite), "all", out=out, run="h", model=home.folder)
    spy_file.write_text(SPY)
    (home.folder / "model.pkl").write_bytes((home.folder / "model.pkl").read_bytes() + b"x")
    with pytest.raises(InputError, match=r"model\.pkl: sha256 .* was changed"):
        evaluate(method, str(real_suite), "all", out=out, run="h", model=home.folder, **quiet)


def test_the_cli_fits_on_synthetic_and_scores_a_real_ingest(
    eval_suite: Path,
    real_suite: Path,
    spy: tuple[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    method, fits = spy
    argv = [
        "eval",
        method,
        "--suite",
        str(real_suite),
        "--split",
        "all",
        "--out",
        str(tmp_path / "r"),
        "--quiet",
    ]
    assert main([*argv, "--fit-suite", str(eval_suite)]) == 0 and _n_fits(fits) == 1
    assert main(argv) == 2 and "--fit-suite" in capsys.readouterr().err


def test_a_rerun_of_a_complete_fitted_run_keeps_its_model_record(
    eval_suite: Path, spy: tuple[str, Path], tmp_path: Path
) -> None:
    method, fits = spy
    first = evaluate(method, str(eval_suite), "test", out=tmp_path / "r", log=lambda m: None)
    before = json.loads((first.folder / "run.json").read_text())
    evaluate(method, str(eval_suite), "test", out=tmp_path / "r", log=lambda m: None)
    after = json.loads((first.folder / "run.json").read_text())
    for key in ("model", "fitted_on"):
        assert json.dumps(after[key], sort_keys=True) == json.dumps(before[key], sort_keys=True)
    assert _n_fits(fits) == 1
    reused = evaluate(
        method, str(eval_suite), "val", out=tmp_path / "r", run="v", model=first.folder, log=lambda m: None
    )
    assert reused.summary["n_failed"] == 0


def test_a_sweep_of_a_fitted_method_fits_once(
    eval_suite: Path, spy: tuple[str, Path], tmp_path: Path
) -> None:
    method, fits = spy
    res = sweep(
        method, str(eval_suite), "test", "sun_elevation=10,20", out=tmp_path / "r", log=lambda m: None
    )
    assert len(res.rows) == 2 and _n_fits(fits) == 1
    train = {
        e["id"]
        for e in json.loads((eval_suite / "suite.json").read_text())["scenes"]
        if e["split"] == "train"
    }
    assert set(fits.read_text().split("\n")[0].split(",")) == train  # fitted on the base suite's train split
    for r in res.rows:
        rec = json.loads((Path(r["results"]) / "run.json").read_text())
        assert rec["fitted_on"]["name"] == "synth-moon-v1" and Path(r["results"]).name.endswith(
            "-fit-synth-moon-v1"
        )


def _flat_shadowed(lander: str = "nova-c") -> TruthLayers:
    n = 40
    z = np.zeros((n, n), np.float32)
    ones = np.ones((n, n), bool)
    return TruthLayers(z, z.copy(), z.copy(), ones, ones, np.zeros((n, n), bool), lander, "pads-v1")


def test_lidar_scores_on_geometry_a_shadowed_flat_plane_is_all_safe(eval_suite: Path, tmp_path: Path) -> None:
    nova = get_lander("nova-c")
    assert nova.shadow_is_hazard
    truth = _flat_shadowed()  # the camera's truth: all shadowed, so no centre is safe
    geo = view_truth(truth, nova, "geometric")
    assert geo.safe.all() and not truth.safe.any() and view_truth(truth, nova, "camera") is truth
    assert get_track("lidar").truth_view == "geometric" and get_track("2d").truth_view == "camera"
    with pytest.raises(InputError, match="unknown truth view"):
        view_truth(truth, nova, "sonar")
    oracle = evaluate(
        "oracle", str(eval_suite), "test", out=tmp_path / "r", track="lidar", log=lambda m: None
    )
    rec = json.loads((oracle.folder / "run.json").read_text())
    assert rec["truth_view"] == "geometric" and oracle.summary["false_safe_rate"] == 0.0
    assert oracle.summary["safe_recall"] == 1.0  # the oracle is exact on the view it is scored on
    two_d = evaluate("oracle", str(eval_suite), "test", out=tmp_path / "r", log=lambda m: None)
    assert json.loads((two_d.folder / "run.json").read_text())["truth_view"] == "camera"


def test_the_transfer_view_groups_by_the_suite_fitted_on(
    eval_suite: Path, real_suite: Path, spy: tuple[str, Path], tmp_path: Path
) -> None:
    method, _ = spy
    out = tmp_path / "r"
    home = evaluate(method, str(eval_suite), "test", out=out, log=lambda m: None)
    evaluate(method, str(real_suite), "all", out=out, model=home.folder, log=lambda m: None)
    evaluate("oracle", str(eval_suite), "test", out=out, log=lambda m: None)  # not fitted: no row
    rows = collect([out])
    cols, table = transfer_table(rows)
    real_name = json.loads((real_suite / "suite.json").read_text())["name"]
    assert cols == ["synth-moon-v1 [test]", f"{real_name} [all]"]
    assert list(table) == ["spy.Spy, fitted on synth-moon-v1 [train]"]
    home_cell = cell_of(rows, "spy.Spy", "synth-moon-v1 [test]")
    away = cell_of(rows, "spy.Spy", f"{real_name} [all]")
    assert home_cell is not None and away is not None
    assert home_cell["in_distribution"] and not away["in_distribution"]
    lo, hi = away["intervals"]["p_safe_top1"]
    assert lo <= away["values"]["p_safe_top1"] <= hi
    md = render(rows, "md")
    assert "### Transfer" in md and "spy.Spy (fitted on synth-moon-v1)" in md
    assert "id='transfer'" in render(rows, "html", tmp_path / "lb.html")


def test_a_held_out_split_is_never_in_distribution() -> None:
    """(issue 35) learned fitted on v2 [train] was "(in-distribution)" on test-ood-sun."""
    from hdabench.leaderboard.transfer import held_out

    assert held_out("synth-moon-v2", "test-ood-sun") and held_out("synth-moon-v2", "test-ood-terrain")
    assert held_out("synth-moon-v2", "test-ood-sensor")
    assert not held_out("synth-moon-v2", "test") and not held_out("synth-moon-v2", "val")
    assert not held_out("synth-moon-v1", "test") and not held_out("my-ingested-site", "all")


def test_a_seed_variants_held_out_split_is_held_out_too() -> None:
    """A suite built with another seed is named synth-moon-v2-seed7; its definition is v2's."""
    from hdabench.harness.record import RunRecord
    from hdabench.leaderboard.tables import Row

    suite = {"name": "synth-moon-v2-seed7", "sha256": "a" * 64, "split": "test-ood-sun"}
    suite["built_from"] = "synth-moon-v2"
    fit = {"name": "synth-moon-v2-seed7", "sha256": "a" * 64, "split": "train"}
    rec = {"suite": suite, "method": {"name": "learned"}, "model": {"sha256": "m"}, "fitted_on": fit}
    r = Row({"method": "learned", "split": "test-ood-sun", "suite": "synth-moon-v2-seed7", "p_safe_top1": 0.5,
             "false_safe_rate": 0.1}, RunRecord.from_dict(rec), "/nonexistent/run")  # fmt: skip
    _, table = transfer_table([r])
    (cell,) = next(iter(table.values())).values()
    assert not cell.in_distribution


def test_transfer_columns_follow_the_suites_split_order() -> None:
    """(issue 36) not the order the runs finished in."""
    from hdabench.leaderboard.transfer import split_rank

    order = sorted(["test-ood-sensor", "val", "test-ood-sun", "test", "test-ood-terrain"],
                   key=lambda s: split_rank("synth-moon-v2", s))  # fmt: skip
    assert order == ["val", "test", "test-ood-terrain", "test-ood-sun", "test-ood-sensor"]
    assert split_rank("synth-moon-v1", "test") < split_rank("synth-moon-v1", "val")
    assert split_rank("my-site", "all") == 3 and split_rank("my-site", "odd") == 4
