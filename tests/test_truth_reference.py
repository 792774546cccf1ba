"""The fast kernels agree with the independent brute-force implementation."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import custom_lander

from hdabench.datasets.demo import example_dem
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.truth.reference import reference_truth

LANDERS = {
    "nova-c": get_lander("nova-c"),  # 6 pads
    "alhat": get_lander("alhat"),  # 4 pads
    "tripod": custom_lander("alhat", n_pads=3),
}


@pytest.mark.parametrize("definition", ["plane", "pads"])
@pytest.mark.parametrize("name", list(LANDERS))
def test_fast_equals_brute_force(definition, name):
    lander = LANDERS[name]
    z = example_dem(128, 0.1, seed=11)[:70, :72]
    fast = compute_truth(z, 0.1, lander, definition)
    rng = np.random.default_rng(0)
    centres = [(int(r), int(c)) for r, c in rng.integers(0, [70, 72], size=(150, 2))]
    slope, rough = reference_truth(z, 0.1, lander, definition, centres)
    for n, (r, c) in enumerate(centres):
        if np.isnan(slope[n]):
            assert not fast.valid[r, c]
            continue
        assert fast.valid[r, c]
        assert abs(fast.slope_deg[r, c] - slope[n]) < 2e-3, (r, c)
        assert abs(fast.roughness_m[r, c] - rough[n]) < 2e-4, (r, c)
    assert np.isfinite(slope).sum() > 20
