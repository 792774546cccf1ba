"""The ``learned`` baseline and fitting through the harness (issue 12): trained on the train
split's tiles, saved with its run, reused instead of refitted, refused when it does not match."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from hdabench.baselines.learned.method import safety_from_probability
from hdabench.harness.evaluate import evaluate
from hdabench.util.errors import InputError

FAST = {"samples_per_tile": 400, "max_iter": 40}

SPY = '''
import numpy as np
from hdabench.methods.contract import Detection


class Spy:
    """Records what fit() was given."""

    fit_on = "tiles"
    fit_tile_size = 128

    def fit(self, tiles):
        t = tiles[0]
        self.fit_report = {
            "splits": sorted(set(tiles.table["split"])),
            "scenes": sorted(set(tiles.table["scene"])),
            "n": len(tiles),
            "layers": sorted(t.arrays),
            "landers": sorted(set(tiles.table["lander"])),
        }

    def __call__(self, scene):
        return Detection(safety=np.ones(scene.shape, np.float32))


class Bogus(Spy):
    fit_on = "pixels"
'''


@pytest.fixture
def data(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private data dir, where the harness caches the train tiles."""
    d = tmp_path / "data"
    monkeypatch.setenv("HDABENCH_DATA", str(d))
    return d


def test_safety_map_puts_the_cost_threshold_at_one_half() -> None:
    p = np.linspace(0.0, 1.0, 101)
    s = safety_from_probability(p, 0.75)
    assert s[0] == 0.0 and s[-1] == 1.0 and s[75] == pytest.approx(0.5)
    assert np.all(np.diff(s) > 0)  # monotone: the AUC is the probability's
    assert ((s >= 0.5) == (p >= 0.75)).all()


def test_fit_gets_the_train_tiles_only(eval_suite: Path, tmp_path: Path, data: Path) -> None:
    spy = tmp_path / "spy.py"
    spy.write_text(SPY)
    res = evaluate(f"{spy}:Spy", str(eval_suite), split="test", out=tmp_path / "r", log=lambda m: None)
    rep = json.loads((res.folder / "run.json").read_text())["model"]
    suite = json.loads((eval_suite / "suite.json").read_text())
    train = sorted(s["id"] for s in suite["scenes"] if s["split"] == "train")
    assert rep["fit_on"] == "tiles" and rep["tile_size"] == 128
    assert rep["report"]["splits"] == ["train"] and rep["report"]["scenes"] == train
    assert {"image", "safe", "valid", "hazard"} <= set(rep["report"]["layers"])
    assert rep["report"]["landers"] == [suite["lander"]]
    assert Path(rep["tiles"]).parent == data / "tiles"
    with pytest.raises(InputError, match="fit_on must be one of"):
        evaluate(f"{spy}:Bogus", str(eval_suite), split="test", out=tmp_path / "r", log=lambda m: None)


