"""Metrics hda-v1 on small hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from hdabench.methods.contract import Detection, Site
from hdabench.metrics.hda_v1 import METRICS, MetricsConfig, aggregate, score_scene, worst_case
from hdabench.model.landers import get_lander
from hdabench.model.scene import TruthLayers


def truth(safe, valid=None):
    safe = np.asarray(safe, bool)
    valid = np.ones_like(safe) if valid is None else np.asarray(valid, bool)
    z = np.zeros(safe.shape, np.float32)
    return TruthLayers(z, z, z, np.zeros_like(safe), valid, safe & valid, "nova-c", "pads-v1")


def test_map_metrics_hand_computed():
    # 2x4 grid, the last column invalid (ignored)
    safe = [[1, 1, 0, 1], [0, 1, 0, 0]]
    valid = [[1, 1, 1, 0], [1, 1, 1, 0]]
    score = np.array([[0.9, 0.2, 0.7, 1.0], [0.1, 0.8, 0.4, 1.0]], np.float32)
    m = score_scene(Detection(score), truth(safe, valid), get_lander("nova-c"), 0.1)
    # valid: y = [1,1,0, 0,1,0]; pred (>= .5) = [1,0,1, 0,1,0] -> TP 2, FP 1, FN 1, TN 2
    assert m["false_safe_rate"] == pytest.approx(1 / 3)
    assert m["safe_recall"] == pytest.approx(2 / 3)
    # unsafe class: TP=TN=2, FP=FN=1, FN=FP=1 -> F1 = 4/6, IoU = 2/4
    assert m["f1_unsafe"] == pytest.approx(4 / 6)
    assert m["iou_unsafe"] == pytest.approx(0.5)
    # AUC: positives scores {.9,.2,.8}, negatives {.7,.1,.4}: pairs won 7 of 9
    assert m["auc"] == pytest.approx(7 / 9)


def test_site_metrics_hand_computed():
    safe = np.zeros((41, 41), bool)
    safe[10:31, 10:31] = True  # a 21x21 safe square
    t = truth(safe)
    lander = get_lander("nova-c")
    det = Detection(np.zeros((41, 41), np.float32), (Site(20, 20, 1.0), Site(0, 0, 0.5), Site(12, 20, 0.1)))
    m = score_scene(det, t, lander, gsd_m=1.0)
    assert m["top1_safe_rate"] == 1.0
    assert m["precision_at_5"] == pytest.approx(2 / 3)
    assert m["margin_top1_m"] == pytest.approx(11.0)  # 11 px to the first unsafe row/column, 1 m/px
    # P(safe) with sigma 3 m inside a 21 m square centred on the aim point: (2 Phi(10.5/3) - 1)^2
    from math import erf, sqrt

    phi = 0.5 * (1 + erf(10.5 / 3 / sqrt(2)))
    assert m["p_safe_top1"] == pytest.approx((2 * phi - 1) ** 2, abs=0.01)
    none = score_scene(Detection(np.zeros((41, 41), np.float32)), t, lander, 1.0)
    assert none["top1_safe_rate"] == none["p_safe_top1"] == none["precision_at_5"] == 0.0


def test_oracle_all_unsafe_and_random_extremes():
    rng = np.random.default_rng(0)
    safe = rng.random((60, 60)) > 0.4
    t = truth(safe)
    lander = get_lander("nova-c")
    perfect = score_scene(Detection(safe.astype(np.float32)), t, lander, 0.1)
    assert perfect["false_safe_rate"] == 0 and perfect["safe_recall"] == 1 and perfect["auc"] == 1
    nothing = score_scene(Detection(np.zeros((60, 60), np.float32)), t, lander, 0.1)
    assert nothing["safe_recall"] == 0 and nothing["false_safe_rate"] == 0
    rand = score_scene(Detection(rng.random((60, 60)).astype(np.float32)), t, lander, 0.1)
    assert 0.4 < rand["auc"] < 0.6 and 0.3 < rand["safe_recall"] < 0.7
    assert rand["false_safe_rate"] == pytest.approx(1 - safe.mean(), abs=0.1)


def test_worst_case_and_directions():
    w = worst_case()
    for m in METRICS:
        assert w[m.name] == m.worst
    assert w["false_safe_rate"] == 1.0 and w["p_safe_top1"] == 0.0
    agg = aggregate([w, {**w, "auc": 1.0}])
    assert agg["auc"] == 0.5
    assert MetricsConfig().signature() == MetricsConfig().signature()
    assert MetricsConfig(mc_seed=1).signature() != MetricsConfig().signature()
