"""Fixed-order small linear algebra (:mod:`hdabench.util.fixedla`) and the Gaussian filter of
:mod:`hdabench.util.fixedfilters` (issue 35).

Three ways: exact rational arithmetic (the fused multiply-add is rounded once, the inverse of
an integer matrix is within an ulp or two of adj/det), invariants (A inv(A) = I), and the
implementations they stand in for: numpy with OpenBLAS's Haswell kernel forced (which made
the published suites; run where the CPU has AVX2 and FMA), and scipy's gaussian_filter with
numpy's SIMD dispatch switched off."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from hdabench.util import fixedfilters, fixedla

HAS_AVX2_FMA = Path("/proc/cpuinfo").is_file() and all(
    f" {flag}" in Path("/proc/cpuinfo").read_text() for flag in ("avx2", "fma")
)


def test_fma_is_rounded_once() -> None:
    a, b, c = 1.0 + 2.0**-30, 1.0 - 2.0**-30, -1.0
    assert fixedla.fma(a, b, c) == float(Fraction(a) * Fraction(b) + Fraction(c)) == -(2.0**-60)
    assert a * b + c == 0.0  # two roundings lose it


def test_inv3_inverts_and_is_close_to_the_exact_inverse_of_an_integer_matrix() -> None:
    rng = np.random.default_rng(4)
    for _ in range(300):
        a = np.column_stack([np.ones(3), rng.integers(-40, 41, (3, 2))]).astype(np.float64)
        det = round(fixedla.det3(a))
        if det == 0:
            continue
        assert det == round(np.linalg.det(a))
        inv = fixedla.inv3(a)
        assert np.allclose(a @ inv, np.eye(3), atol=1e-12)
        adj = np.array([[Fraction(int(v)) for v in row] for row in a])
        exact = [[float(x) for x in row] for row in _exact_inverse(adj)]
        assert np.allclose(inv, exact, rtol=1e-13, atol=1e-15)


def _exact_inverse(m: np.ndarray) -> list[list[Fraction]]:
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    cof = [[e * i - f * h, c * h - b * i, b * f - c * e], [f * g - d * i, a * i - c * g, c * d - a * f],
           [d * h - e * g, b * g - a * h, a * e - b * d]]  # fmt: skip
    return [[x / det for x in row] for row in cof]


def test_inv3_refuses_a_singular_matrix() -> None:
    with pytest.raises(ZeroDivisionError):
        fixedla.inv3(np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [1.0, 0.0, 1.0]]))


def test_products_and_norms_are_the_plain_ones_to_rounding() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        a, b, v = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
        assert np.allclose(fixedla.matvec(a, v), a @ v, rtol=1e-14, atol=1e-14)
        assert np.allclose(fixedla.tmatvec(a, v), a.T @ v, rtol=1e-14, atol=1e-14)
        assert np.allclose(fixedla.matmul3(a, b), a @ b, rtol=1e-14, atol=1e-14)
        assert fixedla.norm(v) == pytest.approx(float(np.sqrt(np.sum(v * v))), rel=1e-15)
    with pytest.raises(ValueError, match="3 x 3"):
        fixedla.matvec(np.eye(4), np.ones(4))


NUMPY = """
import json, sys
import numpy as np
rng = np.random.default_rng(9)
out = []
for _ in range(300):
    a, b, v = rng.normal(size=(3, 3)) * 7, rng.normal(size=(3, 3)), rng.normal(size=3) * 900
    q = rng.normal(size=4)
    out.append({"a": a.tolist(), "b": b.tolist(), "v": v.tolist(), "q": q.tolist(), "av": (a @ v).tolist(),
                "atv": (a.T @ v).tolist(), "ab": (a @ b).tolist(), "aa": (a @ a).tolist(),
                "n3": float(np.linalg.norm(v)), "n4": float(np.linalg.norm(q))})
pads = []
for d in json.loads(sys.argv[1]):
    a = np.array(d, dtype=np.float64)
    pads.append(np.linalg.inv(a).tolist())
print(json.dumps({"prod": out, "pads": pads}))
"""


@pytest.mark.skipif(not HAS_AVX2_FMA, reason="forcing OpenBLAS's Haswell kernel needs AVX2 and FMA")
def test_fixedla_gives_the_bits_of_openblas_haswell_kernels() -> None:
    """What the published suites were built with, on any CPU that can run that kernel."""
    pads = []
    for ring in (5, 9, 13, 14, 19, 20, 37, 61):
        for n in (3, 4, 6):
            az = np.deg2rad(np.arange(0, 360, 360 / n) + 7.0 * ring)
            pts = np.stack([np.trunc(ring * np.sin(az)), np.trunc(-ring * np.cos(az))], axis=1)
            for tri in itertools.combinations(range(n), 3):
                a = np.column_stack([np.ones(3), pts[list(tri), 0], pts[list(tri), 1]])
                if abs(fixedla.det3(a)) > 1e-9:
                    pads.append(a.tolist())
    env = {**os.environ, "OPENBLAS_CORETYPE": "Haswell"}
    cmd = [sys.executable, "-c", NUMPY, json.dumps(pads)]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    want = json.loads(r.stdout)
    for w in want["prod"]:
        a, b, v, q = (np.array(w[k]) for k in ("a", "b", "v", "q"))
        assert fixedla.matvec(a, v).tolist() == w["av"]
        assert fixedla.tmatvec(a, v).tolist() == w["atv"]
        assert fixedla.matmul3(a, b).tolist() == w["ab"] and fixedla.matmul3(a, a).tolist() == w["aa"]
        assert fixedla.norm3(v) == w["n3"] and fixedla.norm(q) == w["n4"]
    assert len(pads) > 50
    for a, inv in zip(pads, want["pads"], strict=True):
        assert fixedla.inv3(np.array(a)).tolist() == inv, a


GAUSS = """
import hashlib, sys
import numpy as np
from scipy.ndimage import gaussian_filter
x = np.random.default_rng(6).normal(size=(61, 47))
for sigma, mode in ((0.5, "nearest"), (1.3, "nearest"), (3.7, "reflect"), (0.31, "nearest")):
    for dt in (np.float64, np.float32):
        print(hashlib.sha256(gaussian_filter(x.astype(dt), sigma, mode=mode).tobytes()).hexdigest())
"""


def test_fixedfilters_gives_scipys_bits_as_numpys_baseline_loops_make_them() -> None:
    import numpy._core._multiarray_umath as um

    features = " ".join(f for f in um.__cpu_dispatch__ if um.__cpu_features__.get(f))
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": features}
    want = subprocess.run([sys.executable, "-c", GAUSS], env=env, capture_output=True, text=True, check=True)
    x = np.random.default_rng(6).normal(size=(61, 47))
    got = []
    for sigma, mode in ((0.5, "nearest"), (1.3, "nearest"), (3.7, "reflect"), (0.31, "nearest")):
        for dt in (np.float64, np.float32):
            out = fixedfilters.gaussian_filter(x.astype(dt), sigma, mode=mode)
            assert out.dtype == dt
            got.append(hashlib.sha256(out.tobytes()).hexdigest())
    assert got == want.stdout.split()
    assert np.array_equal(fixedfilters.gaussian_filter(x, 0.0), x)
