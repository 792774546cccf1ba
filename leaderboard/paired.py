"""Paired comparisons of adjacent ranks, and the shared ranks they give (issue 36).

Every complete run of a leaderboard group scored the same scenes, so two methods are compared
on those scenes, scene by scene: with ``d_i`` the difference of the primary metric on scene
``i`` (failed scenes carry their worst value, as in the mean),

* ``diff``: the mean of ``d_i``, which is the difference of the two runs' means;
* a 95 % **paired bootstrap** interval of it: the percentile interval of the mean of ``d``
  over 2000 resamples of the scenes (one index set for both runs; seed 0);
* a two-sided **paired permutation** (sign-flip) test of "no difference": the share of the
  2^n sign assignments of ``d`` (all of them for n <= 16 scenes, else 9999 drawn with seed 0,
  counted as ``(1 + k) / (1 + 9999)``) whose mean is at least as far from 0 as the observed
  one.

**Shared ranks.** Runs are ordered by the primary metric; walking down that order, a run
starts a new rank only when the test separates it from the run just above it (p < 0.05);
otherwise it shares that run's rank. So tied neighbours share a rank even where the first and
the last of a chain of ties would be told apart on their own (ties are not transitive; this
rule is the chain's, and says so). The rank printed is that of the first run of its tie
group (1, 1, 3, ...).

The primary metric is ``p_safe_landing`` (landing-v1, the landing track) where every complete
run of the group has it, else ``p_safe_query`` (hda-v2's divert-limited site queries) where
every one has that, else hda-v1's ``p_safe_top1``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any

import numpy as np

ALPHA = 0.05
N_BOOT = 2000
N_PERM = 9999
EXACT_UP_TO = 16  # scenes: up to this many, every sign assignment is enumerated


@dataclass(frozen=True)
class Paired:
    """One run against the next one down: mean difference, its interval, the p-value."""

    diff: float
    lo: float
    hi: float
    p: float
    n: int


def primary_of(rows: list[dict[str, Any]]) -> str:
    """The group's primary metric (module docstring)."""
    for name in ("p_safe_landing", "p_safe_query"):
        values = [r.get(name) for r in rows]
        if rows and all(isinstance(v, int | float) and v == v for v in values):  # v == v: not NaN
            return name
    return "p_safe_top1"


def scene_values(path: str, metric: str) -> dict[str, float]:
    """Per-scene values of ``metric`` in a run's ``scenes.csv`` (failed scenes with their worst)."""
    f = Path(path) / "scenes.csv"
    if not f.is_file():
        return {}
    return dict(_read_values(str(f), f.stat().st_mtime_ns, metric))


@functools.lru_cache(maxsize=512)
def _read_values(file: str, mtime_ns: int, metric: str) -> tuple[tuple[str, float], ...]:
    """One table's values, read once per version of the file (the Markdown, HTML and CSV of a
    group, its ranks and its fractions of the oracle all read the same tables)."""
    import pandas as pd

    t = pd.read_csv(file, dtype={"scene": str}, keep_default_na=False, na_values={"": [""]})
    if metric not in t or "scene" not in t:
        return ()
    return tuple((str(s), float(v)) for s, v in zip(t["scene"], t[metric], strict=True) if v == v)


def _sign_flip_p(d: np.ndarray, seed: int) -> float:
    obs = abs(d.mean())
    tol = 1e-12 * max(1.0, float(np.abs(d).max()))
    if d.size <= EXACT_UP_TO:
        signs = np.array(list(product((1.0, -1.0), repeat=d.size)))
        return float(np.mean(np.abs(signs @ d / d.size) >= obs - tol))
    signs = np.random.default_rng(seed).choice((1.0, -1.0), size=(N_PERM, d.size))
    k = int(np.sum(np.abs((signs * d).mean(axis=1)) >= obs - tol))
    return (1 + k) / (1 + N_PERM)


def compare(a: dict[str, float], b: dict[str, float], seed: int = 0) -> Paired | None:
    """``a`` against ``b`` on the scenes both have (None with none in common)."""
    common = sorted(set(a) & set(b))
    if not common:
        return None
    d = np.array([a[s] - b[s] for s in common], np.float64)
    idx = np.random.default_rng(seed).integers(0, d.size, size=(N_BOOT, d.size))
    means = d[idx].mean(axis=1)
    lo, hi = float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))
    return Paired(float(d.mean()), lo, hi, _sign_flip_p(d, seed), d.size)


