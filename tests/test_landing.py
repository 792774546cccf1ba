"""The ``landing`` track (issue 38): the guidance model, the decision loop, ``landing-v1``, and
the baselines nominal, oracle (fast and slow) and posada on a tiny descent suite."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from hdabench.datasets.build import build_suite
from hdabench.datasets.catalog import get_suite
from hdabench.harness.evaluate import evaluate
from hdabench.harness.landing.plan import decision_frames, frame_times
from hdabench.io.scene_io import read_scene, write_scene
from hdabench.metrics.landing_v1 import LandingConfig
from hdabench.model.flight import DivertModel, Timeline, feasible_targets
from hdabench.model.landers import get_lander
from hdabench.render.trajectory import GlideApproach
from hdabench.truth.dispersion import p_safe_at, p_safe_map
from hdabench.truth.touchdown import p_safe_at_pixels
from hdabench.util.errors import InputError

FAST = LandingConfig(commit_altitude_m=10.0, flight_factor=1.0)


@pytest.fixture(scope="module")
def descent(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from hdabench.synth.classes import MOON_CLASSES

    tiny = {"size": 256, "frames": 10, "frame_px": 64, "sun_elevations_deg": (10.0, 20.0),
            "approach": GlideApproach(60.0, 25.0, 20.0, 5.0), "classes": MOON_CLASSES[2:3]}  # fmt: skip
    out = tmp_path_factory.mktemp("d") / "s"
    return build_suite(replace(get_suite("synth-moon-descent-v1"), **tiny), out, 1)


def _run(
    descent: Path, out: Path, method: str, cfg: LandingConfig = FAST, params: Any = None
) -> pd.DataFrame:
    res = evaluate(method, str(descent), "all", 1, out, track="landing", landing=cfg, params=params,
                   log=lambda s: None)  # fmt: skip
    assert (res.table["status"] == "ok").all(), res.first_failure()
    return res.table.set_index("scene")


def _flights(out: Path) -> dict[str, dict[str, Any]]:
    return {p.stem: json.loads(p.read_text()) for p in sorted(out.rglob("flights/*.json"))}


# ---------------------------------------------------------------- the guidance model, analytically
def test_reach_and_dv_are_the_rest_to_rest_formulas() -> None:
    m = DivertModel(1.5, 4.0)
    assert m.reach_m(20.0) == pytest.approx(1.5 * 400 / 4)
    assert m.dv_m_s(30.0, 20.0) == pytest.approx(3.0)
    assert m.dv_m_s(0.0, 0.0) == 0.0 and math.isinf(m.dv_m_s(1.0, 0.0))
    with pytest.raises(InputError, match="divert_dv_m_s"):
        DivertModel(1.0, 0.0)


def test_timeline_brakes_to_rest_at_touchdown() -> None:
    times = tuple(k / 19 * 10.0 for k in range(20))
    heights = tuple(400.0 - 250.0 * k / 19 for k in range(20))
    tl = Timeline.of(times, heights, 50.0)
    v = 25.0
    assert tl.touchdown_s == pytest.approx(10.0 + 2 * 150.0 / v)  # 2 h / v
    assert tl.height_at(tl.commit_s) == pytest.approx(50.0)
    assert tl.height_at(10.0) == pytest.approx(150.0) and tl.height_at(tl.touchdown_s) == pytest.approx(0.0)
    eps = 1e-6  # continuous in height and descent rate at the last frame
    rate_after = (tl.height_at(10.0) - tl.height_at(10.0 + eps)) / eps
    assert rate_after == pytest.approx(v, rel=1e-4)
    assert Timeline.of(times, heights, 200.0).commit_s == pytest.approx(8.0)  # 400 - 25 t = 200, in the glide
    with pytest.raises(InputError, match="descending"):
        Timeline.of((0.0, 1.0), (100.0, 100.0), 50.0)


def test_reachable_sets_are_nested_and_chains_cost_no_less_than_one_divert() -> None:
    """What makes the oracle optimal: whatever chain of accepted retargets a method takes, its end
    lies in the first decision's set, and the chain's ΔV is at least a single divert's there."""
    rng = np.random.default_rng(3)
    m, gsd, aim = DivertModel(1.5, 4.0), 0.1, (500, 500)
    for _ in range(200):
        ttgs = np.sort(rng.uniform(3.0, 20.0, 4))[::-1]
        target, spent = aim, 0.0
        for T in ttgs:
            cand = (int(target[0] + rng.integers(-400, 401)), int(target[1] + rng.integers(-400, 401)))
            if feasible_targets(cand[0], cand[1], aim, target, spent, m, T, gsd):
                spent += m.dv_m_s(math.hypot(cand[0] - target[0], cand[1] - target[1]) * gsd, T)
                target = cand
        assert spent <= m.budget_m_s + 1e-9
        assert feasible_targets(target[0], target[1], aim, aim, 0.0, m, ttgs[0], gsd)


