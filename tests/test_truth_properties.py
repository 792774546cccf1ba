"""Property tests of the truth invariants (hypothesis): a datum offset changes nothing, and
rotating the DEM by 90 degrees rotates the maps; pads-v2 also on tie-rich terrain (flat ground
with quantised rocks, where resting facets tie), checked against the brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.truth.reference import reference_truth

GSD = 0.1
LANDER = get_lander("alhat")  # 3 m footprint: 31 px at 0.1 m


def rocky_flat(seed: int, n_rocks: int, quantum_m: float, size: int = 56) -> np.ndarray:
    """Flat ground with half-ellipsoid rocks, heights rounded to ``quantum_m`` (ties abound)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float64)
    z = np.zeros((size, size))
    for _ in range(n_rocks):
        r0, c0 = rng.uniform(0, size, 2)
        d = rng.uniform(2, 12)  # px
        h = rng.uniform(0.05, 0.6)
        q = 1 - ((yy - r0) ** 2 + (xx - c0) ** 2) / (d / 2) ** 2
        z = np.maximum(z, h * np.sqrt(np.clip(q, 0, None)))
    tilt = rng.uniform(-0.05, 0.05, 2)  # a gentle slope
    z = z + tilt[0] * yy * GSD + tilt[1] * xx * GSD
    return (np.round(z / quantum_m) * quantum_m).astype(np.float32)


terrains = st.builds(
    rocky_flat, seed=st.integers(0, 10_000), n_rocks=st.integers(0, 12),
    quantum_m=st.sampled_from([0.01, 0.05, 0.1]),
)  # fmt: skip
DEFS = ["plane", "pads-v2"]


def _same(a, b) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(a.valid, b.valid)
    v = a.valid
    np.testing.assert_allclose(a.slope_deg[v], b.slope_deg[v], atol=2e-3)
    np.testing.assert_allclose(a.roughness_m[v], b.roughness_m[v], atol=2e-3)
    # safety may differ only where a value sits on its threshold within the tolerance
    near = (np.abs(a.slope_deg - LANDER.max_slope_deg) < 2e-3) | (
        np.abs(a.roughness_m - LANDER.max_roughness_m) < 2e-3
    )
    assert ((a.safe != b.safe) & ~near).sum() == 0


@pytest.mark.parametrize("definition", DEFS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(z=terrains, offset=st.floats(-3000.0, 3000.0))
def test_datum_offset_changes_nothing(definition, z, offset):
    # float64 heights: a float32 DEM 3 km up has 0.2 mm steps, itself a change of the terrain
    _same(compute_truth(z, GSD, LANDER, definition),
          compute_truth(z.astype(np.float64) + offset, GSD, LANDER, definition))  # fmt: skip


@pytest.mark.parametrize("definition", DEFS)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(z=terrains, k=st.integers(1, 3))
def test_rotating_the_dem_rotates_the_maps(definition, z, k):
    a = compute_truth(z, GSD, LANDER, definition)
    b = compute_truth(np.rot90(z, k).copy(), GSD, LANDER, definition)
    rotated = type(a)(*(np.rot90(m, k) for m in (a.slope_deg, a.roughness_m, a.valid, a.safe)))
    _same(rotated, b)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(z=terrains)
def test_pads_v2_equals_the_brute_force_reference_on_ties(z):
    fast = compute_truth(z, GSD, LANDER, "pads-v2")
    centres = [(int(r), int(c)) for r, c in np.argwhere(fast.valid)[::7]]
    slope, rough = reference_truth(z, GSD, LANDER, "pads-v2", centres)
    got_s = np.array([fast.slope_deg[r, c] for r, c in centres])
    got_r = np.array([fast.roughness_m[r, c] for r, c in centres])
    np.testing.assert_allclose(got_s, slope, atol=2e-3)
    np.testing.assert_allclose(got_r, rough, atol=2e-3)


def test_pads_v1_tie_picks_one_facet_v2_takes_the_worst():
    """On flat ground with one quantised rock under one pad the centre lies on the hull edge
    of two mirror-image facets: v1 keeps one of them (whichever rounding favours), v2 the
    worse roughness of the two; v2 is never below v1."""
    z = rocky_flat(7, 6, 0.05)
    v1 = compute_truth(z, GSD, LANDER, "pads")
    v2 = compute_truth(z, GSD, LANDER, "pads-v2")
    v = v1.valid
    assert (v2.roughness_m[v] >= v1.roughness_m[v] - 1e-6).all()
    np.testing.assert_allclose(v2.slope_deg[v], v1.slope_deg[v], atol=1e-5)


_TRUTH_BITS = """
import hashlib, sys
import numpy as np
from hdabench.datasets.demo import example_dem
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
z = example_dem(160, 0.1, seed=3)
for d in ("plane", "pads", "pads-v2"):
    t = compute_truth(z, 0.1, get_lander("nova-c"), d)
    print(d, *(hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]
               for a in (t.slope_deg, t.roughness_m, t.safe)))
from hdabench.datasets.catalog import get_suite
from hdabench.synth.scene_gen import generate_scene
s = generate_scene(get_suite("synth-moon-tiny").specs()[0][0])  # terrain, render, shadow, truth
print("scene", *(hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]
                 for a in (s.image, s.truth.dem_m, s.truth.shadow, s.truth.slope_deg, s.truth.roughness_m)))
"""


def test_truth_bits_do_not_depend_on_the_cpu() -> None:
    """The same truth and scene, bit for bit, from numba kernels compiled for this CPU and
    for a generic x86-64 without FMA or wide vectors, with OpenCV's AVX code paths off in
    the second run (a suite's sha256 must not depend on the machine that built it)."""
    import os
    import platform
    import subprocess
    import sys

    if platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip(f"the CPU targets compared are x86-64 ones; this machine is {platform.machine()}")
    runs = []
    for cpu in (None, "generic"):
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CPU_NAME"}
        if cpu:
            env["NUMBA_CPU_NAME"] = cpu
            env["OPENCV_CPU_DISABLE"] = "AVX2,FP16,AVX"
        out = subprocess.run([sys.executable, "-c", _TRUTH_BITS], env=env, capture_output=True, text=True,
                             check=True, timeout=600)  # fmt: skip
        runs.append(out.stdout)
    assert runs[0] == runs[1] and runs[0].count("\n") == 4, runs