def adjacent(rows: list[Any], metric: str) -> list[Paired | None]:
    """For each run but the last, its comparison with the next one down."""
    vals = [scene_values(r.path, metric) for r in rows]
    return [compare(vals[i], vals[i + 1]) for i in range(len(rows) - 1)]


def shared_ranks(pairs: list[Paired | None], alpha: float = ALPHA) -> list[int]:
    """Ranks of ``len(pairs) + 1`` ordered runs (module docstring); a missing comparison
    separates."""
    ranks = [1]
    for i, p in enumerate(pairs):
        tied = p is not None and p.p >= alpha
        ranks.append(ranks[-1] if tied else i + 2)
    return ranks


def of_oracle(rows: list[Any], metric: str) -> dict[int, float]:
    """Each run's ``metric`` as a fraction of the group's oracle run's on the same scenes (the
    mean of the run's per-scene values over the mean of the oracle's, on the scenes both
    have), by ``id(row)``; empty when the group has no oracle run, or its mean is 0."""
    oracle = next((r for r in rows if r.get("method") == "oracle"), None)
    if oracle is None:
        return {}
    ref = scene_values(oracle.path, metric)
    out = {}
    for r in rows:
        mine = scene_values(r.path, metric)
        common = sorted(set(mine) & set(ref))
        denom = float(np.mean([ref[s] for s in common])) if common else 0.0
        if denom > 0:
            out[id(r)] = float(np.mean([mine[s] for s in common])) / denom
    return out


def _fractions_text(rows: list[Any], metric: str) -> str:
    frac = of_oracle(rows, metric)
    if not frac:
        return ""
    parts = [f"{r.get('method')} ({Path(r.path).name}) {frac[id(r)]:.3f}" for r in rows if id(r) in frac]
    return f"As a fraction of the oracle's {metric} on the same scenes: " + "; ".join(parts) + "."


def describe(p: Paired | None) -> str:
    """``+0.012 [-0.020, 0.044], p 0.41`` (or ``no common scenes``)."""
    if p is None:
        return "no common scenes"
    return f"{p.diff:+.3f} [{p.lo:+.3f}, {p.hi:+.3f}], p {p.p:.3g} (n {p.n})"


def render_html(rows: list[Any], metric: str, pairs: list[Paired | None]) -> str:
    """The comparisons of one group as an HTML table ('' for fewer than two runs)."""
    import html

    if len(rows) < 2:
        return ""
    body = []
    for i, p in enumerate(pairs):
        a, b = rows[i], rows[i + 1]
        names = f"{a.get('method')} ({Path(a.path).name}) − {b.get('method')} ({Path(b.path).name})"
        sep = "yes" if p is not None and p.p < ALPHA else "no"
        body.append(f"<tr><td>{html.escape(names)}</td><td>{html.escape(describe(p))}</td><td>{sep}</td></tr>")
    return (
        f"<p class='note'>Paired comparisons of adjacent ranks on {html.escape(metric)}: difference, 95 % "
        "paired bootstrap interval, sign-flip permutation p; a shared rank where p &gt;= 0.05.</p>"
        "<table class='paired'><thead><tr><th>runs</th><th>difference</th><th>separated</th></tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table>"
        f"<p class='note'>{html.escape(_fractions_text(rows, metric))}</p>"
    )


def render_md(rows: list[Any], metric: str, pairs: list[Paired | None]) -> str:
    """The comparisons of one group as a Markdown table (''  for fewer than two runs)."""
    if len(rows) < 2:
        return ""
    out = [f"Paired comparisons of adjacent ranks on `{metric}` (difference, 95 % paired bootstrap "
           "interval, sign-flip permutation p; a shared rank where p >= 0.05):", "",
           "| runs | difference | separated |", "|---|---|---|"]  # fmt: skip
    for i, p in enumerate(pairs):
        a, b = rows[i], rows[i + 1]
        sep = "yes" if p is not None and p.p < ALPHA else "no"
        out.append(f"| {a.get('method')} ({Path(a.path).name}) − {b.get('method')} ({Path(b.path).name}) "
                   f"| {describe(p)} | {sep} |")  # fmt: skip
    frac = _fractions_text(rows, metric)
    if frac:
        out += ["", frac]
    return "\n".join(out)
