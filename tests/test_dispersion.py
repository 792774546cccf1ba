"""P(safe landing) under Gaussian dispersion against the normal CDF and Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdabench.truth.dispersion import p_safe_at, p_safe_map
from hdabench.util.errors import InputError


def _phi(x: float) -> float:
    return 0.5 * (1 + math.erf(x / math.sqrt(2)))


def test_half_plane_matches_normal_cdf():
    safe = np.zeros((200, 200), bool)
    safe[:, 100:] = True  # columns >= 100 safe
    gsd, sigma = 0.1, 1.0
    p = p_safe_map(safe, gsd, sigma)
    for col in (90, 100, 105, 115):
        # touchdown column rounds to >= 100 when the offset exceeds (99.5 - col) px
        expected = 1 - _phi((99.5 - col) * gsd / sigma)
        assert abs(p[100, col] - expected) < 5e-3
        mc = p_safe_at(safe, 100, col, gsd, sigma, n=20000, seed=1)
        assert abs(mc - expected) < 4 * math.sqrt(expected * (1 - expected) / 20000) + 1e-3


def test_off_grid_counts_unsafe_and_seed_is_fixed():
    safe = np.ones((50, 50), bool)
    p = p_safe_map(safe, 0.1, 0.3)
    assert p[25, 25] == pytest.approx(1.0, abs=1e-6)
    assert abs(p[0, 0] - _phi(0.5 / 3) ** 2) < 5e-3  # corner: both axes must stay on the grid
    # aiming 25 px = 2.5 sigma from every edge: P = (1 - 2 Phi(-2.5))^2 (+ pixel rounding)
    p2 = p_safe_map(safe, 0.1, 1.0)[25, 25]
    assert abs(p2 - (1 - 2 * _phi(-24.5 / 10)) ** 2) < 5e-3
    assert p_safe_at(safe, 0, 0, 0.1, 1.0, seed=3) == p_safe_at(safe, 0, 0, 0.1, 1.0, seed=3)
    assert p_safe_at(safe, 25, 25, 0.1, 0.0) == 1.0


def test_bad_sigma():
    with pytest.raises(InputError, match="sigma"):
        p_safe_map(np.ones((4, 4), bool), 0.1, -1.0)
