"""Benchmark of the evaluation harness: its overhead over a method's own time, and `random` speed.

    .venv/bin/python benchmarks/bench_eval.py [--suite synth-moon-v1] [--sleep 0.5]

1. A method that sleeps a known time per scene runs over the whole suite (all splits);
   the harness overhead is (wall time - sum of method times) / sum of method times,
   against the 5 % goal.
2. ``random`` over the whole suite, wall time against the 30 s goal.
The suite must be built (``hdabench build synth-moon-v1``).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hdabench.harness.evaluate import evaluate

SLEEPER = """
import time
import numpy as np
from hdabench.methods.contract import Detection

SLEEP_S = {sleep!r}


def method(scene):
    time.sleep(SLEEP_S)
    return Detection(np.ones(scene.shape, np.float32), ((10.0, 10.0, 1.0),))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--sleep", type=float, default=0.5)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        sleeper = Path(d) / "sleeper.py"
        sleeper.write_text(SLEEPER.format(sleep=a.sleep))
        t0 = time.perf_counter()
        res = evaluate(str(sleeper), a.suite, split="all", out=Path(d) / "r1", log=lambda m: None)
        wall = time.perf_counter() - t0
        own = float(res.table["time_s"].sum())
        t0 = time.perf_counter()
        evaluate("random", a.suite, split="all", out=Path(d) / "r2", log=lambda m: None)
        wall_random = time.perf_counter() - t0
    n = len(res.table)
    print(f"{'measure':<34} {'value':>9} {'goal':>9} {'ratio':>7}")
    overhead = (wall - own) / own
    print(f"{'harness overhead (sleep method)':<34} {overhead:9.1%} {0.05:9.0%} {overhead / 0.05:7.2f}")
    print(f"{'  wall s / method s / scenes':<34} {wall:9.1f} {own:9.1f} {n:7d}")
    print(f"{'random over the suite (s)':<34} {wall_random:9.1f} {30.0:9.1f} {wall_random / 30:7.2f}")


if __name__ == "__main__":
    main()
