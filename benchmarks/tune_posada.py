"""Choose posada's free parameters on the train split (never on test), report val.

    .venv/bin/python benchmarks/tune_posada.py [--suite synth-moon-v1]

Grid over the parameters the thesis leaves to the frame (quadtree split range,
smallest free leaf, VFDE dispersion multiple, per-pixel dark mask). Objective on
train: p_safe_top1 - false_safe_rate (the primary rank metric, penalised by the
safety-critical one). Prints every configuration's train figures, then the best
one's val figures.
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
from pathlib import Path

from hdabench.harness.evaluate import evaluate

GRID = {
    "quadtree_range": (0.4, 0.55, 0.7),
    "free_leaf_px": (4, 8),
    "dispersion_sigmas": (0.0, 1.0),
    "pixel_dark_mask": (True, False),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="synth-moon-v1")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for n, values in enumerate(itertools.product(*GRID.values())):
            params = dict(zip(GRID, values, strict=True))
            s = evaluate(
                "posada", a.suite, "train", a.workers, Path(d), f"c{n}", params=params, log=lambda m: None
            ).summary
            obj = s["p_safe_top1"] - s["false_safe_rate"]
            rows.append((obj, params, s))
            print(
                f"{obj:7.3f}  p_safe_top1={s['p_safe_top1']:.3f} fsr={s['false_safe_rate']:.3f} "
                f"recall={s['safe_recall']:.3f} top1={s['top1_safe_rate']:.3f}  {params}",
                flush=True,
            )
        best = max(rows, key=lambda r: r[0])
        v = evaluate(
            "posada", a.suite, "val", a.workers, Path(d), "best-val", params=best[1], log=lambda m: None
        ).summary
    print(f"best on train: {best[1]}")
    print(
        f"val: p_safe_top1={v['p_safe_top1']:.3f} fsr={v['false_safe_rate']:.3f} "
        f"recall={v['safe_recall']:.3f} top1={v['top1_safe_rate']:.3f}"
    )


if __name__ == "__main__":
    main()
