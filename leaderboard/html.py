"""The leaderboard as one self-contained HTML page (``hdabench leaderboard --format html``).

Everything is inline (CSS, the sorting script, figures as PNG data URIs), so the file opens
with no network. Per group of comparable runs (:mod:`.render`):

* a sortable table (click a header) with a bootstrap 95 % interval over scenes for the
  primary metric (``p_safe_top1``; 2000 resamples, fixed seed), and a warning when the
  scenes are few;
* breakdowns per terrain class (tables) and per sun elevation (plots of ``p_safe_top1``
  and ``false_safe_rate`` per method), from ``suite.json`` and each run's ``scenes.csv``,
  and the safe-recall / false-safe-rate trade-off per method (per scene and mean);
* for each run: method version, parameters, date, git hash, package versions, links to its
  ``run.json`` and ``scenes.csv`` (relative to the page), and the command that reproduces it;
* a gallery for one method (``gallery``; where a group has no run of it, and by default,
  the best complete run that is not the oracle): per scene the image, the method's safety
  map with its sites, and the truth.
"""

from __future__ import annotations

import functools
import html
import json
import os
import shlex
from pathlib import Path
from typing import Any

import numpy as np

from hdabench.datasets.verify import check_scene_json, check_suite_meta
from hdabench.leaderboard.figures import png as _png
from hdabench.leaderboard.flights import flights_html
from hdabench.leaderboard.reliability import reliability_html
from hdabench.leaderboard.stats import N_BOOT as N_BOOT  # 0.1's home of the name
from hdabench.leaderboard.stats import bootstrap_ci as bootstrap_ci  # 0.1 import path
from hdabench.leaderboard.tables import (
    INFO_HEAD,
    GroupKey,
    Row,
    _groups,
    _label,
    _metrics_of,
    _table_rows,
    bits_differ,
    bits_note,
    changed_params,
    group_sha256,
    is_partial,
    paired_html,
)
from hdabench.leaderboard.transfer import model_card, render_transfer_html
from hdabench.util.errors import IntegrityError

FEW_SCENES = 20

_CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em;max-width:90em;color:#222}
td.indist{background:#eef4ff}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.85em;display:block;overflow-x:auto}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right}
th{background:#eef;cursor:pointer;user-select:none}
td:nth-child(2),td:nth-child(3),td:nth-child(5){text-align:left}
.note{background:#fff6d6;border-left:4px solid #e0b000;padding:.4em .8em}
.figs img,.gallery img{max-width:100%;border:1px solid #ddd}
.gallery{display:grid;grid-template-columns:repeat(auto-fill,minmax(30em,1fr));gap:.8em}
code{font-size:.85em;background:#f4f4f4;padding:.1em .3em}
"""

_JS = """
document.querySelectorAll('table.sortable').forEach(function(t){
  t.querySelectorAll('th').forEach(function(th,i){
    th.addEventListener('click',function(){
      var body=t.tBodies[0], rows=Array.from(body.rows), asc=th.dataset.dir!=='asc';
      t.querySelectorAll('th').forEach(function(h){delete h.dataset.dir;});
      th.dataset.dir=asc?'asc':'desc';
      rows.sort(function(a,b){
        var x=a.cells[i].dataset.v, y=b.cells[i].dataset.v;
        var p=(x!==undefined&&y!==undefined)?(parseFloat(x)-parseFloat(y))
             :a.cells[i].textContent.localeCompare(b.cells[i].textContent);
        return asc?p:-p;});
      rows.forEach(function(r){body.appendChild(r);});
    });
  });
});
"""


def _scenes(r: Row) -> Any:
    """The run's per-scene table (None if it has none), read once per page (the table, the
    breakdowns and the gallery all use it; callers never modify it)."""
    import pandas as pd

    path = r.path
    if path not in _TABLES:
        f = Path(path) / "scenes.csv"
        _TABLES[path] = (
            pd.read_csv(f, dtype={"scene": str, "reason": str}, keep_default_na=False, na_values={"": [""]})
            if f.is_file()
            else None
        )
    return _TABLES[path]


_TABLES: dict[str, Any] = {}  # scenes.csv by run folder, for the page being rendered


def _suite_scenes(r: Row) -> dict[str, dict[str, Any]]:
    folder = r.run.suite.folder if r.run else None
    f = Path(folder) / "suite.json" if folder else None
    if f is None or not f.is_file():
        return {}
    try:
        meta = json.loads(f.read_text(encoding="utf-8"))
        check_suite_meta(f.parent, meta)
        if r.run is None or meta.get("sha256") != r.run.suite.sha256:
            return {}  # the folder now holds another suite than the run scored
        return {s["id"]: s for s in meta.get("scenes", [])}
    except (ValueError, KeyError, TypeError, IntegrityError):
        return {}


def _href(target: Path, out_dir: Path | None) -> str:
    if out_dir is None:
        return target.resolve().as_uri()
    return Path(os.path.relpath(target.resolve(), out_dir.resolve())).as_posix()


def _command(r: Row) -> str:
    run = r.run
    folder = run.suite.folder if run else None
    name = str((run.suite.name if run else None) or r.get("suite"))
    track = run.track if run else "2d"
    # a suite in a data dir is named, so the command works on the reader's machine too
    in_data_dir = folder is not None and Path(folder).name == name and Path(folder).parent.name == "suites"
    parts = [
        "hdabench eval",
        shlex.quote(str((run.method.spec if run else None) or r.get("method"))),
        "--suite",
        shlex.quote(name if in_data_dir or folder is None else str(folder)),
    ]
    parts += [
        "--split",
        str(r.get("split")),
        "--run",
        str((run.run if run else None) or Path(r.path).name.removesuffix(f"-{run.track if run else None}")),
    ]
    if track != "2d":
        parts += ["--track", str(track)]
    lidar = (run.lidar if run else None) or {}
    if lidar.get("name"):
        parts += ["--lidar", str(lidar["name"])]
    if run and _selectable_earlier(run.method.spec, run.method.version):  # e.g. posada 5 under posada 6
        parts.append("--param " + shlex.quote(f"version={run.method.version}"))
    for k, v in sorted(changed_params(r).items()):
        parts.append("--param " + shlex.quote(f"{k}={_param_text(v)}"))
    return " ".join(parts)


@functools.lru_cache(maxsize=64)
def _selectable_earlier(spec: str, version: str) -> bool:
    """Whether ``version`` is not the method's current one but ``--param version=`` selects it."""
    from hdabench.methods.registry import load_method

    try:
        if str(load_method(spec).version) == str(version):
            return False
        return str(load_method(spec, {"version": version}).version) == str(version)
    except Exception:  # not selectable, a method file that moved, a package not installed here
        return False


def _param_text(v: Any) -> str:
    """A parameter value as ``--param`` reads it back: JSON, or a plain string where the
    string would not parse as JSON (``2d+3d``, not ``"2d+3d"``)."""
    if isinstance(v, str):
        try:
            json.loads(v)
        except ValueError:
            return v
    return json.dumps(v)


def _table(g: list[Row], defs: list[Any]) -> str:
    head = [*INFO_HEAD, *(_label(d) for d in defs)]
    cells = _table_rows(g, defs)
    out = ["<table class='sortable'><thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head)]
    out.append("</tr></thead><tbody>")
    for r, row in zip(g, cells, strict=True):
        tds = []
        for i, c in enumerate(row):
            v = None
            if i == 0 and c.isdigit():
                v = c
            elif i in (5, 6):
                v = c or None
            elif i >= len(INFO_HEAD):
                d = defs[i - len(INFO_HEAD)]
                x = r.get(d.name)
                v = repr(float(x)) if isinstance(x, int | float) and np.isfinite(x) else None
            attr = f" data-v='{v}'" if v is not None else ""
            tds.append(f"<td{attr}>{html.escape(c)}</td>")
        out.append("<tr>" + "".join(tds) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


def _cell(v: float) -> str:
    return f"<td data-v='{v!r}'>{v:.3f}</td>" if np.isfinite(v) else "<td>–</td>"


def _breakdowns(g: list[Row]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in g if not is_partial(r)]
    meta = _suite_scenes(done[0]) if done else {}
    tables = {id(r): _scenes(r) for r in done}
    if not meta or not any(t is not None for t in tables.values()):
        return "<p>No per-scene breakdown: the suite folder or the runs' scenes.csv are not here.</p>"
    parts = []
    # only the classes that have a scene in the runs' split: a class with none would be a column of nan
    in_split = {str(s) for t in tables.values() if t is not None for s in t["scene"]}
    terrains = sorted({str(v.get("terrain", "?")) for k, v in meta.items() if k in in_split})
    for metric in ("p_safe_top1", "false_safe_rate"):
        rows = []
        for r in done:
            t = tables[id(r)]
            if t is None:
                continue
            t = t.assign(terrain=[str(meta.get(s, {}).get("terrain", "?")) for s in t["scene"]])
            vals = [t[t["terrain"] == k][metric].mean() for k in terrains]
            rows.append(
                f"<tr><td>{html.escape(str(r['method']))} ({html.escape(Path(r.path).name)})</td>"
                + "".join(_cell(v) for v in vals)
                + "</tr>"
            )
        parts.append(f"<h4>{metric} per terrain class</h4><table class='sortable'><thead><tr><th>run</th>")
        parts.append("".join(f"<th>{html.escape(k)}</th>" for k in terrains) + "</tr></thead><tbody>")
        parts.append("".join(rows) + "</tbody></table>")
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for r in done:
        t = tables[id(r)]
        if t is None:
            continue
        label = f"{r['method']} ({Path(r.path).name})"
        t = t.assign(sun=[meta.get(s, {}).get("sun_elevation_deg", np.nan) for s in t["scene"]])
        by = t.groupby("sun")[["p_safe_top1", "false_safe_rate"]].mean()
        axes[0].plot(by.index, by["p_safe_top1"], "o-", label=label)
        axes[1].plot(by.index, by["false_safe_rate"], "o-", label=label)
        pts = axes[2].scatter(t["false_safe_rate"], t["safe_recall"], s=12, alpha=0.4)
        axes[2].scatter(
            [r.get("false_safe_rate")], [r.get("safe_recall")], s=70, marker="*", color=pts.get_facecolor()[0]
        )
    for ax, (x, y) in zip(
        axes,
        (("sun elevation (deg)", "p_safe_top1"), ("sun elevation (deg)", "false_safe_rate"),
         ("false_safe_rate (per scene; star: mean)", "safe_recall")),
        strict=True,
    ):  # fmt: skip
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    parts.append(f"<div class='figs'><img alt='metrics against sun elevation' src='{_png(fig)}'></div>")
    return "".join(parts)


def _runs(g: list[Row], out_dir: Path | None) -> str:
    items = []
    for r in g:
        run = r.run
        folder = Path(r.path)
        links = " ".join(
            f"<a href='{html.escape(_href(folder / n, out_dir))}'>{n}</a>"
            for n in ("run.json", "scenes.csv")
            if (folder / n).is_file()
        )
        pk = ", ".join(f"{k} {v}" for k, v in (run.packages if run else {}).items())
        params = json.dumps(run.method.params if run else {})
        git = str((run.git if run else None) or "?")[:12]
        date = (run.date if run else None) or "?"
        title = f"{r.get('method')} / {folder.name}"
        card = model_card(run)
        card_html = f"<br>model: {html.escape(card)}" if card else ""
        mach = (run.machine if run else None) or {}
        cpu = f", CPU {html.escape(str(mach.get('cpu')))}" if mach.get("cpu") else ""
        items.append(
            f"<li><b>{html.escape(title)}</b> version {html.escape(str(r.get('method_version')))}, "
            f"parameters <code>{html.escape(params)}</code>, date {html.escape(str(date))}, "
            f"git {html.escape(git)}, packages {html.escape(pk)}{cpu}; {links}"
            f"{card_html}<br>reproduce: <code>{html.escape(_command(r))}</code></li>"
        )
    return "<ul>" + "".join(items) + "</ul>"


def _gallery(g: list[Row], method: str | None) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hdabench.io.scene_io import read_scene

    done = [r for r in g if not is_partial(r)]
    pick = [r for r in done if r.get("method") == method] or [r for r in done if r.get("method") != "oracle"]
    if not pick:
        return ""
    r = pick[0]
    maps = Path(r.path) / "maps"
    folder = r.run.suite.folder if r.run else None
    t = _scenes(r)
    if t is None or folder is None or not maps.is_dir():
        return f"<p>No gallery for {html.escape(str(r['method']))}: its run has no saved maps.</p>"
    cards, changed = [], []
    entries = _suite_scenes(r)
    for _, row in t.iterrows():
        sid = str(row["scene"])
        f = maps / f"{sid}.npz"
        sd = Path(folder) / "scenes" / sid
        if not f.is_file() or not (sd / "scene.json").is_file():
            continue
        try:
            check_scene_json(sd, (entries.get(sid) or {}).get("scene_sha256"))
        except IntegrityError:
            changed.append(sid)  # not the scene the run scored: not drawn
            continue
        with np.load(f) as z:
            safety, shape, sites = z["safety"], z["shape"], z["sites"]
        scene = read_scene(sd)
        fig, axes = plt.subplots(1, 3, figsize=(9, 3.2))
        axes[0].imshow(scene.image, cmap="gray")
        axes[1].imshow(safety, cmap="RdYlGn", vmin=0, vmax=255)
        fy, fx = safety.shape[0] / shape[0], safety.shape[1] / shape[1]
        for k, (sr, sc, _) in enumerate(sites):
            axes[1].plot(sc * fx, sr * fy, "o", mfc="none", mec="blue", ms=10 if k == 0 else 6)
        axes[2].imshow(scene.truth.safe, cmap="RdYlGn", vmin=0, vmax=1)
        for ax, title in zip(axes, ("image", f"{r['method']}: safety, sites", "truth: safe"), strict=True):
            ax.set_title(title, fontsize=9)
            ax.axis("off")
        caption = f"{sid}: p_safe_top1 {row.get('p_safe_top1', float('nan')):.3f}, " + (
            f"false_safe_rate {row.get('false_safe_rate', float('nan')):.3f}, {row.get('status')}"
        )
        img = f"<img alt='{html.escape(sid)}' src='{_png(fig, jpeg=True)}'>"
        cards.append(f"<figure>{img}<figcaption>{html.escape(caption)}</figcaption></figure>")
    name = html.escape(f"{r['method']} / {Path(r.path).name}")
    note = (
        f"<p class='note'>Not drawn: {html.escape(', '.join(changed))} (the scene on disk is not the "
        "one the run scored: hdabench verify says what differs).</p>"
        if changed
        else ""
    )
    return f"<h4>Gallery: {name}</h4>{note}<div class='gallery'>" + "".join(cards) + "</div>"


def render_html(rows: list[Row], out: str | Path | None = None, gallery: str | None = None) -> str:
    """The page (module docstring); links are relative to ``out``'s folder when given."""
    _TABLES.clear()
    out_dir = Path(out).parent if out is not None else None
    body = ["<h1>hdabench leaderboard</h1>"]
    groups: dict[GroupKey, list[Row]] = _groups(rows)
    toc = "".join(
        f"<li><a href='#group-{i}'>{html.escape(key.title(group_sha256(g)))}</a> "
        f"({len(g)} run{'s' if len(g) != 1 else ''})</li>"
        for i, (key, g) in enumerate(groups.items())
    )
    transfer = render_transfer_html(rows)
    if transfer:
        toc += "<li><a href='#transfer'>Transfer: fitted methods on other suites</a></li>"
    body.append(f"<nav class='toc'><p>Groups (primary track first):</p><ol>{toc}</ol></nav>")
    for i, (key, g) in enumerate(groups.items()):
        defs = _metrics_of(g)
        n_scenes = max((int(r.get("n_scenes") or 0) for r in g), default=0)
        body.append(f"<h2 id='group-{i}'>{html.escape(key.title(group_sha256(g)))}</h2>")
        if n_scenes and n_scenes < FEW_SCENES:
            body.append(
                f"<p class='note'>{n_scenes} scenes are few: the bracket after each figure is a bootstrap "
                "95 % interval over scenes (not paired); the paired test below the table says which "
                "neighbours this split tells apart.</p>"
            )
        body.append(_table(g, defs) + paired_html(g))
        if any(is_partial(r) for r in g):
            body.append("<p><em>partial runs (a subset of the split) are listed last and not ranked</em></p>")
        if any(bits_differ(r, g) for r in g):
            notes = bits_note(g).splitlines()
            body.append("".join(f"<p class='note'>{html.escape(line)}</p>" for line in notes))
        done = [r for r in g if not is_partial(r)]
        body.append("<h3>Breakdowns</h3>" + _breakdowns(g) + reliability_html(done))
        body.append("<h3>Runs</h3>" + _runs(g, out_dir))
        flights = flights_html(g, gallery) if key.track.startswith("landing") else ""
        body.append(_gallery(g, gallery) + flights)
    body.append(transfer)
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>hdabench leaderboard</title>"
        f"<style>{_CSS}</style></head><body>" + "".join(body) + f"<script>{_JS}</script></body></html>\n"
    )