def test_learned_trains_predicts_and_reuses_its_model(eval_suite: Path, tmp_path: Path, data: Path) -> None:
    out = tmp_path / "res"
    logs: list[str] = []
    first = evaluate("learned", str(eval_suite), "test", out=out, params=FAST, limit=1, log=logs.append)
    assert any("fitted learned" in m for m in logs)
    model = first.folder / "model.pkl"
    rec = json.loads((first.folder / "run.json").read_text())["model"]
    assert rec["sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert rec["fit_on"] == "tiles" and rec["n_tiles"] >= 1 and rec["report"]["n_samples"] > 0

    logs.clear()  # resuming the partial run loads the saved model instead of fitting again
    full = evaluate("learned", str(eval_suite), "test", out=out, params=FAST, log=logs.append)
    assert any("using this run's fitted model" in m for m in logs)
    assert not any("fitted learned" in m for m in logs)
    s = full.summary
    assert s["n_failed"] == 0 and s["n_scenes"] == 2
    # it learned something from the train tiles: far above chance on unseen scenes
    assert s["auc"] > 0.8, s

    # another split reuses the model of the test run
    logs.clear()
    val = evaluate(
        "learned", str(eval_suite), "val", out=out, run="v", params=FAST, model=full.folder, log=logs.append
    )
    assert any("using the fitted model of" in m for m in logs) and val.summary["n_failed"] == 0
    copied = json.loads((val.folder / "run.json").read_text())["model"]
    assert copied["sha256"] == rec["sha256"]
    assert (val.folder / "model.pkl").read_bytes() == model.read_bytes()

    with pytest.raises(InputError, match="another method params"):
        evaluate("learned", str(eval_suite), "val", out=out, run="w", params={**FAST, "seed": 1}, model=model)
    with pytest.raises(InputError, match="is not fitted"):
        evaluate("random", str(eval_suite), "val", out=out, run="w", model=full.folder)
    with pytest.raises(InputError, match=r"no model\.pkl"):
        evaluate("learned", str(eval_suite), "val", out=out, run="w", params=FAST, model=tmp_path)

    # a model file changed after the run is refused, naming it
    model.write_bytes(model.read_bytes() + b"x")
    (first.folder / "scenes.csv").unlink()
    with pytest.raises(InputError, match=r"model\.pkl: sha256 .* was changed"):
        evaluate("learned", str(eval_suite), "test", out=out, params=FAST, log=lambda m: None)


def test_learned_refuses_bad_parameters() -> None:
    from hdabench.baselines.learned import Learned

    for bad in ({"samples_per_tile": 3}, {"false_safe_cost": 0.0}, {"predict_stride": 9}, {"max_iter": 0}):
        with pytest.raises(InputError, match="learned"):
            Learned(**bad)  # type: ignore[arg-type]


def test_augmentation_changes_the_image_not_the_labels_and_is_recorded(eval_suite: Path, tmp_path: Path,
                                                                       data: Path) -> None:  # fmt: skip
    from hdabench.baselines.learned import Learned
    from hdabench.baselines.learned.method import augmented

    img = np.random.default_rng(3).uniform(0.05, 0.4, (64, 64)).astype(np.float32)
    a = augmented(img, np.random.default_rng(5))
    assert a.shape == img.shape and a.dtype == np.float32 and not np.array_equal(a, img)
    assert np.array_equal(a, augmented(img, np.random.default_rng(5)))  # seeded
    assert "augment" not in Learned().params  # augment=0 is the version-1 model, as before
    with pytest.raises(InputError, match="augment"):
        Learned(augment=9)
    res = evaluate("learned", str(eval_suite), "test", out=tmp_path / "r", params={**FAST, "augment": 1},
                   log=lambda m: None)  # fmt: skip
    model = json.loads((res.folder / "run.json").read_text())["model"]
    plain = Learned(**FAST)
    assert model["report"]["n_samples"] > 0 and model["report"]["augmentation"]["copies_per_tile"] == 1
    assert res.summary["n_failed"] == 0 and plain.params != Learned(**FAST, augment=1).params


def test_show_draws_a_fitted_method_from_the_model_cache(
    eval_suite: Path, tmp_path: Path, data: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hdabench.cli import main

    scene = next(p for p in sorted((eval_suite / "scenes").iterdir()) if (p / "scene.json").is_file())
    argv = ["show", str(scene), "--method", "learned", "--param", "samples_per_tile=400",
            "--param", "max_iter=40"]  # fmt: skip
    assert main([*argv, "--out", str(tmp_path / "a.png")]) == 0  # fits on the scene's suite's train split
    assert "fitted learned" in capsys.readouterr().out and (tmp_path / "a.png").stat().st_size > 0
    assert main([*argv, "--out", str(tmp_path / "b.png")]) == 0
    assert "from the model cache" in capsys.readouterr().out  # not fitted again
    assert main(["show", str(scene), "--method", "random", "--fit-suite", str(eval_suite),
                 "--out", str(tmp_path / "c.png")]) == 2  # fmt: skip
    assert "is not fitted" in capsys.readouterr().err


class _Confident:
    """A stand-in classifier: P(safe) = 0.9 everywhere."""

    classes_ = np.array([False, True])

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        return np.tile([0.1, 0.9], (len(x), 1))


def test_the_shadow_guard_sees_shadow_a_veil_lifts_and_calls_it_unsafe() -> None:
    from hdabench.baselines.learned import Learned
    from hdabench.baselines.learned.features import DARK_LEVELS, normalise, shadow_fraction
    from hdabench.model.crs import local_metric_crs
    from hdabench.model.scene import SceneInput, Sun

    rng = np.random.default_rng(0)
    img = (0.30 + 0.01 * rng.standard_normal((200, 200))).astype(np.float32)  # lit flat terrain
    img[:, :80] = 0.04 + 0.003 * rng.standard_normal((200, 80))  # shadow under a stray-light veil
    assert (normalise(img)[:, :80] < DARK_LEVELS[0]).mean() < 0.01  # the fixed level misses it
    frac = shadow_fraction(img, 0.1, 2.0, 0.1)
    assert frac[:, :60].min() == pytest.approx(1.0) and frac[:, 110:].max() < 1e-6
    scene = SceneInput("veil", "moon", 0.1, local_metric_crs("moon", 0.0, 0.0).to_wkt(),
                       (0.1, 0.0, 0.0, 0.0, -0.1, 0.0), Sun(87.0, 90.0), img)  # fmt: skip
    det = {}
    for guard in (0.0, 0.1):
        m = Learned(shadow_guard=guard)
        m.model = _Confident()
        det[guard] = m(scene).safety
    assert (det[0.0][30:170, 30:60] >= 0.5).all()  # without the guard: the shadow is called safe
    assert (det[0.1][30:170, 30:60] < 0.5).all() and (det[0.1][30:170, 120:170] >= 0.5).all()
    assert "shadow_guard" not in Learned().params and Learned(shadow_guard=0.1).params["shadow_guard"] == 0.1
    with pytest.raises(InputError, match="shadow_guard"):
        Learned(shadow_guard=1.5)


def test_a_model_pickled_before_the_shadow_guard_still_predicts() -> None:
    import pickle

    from hdabench.baselines.learned import Learned
    from hdabench.model.crs import local_metric_crs
    from hdabench.model.scene import SceneInput, Sun

    m = Learned()
    m.model = _Confident()
    for k in ("shadow_guard", "augment", "version", "grid_step"):  # what a version-1 model.pkl holds
        del m.__dict__[k]
    old = pickle.loads(pickle.dumps(m))
    assert old.version == "1" and old.grid_step == 0  # it predicts as version 1 did
    img = np.full((64, 64), 0.3, np.float32)
    scene = SceneInput("old", "moon", 0.1, local_metric_crs("moon", 0.0, 0.0).to_wkt(),
                       (0.1, 0.0, 0.0, 0.0, -0.1, 0.0), Sun(60.0, 90.0), img)  # fmt: skip
    assert old.shadow_guard == 0.0 and (old(scene).safety[25:40, 25:40] >= 0.5).all()
