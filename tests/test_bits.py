"""The same suite is the same bits on every CPU (issues 21 and 35).

* :mod:`hdabench.util.fixedmath` gives numpy's baseline bits (its loops with every CPU dispatch
  switched off) whatever this CPU dispatches to;
* :mod:`hdabench.util.fixedla` gives the bits of OpenBLAS's Haswell kernels (which made the
  published suites) without BLAS;
* the generator, renderer, truth and ingest's augmentation call no inexact numpy ufunc, no
  ``**`` and no BLAS or LAPACK on arrays (those dispatch on the CPU: AVX-512 kernels and
  SVML, OpenBLAS core types): an AST scan of their source (:mod:`bits_scan`), which works
  on any CPU;
* golden per-layer hashes of one small scene (the pixels and feature tables, not the file
  bytes, so a GDAL version that compresses otherwise is not taken for a CPU): a CPU, a
  numpy or a libm that changes a scene's bits fails here, naming the layers.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import bits_scan
import numpy as np
import pytest

from hdabench.io.scene_io import read_scene
from hdabench.util import fixedmath as fm

ROOT = Path(__file__).resolve().parents[1]
FUNCS = ("exp", "log10", "power", "sin", "cos", "arctan", "arccos", "log", "arctan2")


def _inputs(dtype: type) -> dict[str, tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(7)
    x = rng.uniform(-20, 20, 50_000).astype(dtype)
    p = rng.uniform(1e-6, 50, 50_000).astype(dtype)
    u = rng.uniform(-1, 1, 50_000).astype(dtype)
    return {"exp": (x,), "log10": (p,), "power": (p, np.full_like(p, -1.7)), "sin": (x,), "cos": (x,),
            "arctan": (x,), "arccos": (u,), "log": (p,), "arctan2": (x, u)}  # fmt: skip


BASELINE = """
import hashlib, sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_bits import _inputs
for dt in (np.float64, np.float32):
    for name, args in _inputs(dt).items():
        print(dt.__name__, name, hashlib.sha256(getattr(np, name)(*args).tobytes()).hexdigest())
"""


def test_fixedmath_gives_numpys_baseline_bits():
    import numpy._core._multiarray_umath as um

    features = " ".join(f for f in um.__cpu_dispatch__ if um.__cpu_features__.get(f))
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": features}
    r = subprocess.run([sys.executable, "-c", BASELINE.format(tests=str(ROOT / "tests"))], env=env,
                       capture_output=True, text=True, check=True)  # fmt: skip
    want = {tuple(line.split()[:2]): line.split()[2] for line in r.stdout.splitlines()}
    got = {}
    for dt in (np.float64, np.float32):
        for name, args in _inputs(dt).items():
            out = getattr(fm, name)(*args)
            assert out.dtype == dt, (name, out.dtype)
            got[(dt.__name__, name)] = hashlib.sha256(out.tobytes()).hexdigest()
    assert got.keys() == want.keys() and len(got) == 2 * len(FUNCS)
    differ = sorted(k for k in got if got[k] != want[k])
    assert not differ, f"fixedmath differs from numpy's baseline loops in {differ}"


GEOM = """
import hashlib
import numpy as np
x = np.random.default_rng(5).uniform(1e-3, 60, 50_000)
for e in (3.0, -2.0, 1.5, -3.0):
    for dt in (np.float64, np.float32):
        print("power", e, dt.__name__, hashlib.sha256((x.astype(dt) ** dt(e)).tobytes()).hexdigest())
for a, b in ((0.5, 300.0), (1.0, 1000.0), (0.137, 42.5)):
    print("geomspace", a, b, hashlib.sha256(np.geomspace(a, b, 2048).tobytes()).hexdigest())