def test_decision_points_are_every_nth_frame_and_the_last() -> None:
    assert decision_frames(20, 5) == (4, 9, 14, 19)
    assert decision_frames(10, 4) == (3, 7, 9)
    assert decision_frames(3, 5) == (2,)


def test_the_oracles_estimator_is_the_scoring_one_at_every_pixel() -> None:
    rng = np.random.default_rng(0)
    safe = rng.random((90, 130)) > 0.4
    p = p_safe_at_pixels(safe, 0.1, 1.5)
    for r, c in [(0, 0), (89, 129), (45, 3), *rng.integers(0, 90, (40, 2)).tolist()]:
        assert p[r, c] == p_safe_at(safe, float(r), float(c), 0.1, 1.5)


# ---------------------------------------------------------------- frame times and refusals
def test_frame_times_round_trip_and_come_from_provenance(descent: Path, tmp_path: Path) -> None:
    sdir = next((descent / "scenes").iterdir())
    scene = read_scene(sdir)
    assert all(f.time_s is None for f in scene.frames)  # the suites' bits as they were
    times = frame_times(scene)
    assert times[0] == 0.0 and times[-1] == pytest.approx(10.0) and len(times) == 10
    frames = tuple(replace(f, time_s=t) for f, t in zip(scene.frames, times, strict=True))
    timed = replace(scene.input, frames=frames)
    back = read_scene(write_scene(replace(scene, input=timed), tmp_path / "x"))
    assert tuple(f.time_s for f in back.frames) == times
    bare = replace(scene, provenance=replace(scene.provenance, generator="an ingest"))
    with pytest.raises(InputError, match="carry no times"):
        frame_times(bare)


def test_bad_settings_and_undeclared_costs_are_refused(descent: Path, tmp_path: Path) -> None:
    m = tmp_path / "m.py"
    m.write_text("import numpy as np\nfrom hdabench.methods.contract import Detection\n"
                 "def method(s):\n    return Detection(safety=np.ones(s.shape, np.float32))\n")  # fmt: skip
    with pytest.raises(InputError, match="decision_cost_s"):
        evaluate(f"{m}:method", str(descent), "all", 1, tmp_path / "r", track="landing", log=lambda s: None)
    with pytest.raises(InputError, match="prediction files"):
        evaluate(
            "nominal",
            str(descent),
            "all",
            1,
            tmp_path / "r",
            track="landing",
            save_predictions=tmp_path / "p",
        )
    with pytest.raises(InputError, match="--track landing"):
        evaluate("nominal", str(descent), "all", 1, tmp_path / "r", track="sequence", landing=FAST)
    with pytest.raises(InputError, match="flight-factor"):
        evaluate("nominal", str(descent), "all", 1, tmp_path / "r", track="landing",
                 landing=replace(FAST, flight_factor=-1.0))  # fmt: skip
    t = _run(descent, tmp_path / "w", f"{m}:method", replace(FAST, cost="wall"))
    assert (t["dropped_decisions"] == 0).all()  # a call of microseconds, at 1x, is never late
    for fl in _flights(tmp_path / "w").values():
        assert all(d["cost_s"] == d["wall_s"] > 0 for d in fl["decisions"])  # the wall time is the cost


def test_a_lander_without_a_divert_model_is_refused() -> None:
    from hdabench.harness.landing.plan import divert_model

    with pytest.raises(InputError, match="divert_accel_m_s2"):
        divert_model(get_lander("alhat"))


# ---------------------------------------------------------------- the flight
def test_a_method_sees_the_frames_so_far_its_state_and_no_ortho(descent: Path, tmp_path: Path) -> None:
    m = tmp_path / "m.py"
    m.write_text(
        "import numpy as np\nfrom hdabench.methods.contract import Detection, Site\n"
        "class M:\n    decision_cost_s = 0.0\n"
        "    def __call__(self, s):\n"
        "        ctx = s.landing\n"
        "        want = (ctx.index + 1) * 4 if ctx.index < 2 else 10\n"
        "        assert len(s.frames) == want, (len(s.frames), want)\n"
        "        assert np.isnan(s.image).all() and s.frames[-1].time_s == ctx.time_s\n"
        "        assert ctx.state == (None if ctx.index == 0 else ctx.index - 1), ctx.state\n"
        "        r, c = ctx.aim\n"
        "        site = (Site(r + 20, c, 1.0),)\n"
        "        return Detection(safety=np.ones(s.shape, np.float32), sites=site, state=ctx.index)\n"
    )
    cfg = replace(FAST, decision_every=4)
    t = _run(descent, tmp_path / "r", f"{m}:M", cfg)
    assert (t["retargets"] == 1).all() and (t["on_nominal"] == 0).all()
    for fl in _flights(tmp_path / "r").values():
        assert [d["outcome"] for d in fl["decisions"]] == ["retarget", "kept", "kept"]
        assert fl["final_target"] == [fl["aim"][0] + 20, fl["aim"][1]]
        ttg = fl["setup"]["touchdown_s"] - fl["decisions"][0]["time_s"]
        assert fl["decisions"][0]["dv_m_s"] == pytest.approx(2 * 2.0 / ttg)  # 20 px of 0.1 m: 2 m


