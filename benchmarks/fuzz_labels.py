"""Label fuzzing (issue 13): ``--n`` mutants of the real labels in ``../shared/realdata``
through ``hdabench info --json``, with counts by outcome.

    .venv/bin/python benchmarks/fuzz_labels.py [--n 10000] [--start 0] [--limit-s 30]

Goal: 10,000 inputs, 0 tracebacks, 0 hangs over 30 s, 0 runs over 2 GB. The mutators and
the outcomes are described in ``tests/label_fuzz.py``; a case is reproduced from its
number alone (``--start K --n 1``). Memory: the peak resident size of this one process
after every case, which bounds the memory of each.
"""

from __future__ import annotations

import argparse
import collections
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from label_fuzz import REALDATA, run_case, sources

GOAL_N = 10_000
GOAL_MB = 2048


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=GOAL_N)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--limit-s", type=int, default=30)
    a = ap.parse_args()
    srcs = sources(REALDATA)
    if not srcs:
        sys.exit(f"no real products under {REALDATA}: the fuzzer mutates them")
    counts: collections.Counter[str] = collections.Counter()
    worst: list[str] = []
    slowest = (0.0, "")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for case in range(a.start, a.start + a.n):
            c0 = time.perf_counter()
            outcome, detail = run_case(case, srcs, Path(tmp), a.limit_s)
            dt = time.perf_counter() - c0
            slowest = max(slowest, (dt, detail))
            counts[outcome] += 1
            if outcome not in ("ok", "error"):
                worst.append(detail)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    took = time.perf_counter() - t0
    print(f"{a.n} mutants of {len(srcs)} real labels in {took:.0f} s (goal {GOAL_N} inputs)")
    for outcome in ("ok", "error", "traceback", "hang", "bad-json", "long-error"):
        print(f"  {outcome:<11} {counts[outcome]:>6}")
    print(f"slowest case  {slowest[0]:.2f} s (limit {a.limit_s} s): {slowest[1][:120]}")
    print(f"peak memory   {peak_mb:.0f} MB (goal < {GOAL_MB} MB; ratio {peak_mb / GOAL_MB:.2f})")
    for d in worst[:20]:
        print("  ", d)


if __name__ == "__main__":
    main()
