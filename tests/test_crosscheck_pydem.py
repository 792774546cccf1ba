"""Cross-check with another team's ALHAT-style hazard detection (pydem's ``dhd``, read-only in
../shared/peers; skipped where absent). The full report is benchmarks/crosscheck_pydem.py."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT.parent / "shared" / "peers" / "pydem"
pytestmark = pytest.mark.skipif(not PEERS.is_dir(), reason="../shared/peers/pydem is absent (a user's clone)")


@pytest.fixture(scope="module")
def setup():
    sys.path.insert(0, str(PEERS))
    import pydem.HazardDetection as hd  # noqa: N813
    from pydem.SyntheticTerrain import rocky_terrain

    sys.path.insert(0, str(ROOT / "benchmarks"))
    cc = importlib.import_module("crosscheck_pydem")
    dem = rocky_terrain(shape=(112, 112), res=0.1, k=0.15, dmax=1.5, dmin=0.15,
                        rng=np.random.RandomState(3)).astype(np.float32)  # fmt: skip
    out = hd.dhd(dem, rmpp=0.1, negative_rghns_unsafe=False, lander_type="square", dl=3.0, dp=0.3,
                 scrit=np.radians(10), rcrit=0.3)  # fmt: skip
    return cc, dem, out


def test_pydem_choices_reproduce_dhd(setup):
    """The attribution tool is right: with pydem's four choices it gives dhd's safe map."""
    cc, dem, (_, p_slope, p_rough, _, _, p_indef) = setup
    slope, rough = cc.variant(dem, dict(P="pydem", O="pydem", R="pydem", S="pydem"))
    ev = (p_indef == 0) & np.isfinite(slope)
    np.testing.assert_allclose(slope[ev], np.degrees(p_slope[ev]), atol=1e-3)
    np.testing.assert_allclose(rough[ev], p_rough[ev], atol=1e-4)


def test_pads_v2_agrees_with_dhd(setup):
    _, dem, (*_, p_safe, p_indef) = setup
    ours = compute_truth(dem, 0.1, get_lander("alhat"), "pads-v2")
    both = ours.valid & (p_indef == 0)
    assert both.sum() > 3000
    agree = float((ours.safe == (p_safe == 1))[both].mean())
    assert agree > 0.9, agree