def test_nominal_lands_at_the_aim_point(descent: Path, tmp_path: Path) -> None:
    t = _run(descent, tmp_path / "r", "nominal")
    sigma = get_lander("nova-c").dispersion_sigma_m
    for sid, row in t.iterrows():
        scene = read_scene(descent / "scenes" / str(sid), with_frames=False)
        aim = (scene.shape[0] // 2, scene.shape[1] // 2)
        exact = float(p_safe_map(scene.truth.safe, scene.gsd_m, sigma)[aim])  # the Gaussian integral
        se = max(math.sqrt(exact * (1 - exact) / 4096), 0.5 / 64)
        assert abs(row["p_safe_landing"] - exact) <= 3 * se + 0.01, (sid, row["p_safe_landing"], exact)
        assert row["on_nominal"] == 1 and row["divert_dv_m_s"] == 0 and row["retargets"] == 0


def test_oracle_lands_best_and_a_slow_oracle_never_better(descent: Path, tmp_path: Path) -> None:
    fast = _run(descent, tmp_path / "f", "oracle")
    others = [_run(descent, tmp_path / n, n) for n in ("nominal", "posada")]
    for other in others:
        assert (fast["p_safe_landing"] >= other["p_safe_landing"]).all()
    # a fixed delay past the decision spacing (5 frames = 5.6 s) drops all but the last decision
    slow = _run(descent, tmp_path / "s", "oracle", params={"delay_s": 6.0})
    assert (slow["p_safe_landing"] <= fast["p_safe_landing"]).all()
    fl_fast, fl_slow = _flights(tmp_path / "f"), _flights(tmp_path / "s")
    lower = 0
    for sid in fast.index:
        dropped = [d for d in fl_slow[sid]["decisions"] if d["outcome"] == "late"]
        moved = fl_fast[sid]["decisions"][0]["outcome"] == "retarget"
        if dropped and moved and fl_slow[sid]["final_target"] != fl_fast[sid]["final_target"]:
            lower += fast.loc[sid, "p_safe_landing"] > slow.loc[sid, "p_safe_landing"]
    assert lower >= 1, "the delay dropped no decision that would have moved the target"


def test_the_leaderboard_ranks_by_p_safe_landing_and_draws_the_flights(descent: Path, tmp_path: Path) -> None:
    from hdabench.leaderboard.publish import collect, render

    for name in ("nominal", "posada"):
        _run(descent, tmp_path / "r", name)
    page = render(collect([str(tmp_path / "r")]), "html", None, None)
    assert "landing (x1 flight processor, declared cost, a decision every 5 frames, commit at 10.0 m)" in page
    assert "Flights: posada" in page and page.count("<figure><img alt=") >= 2
    md = render(collect([str(tmp_path / "r")]), "md", None, None)
    head = next(line for line in md.splitlines() if line.startswith("| rank"))
    assert head.split("|")[8].strip().startswith("p_safe_landing")
    with pytest.raises(InputError, match="cannot be exported"):
        from hdabench.harness.export import export_suite

        export_suite(str(descent), tmp_path / "x", "all", "landing")


def test_the_cli_flies_a_descent_as_a_user_would(
    descent: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hdabench.cli import main

    argv = ["eval", "nominal", "--suite", str(descent), "--split", "all", "--track", "landing",
            "--flight-factor", "2", "--out", str(tmp_path / "r"), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert [p.name for p in (tmp_path / "r").glob("*/nominal/*/flights")] == ["flights"]
    assert [p.name for p in (tmp_path / "r").glob("*/nominal/*")] == ["default-landing-x2"]
    assert main(["eval", "nominal", "--suite", str(descent), "--track", "2d", "--cost", "wall", "--quiet",
                 "--out", str(tmp_path / "r")]) == 2  # fmt: skip
    assert "--track landing" in capsys.readouterr().err


def test_posada_landing_options_are_checked_and_recorded_only_when_set() -> None:
    from hdabench.baselines.posada import Posada

    assert "landing_sites" not in Posada().params
    keep = Posada(landing_sites="keep-safe")
    assert keep.params["landing_sites"] == "keep-safe" and keep.decision_cost_s == Posada.decision_cost_s
    assert Posada(landing_sites="dispersion").decision_cost_s == 2 * Posada.decision_cost_s
    with pytest.raises(InputError, match="landing_sites"):
        Posada(landing_sites="nearest")
