"""Does a suite build to the same bits with every CPU dispatch switched? (issue 21)

Builds one small suite (default ``synth-moon-tiny``; ``--descent`` adds a two-scene,
two-frame descent suite) in a fresh process per setting, each CPU-dispatching layer held to
one code path by its own switch:

* numpy's SIMD loops: ``NPY_DISABLE_CPU_FEATURES`` (every dispatched feature this CPU has,
  its AVX-512 targets alone, as on an AVX2 machine, and the AVX2/FMA3 group alone), so the
  baseline loops run;
* OpenBLAS: ``OPENBLAS_CORETYPE`` (Prescott = SSE3 kernels, Haswell = AVX2);
* OpenCV: ``OPENCV_CPU_DISABLE`` of its dispatched features (and ``cv2.setUseOptimized(False)``);
* numba: ``NUMBA_CPU_NAME=generic`` (no host-specific instructions);
* all of them at once.

and prints, per setting, the suite's sha256 and every layer whose sha256 differs from the
default build's: ``python benchmarks/dispatch_check.py``. The exit status is 1 when any
setting gives other bits.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

BUILD = """
import sys
{pre}
from dataclasses import replace
from hdabench.datasets.build import build_suite
from hdabench.datasets.catalog import get_suite
from hdabench.synth.classes import MOON_CLASSES
build_suite(replace(get_suite(sys.argv[1]){override}), sys.argv[2], workers=1, log=lambda m: None)
"""


def _numpy_features() -> list[str]:
    import numpy as np

    found = np._core._multiarray_umath.__cpu_dispatch__  # type: ignore[attr-defined]
    have = np._core._multiarray_umath.__cpu_features__  # type: ignore[attr-defined]
    return [f for f in found if have.get(f)]


def _settings() -> dict[str, tuple[dict[str, str], str]]:
    np_all = " ".join(_numpy_features())
    # an AVX2 machine's numpy: this CPU's dispatch less its AVX-512 targets (nothing to switch off elsewhere)
    avx512 = " ".join(f for f in _numpy_features() if "AVX512" in f or f == "X86_V4")
    cv = "SSE4_1 SSE4_2 POPCNT AVX FP16 AVX2 FMA3 AVX_512F AVX512_COMMON AVX512_SKX AVX512_CLX"
    off_cv = "import cv2; cv2.setUseOptimized(False)"
    every = {"NPY_DISABLE_CPU_FEATURES": np_all, "OPENBLAS_CORETYPE": "Prescott",
             "OPENCV_CPU_DISABLE": cv.replace(" ", ","), "NUMBA_CPU_NAME": "generic"}  # fmt: skip
    return {
        "default": ({}, ""),
        "numpy baseline loops": ({"NPY_DISABLE_CPU_FEATURES": np_all}, ""),
        "numpy as on AVX2": ({"NPY_DISABLE_CPU_FEATURES": avx512} if avx512 else {}, ""),
        "numpy without AVX2/FMA3": ({"NPY_DISABLE_CPU_FEATURES": "AVX2 FMA3 X86_V3"}, ""),
        "OpenBLAS Prescott": ({"OPENBLAS_CORETYPE": "Prescott"}, ""),
        "OpenBLAS Haswell": ({"OPENBLAS_CORETYPE": "Haswell"}, ""),
        "OpenCV unoptimised": ({"OPENCV_CPU_DISABLE": cv.replace(" ", ",")}, off_cv),
        "numba generic CPU": ({"NUMBA_CPU_NAME": "generic"}, ""),
        "all switched": (every, off_cv),
    }


def _machine() -> str:
    """What this machine dispatches to by default: numpy's SIMD targets, OpenBLAS's kernel,
    whether numba vectorises with Intel's SVML (it does when the icc_rt package is installed)."""
    import numba
    from threadpoolctl import threadpool_info

    blas = [i.get("architecture") for i in threadpool_info() if i.get("user_api") == "blas"]
    env = os.environ.get("OPENBLAS_CORETYPE")
    kernel = blas[0] if blas else "?"
    where = f" (OPENBLAS_CORETYPE={env} here; the default row unsets it)" if env else ""
    svml = "on" if numba.config.USING_SVML else "off"
    simd = " ".join(_numpy_features()) or "nothing"
    return f"numpy dispatches {simd}; OpenBLAS kernel {kernel}{where}; numba SVML {svml}"


def _layers(folder: Path) -> dict[str, str]:
    out = {}
    for sj in sorted(folder.glob("scenes/*/scene.json")):
        meta = json.loads(sj.read_text(encoding="utf-8"))
        for rel, h in meta["sha256"].items():
            out[f"{sj.parent.name}/{rel}"] = h
        out[f"{sj.parent.name}/scene.json"] = hashlib.sha256(sj.read_bytes()).hexdigest()
    return out


def build(suite: str, out: Path, env: dict[str, str], pre: str, override: str) -> tuple[str, dict[str, str]]:
    """Build ``suite`` into ``out`` in a fresh process with ``env`` added; its sha256 and layers."""
    e = {**os.environ, **env}
    for k in ("NPY_DISABLE_CPU_FEATURES", "OPENBLAS_CORETYPE", "OPENCV_CPU_DISABLE", "NUMBA_CPU_NAME"):
        if k not in env:
            e.pop(k, None)
    code = BUILD.format(pre=pre, override=override)
    r = subprocess.run([sys.executable, "-c", code, suite, str(out)], env=e, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"build failed with {env}:\n{r.stderr[-3000:]}")
    meta = json.loads((out / "suite.json").read_text(encoding="utf-8"))
    return str(meta["sha256"]), _layers(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="synth-moon-tiny")
    ap.add_argument("--descent", action="store_true", help="also a 2-scene, 2-frame descent suite")
    args = ap.parse_args()
    jobs = [(args.suite, "")]
    if args.descent:
        jobs.append((
            "synth-moon-descent-v1",
            ', **{"size": 256, "frames": 2, "frame_px": 256, "replicates": 1, '
            '"sun_elevations_deg": (10.0,), "classes": MOON_CLASSES[1:3]}',
        ))  # fmt: skip
    differs = False
    print(_machine())
    with tempfile.TemporaryDirectory() as tmp:
        for suite, override in jobs:
            ref_sha, ref = "", {}
            print(f"== {suite}")
            for name, (env, pre) in _settings().items():
                where = Path(tmp) / f"{suite}-{len(ref)}-{abs(hash(name))}"
                sha, layers = build(suite, where, env, pre, override)
                if name == "default":
                    ref_sha, ref = sha, layers
                diff = sorted(k for k in set(ref) | set(layers) if ref.get(k) != layers.get(k))
                differs |= bool(diff)
                kinds = sorted({k.split("/", 1)[1] for k in diff if k.split("/", 1)[1] != "scene.json"})
                same = sha == ref_sha and not diff
                verdict = "same bits" if same else f"DIFFERS in {', '.join(kinds) or 'scene.json'}"
                print(f"{name:<26} sha256 {sha[:12]}  {verdict}")
    return 1 if differs else 0


if __name__ == "__main__":
    sys.exit(main())