"""


def test_fixedmath_powers_and_geomspace_give_numpys_baseline_bits():
    import numpy._core._multiarray_umath as um

    features = " ".join(f for f in um.__cpu_dispatch__ if um.__cpu_features__.get(f))
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": features}
    want = subprocess.run([sys.executable, "-c", GEOM], env=env, capture_output=True, text=True, check=True)
    x = np.random.default_rng(5).uniform(1e-3, 60, 50_000)
    got = []
    for e in (3.0, -2.0, 1.5, -3.0):
        for dt in (np.float64, np.float32):
            out = fm.power(x.astype(dt), dt(e))
            got.append(f"power {e} {dt.__name__} {hashlib.sha256(out.tobytes()).hexdigest()}")
    for a, b in ((0.5, 300.0), (1.0, 1000.0), (0.137, 42.5)):
        got.append(f"geomspace {a} {b} {hashlib.sha256(fm.geomspace(a, b, 2048).tobytes()).hexdigest()}")
    assert got == want.stdout.splitlines()


def test_the_path_of_a_suites_bits_calls_nothing_that_dispatches_on_the_cpu():
    """The AST scan of :mod:`bits_scan` over the generator, renderer, truth and ingest's
    augmentation: no ``**`` or inexact numpy ufunc on arrays (those go through fixedmath),
    no BLAS or LAPACK (small linear algebra goes through fixedla). The scan, not a machine
    with AVX-512, is what protects the bits on a CPU without it."""
    found, used = bits_scan.scan()
    assert not found, "CPU-dispatched arithmetic on the path of a suite's bits:\n" + "\n".join(
        map(str, found)
    )
    stale = sorted(set(bits_scan.ALLOWED) - used)
    assert not stale, f"allowlist entries that match nothing any more (remove them): {stale}"
    files = {p.relative_to(ROOT).as_posix() for p in bits_scan.path_files()}
    assert len(files) >= 60, "the scan lost the files of the path"
    # what the listed modules import is on the path too (the closure found truth/dispersion.py)
    assert {"hdabench/truth/dispersion.py", "hdabench/model/scene.py", "loaders/regions.py"} <= files


# the two causes of issue 35 as 0.1.1's code had them, and what else the scan must catch
CAUGHT = {
    "return fraction * 10**TRASK_LOG10_C * d**-2.0": "**",
    "solve[k, t] = np.linalg.inv(a)": "np.linalg",
    "ok = abs(np.linalg.det(a)) < 1e-9": "np.linalg",
    "grid = np.geomspace(d_min, d_max, 2048)": "np.geomspace",
    "return R, -R @ c": "@",
    "c = -self.R.T @ self.t": "@",
    "y = np.tanh(x) + np.expm1(x) + np.log1p(x)": "np.tanh",
    "y = np.atan2(a, b)": "np.atan2",
    "y = np.pow(a, b)": "np.pow",
    "y = np.dot(a, b)": "np.dot",
    "y = a.dot(b)": ".dot",
    "y = np.matmul(a, b)": "np.matmul",
    "y = np.tensordot(a, b, 1)": "np.tensordot",
    "y = numpy.exp(a)": "np.exp",
    "a **= 1.5": "**=",
    "from numpy.linalg import inv": "numpy.linalg",
    "from numpy import sin": "sin",
    "y = np.einsum('ij,jk', a, b, optimize=True)": "einsum",
    "y = scipy.linalg.solve(a, b)": "scipy.linalg",
    "from scipy.ndimage import gaussian_filter": "gaussian_filter",
    "y = scipy.ndimage.gaussian_filter(a, 2.0)": "gaussian_filter",
    # what a review found passing the first scan (issue 35)
    "y = np.power.outer(a, b)": "np.power",
    "f = np.exp\ny = f(a)": "np.exp",
    "y = list(map(np.sin, a))": "np.sin",
    "y = np.emath.power(a, 1.5)": "np.emath",
    "y = np.lib.scimath.log(a)": "np.lib.scimath",
    "y = pow(a, 1.5)": "pow()",
    "y = operator.pow(a, b)": "operator.pow",
    "y = a.__rpow__(b)": "__rpow__",
    "y = np.ndarray.dot(a, b)": "np.ndarray.dot",
    "y = a.__rmatmul__(b)": "__rmatmul__",
    "y = np.vecdot(a, b)": "np.vecdot",
    "y = np.convolve(a, b)": "np.convolve",
    "y = np.cov(a)": "np.cov",
    "y = np.polyfit(x, a, 2)": "np.polyfit",
    "from scipy import linalg\ny = linalg.solve(a, b)": "linalg",
    "from scipy import ndimage as ndi\ny = ndi.gaussian_filter(a, 2.0)": "gaussian_filter",
    "import scipy.ndimage as snd\ny = snd.gaussian_filter(a, 2.0)": "gaussian_filter",
    "from skimage.filters import gaussian": "gaussian",
    "from scipy.special import logsumexp": "logsumexp",
    "from numpy import *": "import *",
}
NOT_CAUGHT = [
    "y = a ** 2 + b ** 0.5 - c ** -1",
    "y = 2.0 ** 10",
    "y = math.cos(x) ** 1.5",
    "y = float(g) ** 3",
    "y = np.sqrt(a) * np.hypot(a, b) / np.maximum(a, 1.0)",
    "y = fm.power(d, -2.0)",
    "y = np.einsum('ij,ij->i', a, b)",
    "y = fixedla.matvec(R, c)",
    "y = fixedfilters.gaussian_filter(a, 2.0)",
    '"""np.linalg.inv(a) and a ** 1.5 in a docstring"""',
    "y = a  # np.exp(a) @ b",
]


@pytest.mark.parametrize("code", sorted(CAUGHT))
def test_the_scan_catches(code):
    found, _ = bits_scan.scan_source("example.py", "import numpy\nimport numpy as np\nimport scipy\n" + code)
    assert found, f"the scan missed {code!r}"
    want = CAUGHT[code].lstrip(".").replace("numpy.", "np.")
    assert any(want in f"{f.what} {f.source}".replace("numpy.", "np.") for f in found), found


@pytest.mark.parametrize("code", NOT_CAUGHT)
def test_the_scan_lets_exact_and_scalar_arithmetic_pass(code):
    found, _ = bits_scan.scan_source("example.py", "import math\nimport numpy as np\n" + code)
    assert not found, f"the scan flagged {code!r}: {found}"


def test_the_inexact_list_comes_from_numpys_dispatch_information():
    names = bits_scan.inexact_names()
    # the functions issue 35 found differing on an AVX-512 CPU, and their numpy 2 aliases
    for name in (
        "power",
        "pow",
        "exp",
        "log",
        "arctan2",
        "atan2",
        "tanh",
        "expm1",
        "log1p",
        "sin",
        "cos",
        "log10",
    ):
        assert name in names, name
    for name in ("sqrt", "add", "multiply", "divide", "maximum", "floor", "hypot", "square", "reciprocal"):
        assert name not in names, name
    # a ufunc numpy starts to dispatch is reviewed before it passes: exact, or a known
    # transcendental (a numpy that dispatches something else fails here, naming it)
    unreviewed = bits_scan.dispatched_ufuncs() - bits_scan.EXACT - bits_scan.STATIC_INEXACT
    assert not unreviewed, f"numpy dispatches ufuncs nobody classified: {sorted(unreviewed)}"


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_exponents_the_scan_allows_are_exact_ufuncs(dtype):
    x = np.random.default_rng(3).uniform(1e-3, 50, 10_000).astype(dtype)
    exact = {2: np.square(x), 0.5: np.sqrt(x), -1: np.reciprocal(x), 1: +x, 0: np.ones_like(x)}
    for e in bits_scan.EXACT_EXPONENTS:
        assert np.array_equal(x**e, exact[int(e) if e != 0.5 else 0.5]), e


EXACT_CHECK = """
import hashlib, sys
import numpy as np
sys.path.insert(0, {tests!r})
import bits_scan
rng = np.random.default_rng(11)
for dt in (np.float64, np.float32):
    a = rng.uniform(-50, 50, 20_003).astype(dt)
    b = rng.uniform(0.5, 50, 20_003).astype(dt)
    for name in sorted(bits_scan.dispatched_ufuncs() & bits_scan.EXACT):
        f = getattr(np, name)
        if not isinstance(f, np.ufunc):
            continue
        args = (a, b)[: f.nin] if name != "ldexp" else (a, np.arange(20_003) % 7)
        try:
            out = f(*args)
        except TypeError:
            continue
        outs = out if isinstance(out, tuple) else (out,)
        print(dt.__name__, name, hashlib.sha256(b"".join(np.asarray(o).tobytes() for o in outs)).hexdigest())
    for red in ("add", "maximum", "minimum"):
        for m in (a[:20_000].reshape(-1, 4), a, a[:20_000].reshape(-1, 1000)):
            r = getattr(np, red).reduce(m, axis=-1)
            print(dt.__name__, red + ".reduce", m.shape, hashlib.sha256(r.tobytes()).hexdigest())
