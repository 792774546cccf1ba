"""Leaderboard tables from result folders (``hdabench leaderboard``).

Every ``summary.json`` found under the given paths is one row; rows are grouped by
suite, split and metrics version (results of different suites or metric versions are
never ranked together) and ranked by ``p_safe_top1``, then by ``false_safe_rate``.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from hdabench.errors import InputError

COLUMNS = (
    ("method", "method", "{}"),
    ("method_version", "version", "{}"),
    ("n_scenes", "scenes", "{}"),
    ("n_failed", "failed", "{}"),
    ("p_safe_top1", "p_safe_top1 ↑", "{:.3f}"),
    ("false_safe_rate", "false_safe_rate ↓", "{:.3f}"),
    ("safe_recall", "safe_recall ↑", "{:.3f}"),
    ("auc", "auc ↑", "{:.3f}"),
    ("f1_unsafe", "f1_unsafe ↑", "{:.3f}"),
    ("top1_safe_rate", "top1_safe ↑", "{:.3f}"),
    ("precision_at_5", "precision@5 ↑", "{:.3f}"),
    ("margin_top1_m", "margin_top1_m ↑", "{:.2f}"),
    ("time_per_scene_s", "s/scene ↓", "{:.3f}"),
)


def collect(paths: list[str | Path]) -> list[dict[str, Any]]:
    """All run summaries under ``paths`` (folders searched recursively, or summary files)."""
    out = []
    for p in map(Path, paths):
        if not p.exists():
            raise InputError(f"{p}: no such results folder or file")
        files = [p] if p.is_file() else sorted(p.rglob("summary.json"))
        for f in files:
            try:
                s = json.loads(f.read_text(encoding="utf-8"))
            except (json.JSONDecodeError, UnicodeDecodeError) as err:
                raise InputError(f"{f}: not valid JSON ({err})") from None
            s["_path"] = str(f.parent)
            out.append(s)
    if not out:
        raise InputError(f"no summary.json under {', '.join(map(str, paths))}; run hdabench eval first")
    return out


def _groups(rows: list[dict[str, Any]]) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        key = (r.get("suite", "?"), r.get("split", "?"), r.get("metrics_version", "?"))
        groups.setdefault(key, []).append(r)
    for g in groups.values():
        g.sort(key=lambda r: (-r.get("p_safe_top1", 0.0), r.get("false_safe_rate", 1.0)))
    return groups


RECON_COLUMNS = (
    ("dem_rmse_m", "dem_rmse_m ↓", "{:.3f}"),
    ("dem_p95_abs_m", "dem_p95_abs_m ↓", "{:.3f}"),
    ("dem_coverage_lit", "dem_coverage_lit ↑", "{:.3f}"),
)


def _cell(r: dict[str, Any], key: str, fmt: str, named: bool = False) -> str:
    v = r.get(key, "")
    txt = fmt.format(v) if v != "" else ""
    if key == "method" and named:  # several runs of one method: say which run
        txt += f" ({Path(r['_path']).name})"
    return txt + (" (partial)" if key == "method" and r.get("partial") else "")


def render(rows: list[dict[str, Any]], fmt: str = "md") -> str:
    """The leaderboard as Markdown, HTML or CSV text."""
    groups = _groups(rows)
    parts = []
    for (suite, split, version), g in groups.items():
        cols = COLUMNS + (RECON_COLUMNS if any("recon-v1" in r.get("metric_groups", ()) for r in g) else ())
        head = [c[1] for c in cols]
        methods = [r.get("method") for r in g]
        body = [
            [_cell(r, k, f, methods.count(r.get("method")) > 1 and "_path" in r) for k, _, f in cols]
            for r in g
        ]
        if fmt == "md":
            parts.append(f"### {suite} [{split}], metrics {version}\n")
            parts.append("| rank | " + " | ".join(head) + " |")
            parts.append("|---:|" + "|".join("---" for _ in head) + "|")
            parts += [f"| {i + 1} | " + " | ".join(b) + " |" for i, b in enumerate(body)]
            parts.append("")
        elif fmt == "csv":
            if not parts:
                parts.append("suite,split,metrics_version,rank," + ",".join(k for k, _, _ in cols))
            parts += [f"{suite},{split},{version},{i + 1}," + ",".join(b) for i, b in enumerate(body)]
        elif fmt == "html":
            parts.append(
                f"<h3>{html.escape(suite)} [{html.escape(split)}], metrics {html.escape(version)}</h3>"
            )
            parts.append(
                "<table><tr><th>rank</th>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"
            )
            parts += [
                f"<tr><td>{i + 1}</td>" + "".join(f"<td>{html.escape(c)}</td>" for c in b) + "</tr>"
                for i, b in enumerate(body)
            ]
            parts.append("</table>")
        else:
            raise InputError(f"unknown leaderboard format {fmt!r}; use md, html or csv")
    return "\n".join(parts) + "\n"