"""


def test_the_ufuncs_reviewed_as_exact_give_the_same_bits_with_the_dispatch_off():
    """What the scan lets pass must not depend on the CPU: every dispatched ufunc of
    :data:`bits_scan.EXACT` gives the same bits with numpy's dispatch switched off (on this
    CPU: on an AVX-512 one this checks the AVX-512 loops)."""
    import numpy._core._multiarray_umath as um

    features = " ".join(f for f in um.__cpu_dispatch__ if um.__cpu_features__.get(f))
    code = EXACT_CHECK.format(tests=str(ROOT / "tests"))
    on = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": features}
    off = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout
    assert len(on.splitlines()) > 40
    differ = [a.rsplit(" ", 1)[0] for a, b in zip(on.splitlines(), off.splitlines(), strict=True) if a != b]
    assert not differ, f"ufuncs reviewed as exact differ with numpy's dispatch off: {differ}"


# sha256 of the pixels of each layer (C order, native dtype) and of the feature tables
# (x, y, diameter stacked) of scene 0 of the tests' small synth-moon-v1 variant
GOLDEN = {
    "image": "1a7e1853bdfa6959b0eb7cb0efa1a202355ecf14b77b07244224cf76630db46d",
    "dem_m": "56fc844f431b058cec64100a893710e214a93e28b7cc4931acb09e35fd9f982a",
    "slope_deg": "304ec48021f56842438983f857e32e6bcdfcd07542bd477e563fd93b41dac73c",
    "roughness_m": "e6bc7649ad26cff3fc9a72d99d8a242562c044ad28ce75a5a0e1ed98fd7c3872",
    "shadow": "96ae169f7e7a2917e4d3e0f77d5d5aa933b332c1f6ba16d3bed4283b652362a6",
    "valid": "c524c936e555a2a184d4956fd026b12d44026f65d3e23e2103bb195814d3be42",
    "safe": "26999348d11fcd7ddac5343cd6399eb7900ec1e811235ac8a861b1b511e19271",
    "craters": "c66a3588110d037cbcfb73432957f44d869141c5d5f653e72d4b4332c1116939",
    "rocks": "f614238138d9f1fd16b35f52fb9a1c49739eac6b24793ddfd2cb621fa80375e4",
}


def test_golden_layer_hashes_of_one_small_scene(mini_build):
    folder, _ = mini_build
    sid = json.loads((folder / "suite.json").read_text())["scenes"][0]["id"]
    assert sid == "synth-moon-v1-000-rocky-mare-e10"
    s = read_scene(folder / "scenes" / sid)
    t = s.truth
    layers = {
        "image": s.image, "dem_m": t.dem_m, "slope_deg": t.slope_deg, "roughness_m": t.roughness_m,
        "shadow": t.shadow, "valid": t.valid, "safe": t.safe,
        "craters": np.stack([s.craters.x, s.craters.y, s.craters.diameter_m]),
        "rocks": np.stack([s.rocks.x, s.rocks.y, s.rocks.diameter_m]),
    }  # fmt: skip
    got = {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest() for k, v in layers.items()}
    differ = [k for k in GOLDEN if got[k] != GOLDEN[k]]
    if differ:
        pytest.fail(
            f"scene {sid} has other bits on this machine in {', '.join(differ)}: the generator is not "
            "CPU-independent here (run benchmarks/dispatch_check.py to find the dispatch), or a change "
            "made another scene, which is a new generator version"
        )
