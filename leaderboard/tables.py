"""Leaderboard tables from result folders (``hdabench leaderboard``).

Every ``summary.json`` found under the given paths is one row, read with the ``run.json``
beside it. Rows are ranked together only when they were scored on the same thing: the
same suite (for a suite built from a definition, the definition: its name, which names
another ``--seed`` or ``--frames``, and generator version; for an ingest or a sweep
variant, its content sha256, since two ingests of one product at other resolutions share
a name), split, track (and lidar profile, and the truth view where it is not the camera's:
``lidar`` runs since issue 24 are scored on geometry), metrics version and signature, and
truth definition. The suite's bits are checked as integrity: a row scored on a build whose
sha256 differs from its group's (the same definition built on another CPU or software
stack) is flagged, with how far the layers differ where both folders are here. Groups come
in track order, the primary track ``2d`` first. Within a group,
complete runs are ranked by ``p_safe_top1`` (higher is better), then ``false_safe_rate``
(lower is better); partial runs (``--limit``, or interrupted) are listed apart, unranked.

Columns, their direction and their order come from the metric definitions
(:data:`hdabench.metrics.hda_v1.METRICS`, and ``recon-v1`` where a group has it): the
primary metric first, then the safety-critical one, then the rest in definition order,
then the times. Each row names its method, run, version and the parameters that differ
from the method's defaults, and a fitted method's row says the suite it was fitted on when
that is not the suite it scored. CSV is written with the ``csv`` module at full precision.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdabench.harness.record import RunRecord, without_own_version
from hdabench.leaderboard import paired
from hdabench.leaderboard.intervals import fmt_interval, run_intervals
from hdabench.metrics import hda_v1, hda_v2, landing_v1, recon_v1
from hdabench.util.errors import InputError
from hdabench.util.jsonfile import read_json_object

PRIMARY = "p_safe_top1"
SAFETY = "false_safe_rate"
TIMES = (hda_v1.MetricDef("time_per_scene_s", False, float("nan"), "s"),
         hda_v1.MetricDef("time_per_mpx_s", False, float("nan"), "s"))  # fmt: skip


def _ordered(defs: tuple[hda_v1.MetricDef, ...]) -> list[hda_v1.MetricDef]:
    first = [d for name in ("p_safe_landing", PRIMARY, SAFETY) for d in defs if d.name == name]
    return first + [d for d in defs if d not in first]


class Row(dict[str, Any]):
    """One run on the leaderboard: its ``summary.json`` (the dict itself), its run record
    (``run``: :class:`~hdabench.harness.record.RunRecord`, None when the folder has no
    run.json) and its folder (``path``)."""

    def __init__(self, summary: dict[str, Any], run: RunRecord | None, path: str) -> None:
        super().__init__(summary)
        self.run = run
        self.path = path


def collect(paths: list[str | Path]) -> list[Row]:
    """All run summaries under ``paths`` (folders searched recursively, or summary files),
    each with its run record and folder (:class:`Row`)."""
    out = []
    for p in map(Path, paths):
        if not p.exists():
            raise InputError(f"{p}: no such results folder or file")
        files = [p] if p.is_file() else sorted(p.rglob("summary.json"))
        for f in files:
            out.append(Row(_read_json(f), RunRecord.read(f.parent), str(f.parent)))
    if not out:
        raise InputError(f"no summary.json under {', '.join(map(str, paths))}; run hdabench eval first")
    return out


def _read_json(f: Path) -> dict[str, Any]:
    return read_json_object(f)


@dataclass(frozen=True)
class GroupKey:
    """What makes results comparable (module docstring)."""

    suite: str
    suite_identity: str  # a built suite's definition (name, generator version), else its sha256
    split: str
    track: str
    metrics_version: str
    metrics_signature: str
    truth_definition: str
    suite_seed: str

    def title(self, suite_sha256: str = "") -> str:
        seed = f", seed {self.suite_seed}" if self.suite_seed else ""
        what = f"suite sha256 {suite_sha256[:12]}" if suite_sha256 else "suite"
        defined = f"{self.suite_identity}, " if not _is_sha256(self.suite_identity) else ""
        return (
            f"{self.suite} [{self.split}], {self.track} track, metrics {self.metrics_version}, "
            f"truth {self.truth_definition or '?'} ({defined}{what}{seed})"
        )


def _is_sha256(text: str) -> bool:
    return len(text) == 64 and all(c in "0123456789abcdef" for c in text)


def suite_sha256(r: Row) -> str:
    """The sha256 of the suite a row was scored on."""
    return str(r.get("suite_sha256") or (r.run.suite.sha256 if r.run else None) or "?")


def suite_identity(r: Row) -> str:
    """What a row's suite *is*: for a suite built from a definition (``hdabench build``; its
    name is the definition's, with ``-seedS`` / ``-framesN`` for other draws), that
    definition and the generator version, so a build whose bits differ on another CPU or
    software stack is ranked with it and flagged (:func:`bits_differ`); for an ingest or a
    sweep variant, whose options are not in its name, the content sha256."""
    from hdabench.datasets.catalog import SUITES

    s = r.run.suite if r.run else None
    name = str(r.get("suite") or (s.name if s else None) or "?")
    base = str((s.built_from if s else None) or re.sub(r"(-seed-?\d+|-frames\d+)+$", "", name))
    generator = s.generator if s else None
    built = base in SUITES and generator in (None, "hdabench.synth")
    version = s.generator_version if s else None
    return f"{name}, generator {version or '?'}" if built else suite_sha256(r)


def _key(r: Row) -> GroupKey:
    track = (r.run.track if r.run else None) or "2d"
    lidar = ((r.run.lidar if r.run else None) or {}).get("name")
    seed = (r.run.seeds if r.run else {}).get("suite")
    view = (r.run.truth_view if r.run else None) or "camera"
    about = [x for x in (lidar, f"{view} truth" if view != "camera" else None, _flight_about(r)) if x]
    return GroupKey(
        str(r.get("suite", "?")),
        suite_identity(r),
        str(r.get("split", "?")),
        f"{track} ({', '.join(about)})" if about else track,
        str(r.get("metrics_version", "?")),
        str(r.get("metrics_signature") or (r.run.metrics if r.run else {}).get("signature") or "?"),
        str((r.run.truth_definition if r.run else None) or ""),
        "" if seed is None else str(seed),
    )


def _flight_about(r: Row) -> str | None:
    """A landing run's flight settings, which make its group (``x10 flight processor, declared
    cost``); None off the landing track."""
    groups = (r.run.metrics if r.run else {}).get("groups") or {}
    s = (groups.get(landing_v1.VERSION) or {}).get("settings")
    if not s:
        return None
    text = f"x{float(s['flight_factor']):g} flight processor, {s['cost']} cost"
    default = landing_v1.LandingConfig()
    every, commit = s.get("decision_every"), s.get("commit_altitude_m")
    if (every, commit) != (default.decision_every, default.commit_altitude_m):
        text += f", a decision every {every} frames, commit at {commit} m"
    return text


def group_sha256(g: list[Row]) -> str:
    """The suite sha256 most of a group's complete rows were scored on (ties: the best row's)."""
    shas = [suite_sha256(r) for r in g if not is_partial(r)] or [suite_sha256(r) for r in g]
    return max(dict.fromkeys(shas), key=shas.count)


def bits_differ(r: Row, g: list[Row]) -> bool:
    """A row scored on other bits of its group's suite definition than the group's."""
    return suite_sha256(r) != group_sha256(g)


def bits_note(g: list[Row]) -> str:
    """A line per row whose suite bits differ from its group's, saying how far its layers
    differ where both suite folders are here (:func:`hdabench.datasets.verify.layer_differences`)."""
    from hdabench.datasets.verify import layer_differences

    ref = group_sha256(g)
    folder_of = {suite_sha256(r): r.run.suite.folder if r.run else None for r in g}
    lines = []
    for r in g:
        if not bits_differ(r, g):
            continue
        a, b = folder_of.get(ref), folder_of.get(suite_sha256(r))
        layers = layer_differences(Path(a), Path(b)) if a and b and a != b else None
        how = (
            "layers that differ: " + ", ".join(f"{k} ({v})" for k, v in layers.items())
            if layers
            else "the layers could not be compared here (both suite folders are needed)"
        )
        lines.append(
            f"{BITS_MARK} {r.get('method')} / {Path(r.path).name}: scored on suite sha256 "
            f"{suite_sha256(r)[:12]}, not the group's {ref[:12]}: the same definition built with "
            f"other bits (another CPU or software stack); {how}"
        )
    return "\n".join(lines)


BITS_MARK = "⚠"


def is_partial(r: Row) -> bool:
    """A run of part of its split (``--limit``), or one that did not finish."""
    run = r.run
    return bool(r.get("partial")) or (run is not None and (bool(run.partial) or run.complete is False))


_DEFAULTS: dict[str, dict[str, Any] | None] = {}


def _defaults(spec: str) -> dict[str, Any] | None:
    """The parameters a method records when created with none (None if it cannot be loaded)."""
    if spec not in _DEFAULTS:
        from hdabench.methods.registry import load_method

        try:
            _DEFAULTS[spec] = dict(load_method(spec).params)
        except Exception:  # a method file that moved, a package not installed here
            _DEFAULTS[spec] = None
    return _DEFAULTS[spec]


def changed_params(r: Row) -> dict[str, Any]:
    """The run's parameters that differ from its method's defaults (all of them when the
    defaults are unknown)."""
    params = without_own_version(dict(r.run.method.params), r.run.method.version) if r.run else {}
    spec = r.run.method.spec if r.run else None
    if r.run and r.run.predictions:  # scored from files: the hdabench method that made them, if one did
        spec = r.run.predictions.get("hdabench_method")
    base = _defaults(str(spec)) if spec else None
    if base is None:
        return params
    return {k: v for k, v in params.items() if k not in base or base[k] != v}


TRACK_ORDER = ("2d", "sequence", "lidar", "landing")  # the primary track first
SPLIT_ORDER = ("test", "val", "train", "all")


def _group_order(key: GroupKey) -> tuple[str, int, int, str]:
    track = key.track.split(" ")[0]
    return (
        key.suite,
        TRACK_ORDER.index(track) if track in TRACK_ORDER else len(TRACK_ORDER),
        SPLIT_ORDER.index(key.split) if key.split in SPLIT_ORDER else len(SPLIT_ORDER),
        key.track,
    )


def _groups(rows: list[Row]) -> dict[GroupKey, list[Row]]:
    """Rows by group, the groups of a suite in track order (2d first), then split order."""
    groups: dict[GroupKey, list[Row]] = {}
    for r in rows:
        groups.setdefault(_key(r), []).append(r)
    for g in groups.values():
        first = paired.primary_of([r for r in g if not is_partial(r)])  # p_safe_query where all have it
        g.sort(key=lambda r: (is_partial(r), -_num(r, first, 0.0), _num(r, SAFETY, 1.0)))
    return dict(sorted(groups.items(), key=lambda kv: _group_order(kv[0])))


def _num(r: Row, key: str, default: float) -> float:
    v = r.get(key)
    return float(v) if isinstance(v, int | float) else default


def _metrics_of(g: list[Row]) -> list[hda_v1.MetricDef]:
    defs = list(hda_v1.METRICS)
    if any(recon_v1.VERSION in r.get("metric_groups", ()) for r in g):
        defs += list(recon_v1.METRICS)
    if any(hda_v2.VERSION in r.get("metric_groups", ()) for r in g):
        defs += list(hda_v2.METRICS)
    if any(landing_v1.VERSION in r.get("metric_groups", ()) for r in g):
        return _ordered(tuple(landing_v1.METRICS) + tuple(defs)) + list(TIMES)
    return _ordered(tuple(defs)) + list(TIMES)


def _label(d: hda_v1.MetricDef) -> str:
    if not d.ranked:
        return f"{d.name} (±)"  # signed: neither higher nor lower is better
    return f"{d.name} {'↑' if d.higher_is_better else '↓'}"


def _fmt(v: Any, d: hda_v1.MetricDef) -> str:
    if not isinstance(v, int | float):
        return ""
    return f"{v:.{_digits(d)}f}"


def _params_text(r: Row, limit: int = 80) -> str:
    text = ", ".join(f"{k}={json.dumps(v)}" for k, v in sorted(changed_params(r).items()))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def fitted_elsewhere(r: Row) -> str | None:
    """The name of the suite a fitted run's model was fitted on, when not the suite it scored."""
    if r.run is None or not r.run.model:
        return None
    fit = r.run.fitted_suite()
    return str(fit.get("name")) if fit.get("sha256") != r.run.suite.sha256 else None


def _info_cells(r: Row, rank: str, flag: bool = False) -> list[str]:
    elsewhere = fitted_elsewhere(r)
    return [
        rank,
        str(r.get("method", "?"))
        + (f" (fitted on {elsewhere})" if elsewhere else "")
        + (" (external predictions)" if r.run and r.run.predictions else ""),
        Path(r.path).name + (f" {BITS_MARK}" if flag else ""),
        str(r.get("method_version", "")),
        _params_text(r) or "defaults",
        str(r.get("n_scenes", "")),
        str(r.get("n_failed", "")),
    ]


INFO_HEAD = ["rank", "method", "run", "version", "parameters", "scenes", "failed"]


def ranked(g: list[Row]) -> tuple[str, list[Row], list[paired.Paired | None], list[int]]:
    """A group's primary metric, its complete runs in rank order, each one's paired comparison
    with the next, and their shared ranks (:mod:`hdabench.leaderboard.paired`)."""
    done = [r for r in g if not is_partial(r)]
    metric = paired.primary_of(done)
    pairs = paired.adjacent(done, metric)
    return metric, done, pairs, paired.shared_ranks(pairs) if done else []  # a group of partial runs only


def paired_html(g: list[Row]) -> str:
    """A group's paired comparisons of adjacent ranks, as HTML."""
    metric, done, pairs, _ = ranked(g)
    return paired.render_html(done, metric, pairs)


def intervals_of(r: Row, defs: list[hda_v1.MetricDef]) -> dict[str, tuple[float, float]]:
    """The run's 95 % bootstrap interval of each ranked figure (:mod:`.intervals`)."""
    return run_intervals(r.path, tuple(d.name for d in defs if d.ranked))


def _table_rows(g: list[Row], defs: list[hda_v1.MetricDef]) -> list[list[str]]:
    """Each run's cells; every ranked figure with its interval (``0.801 [0.62, 0.93]``)."""
    _, done, _, ranks = ranked(g)
    rank_of = {id(r): k for r, k in zip(done, ranks, strict=True)}
    rows = []
    for r in g:
        ivs = intervals_of(r, defs)
        cells = []
        for d in defs:
            text = _fmt(r.get(d.name), d)
            cells.append(text + fmt_interval(ivs.get(d.name), _digits(d)) if text else "")
        rank = str(rank_of[id(r)]) if id(r) in rank_of else "partial"
        rows.append(_info_cells(r, rank, bits_differ(r, g)) + cells)
    return rows


def _digits(d: hda_v1.MetricDef) -> int:
    return 2 if d.unit == "m" and not d.name.startswith("dem_") else 3


def render_md(rows: list[Row]) -> str:
    """The leaderboard as Markdown: one table per group of comparable runs."""
    parts = []
    for key, g in _groups(rows).items():
        defs = _metrics_of(g)
        head = INFO_HEAD + [_label(d) for d in defs]
        body = _table_rows(g, defs)
        note = "partial runs (a subset of the split) are listed last and not ranked"
        parts.append(f"### {key.title(group_sha256(g))}\n")
        parts.append("| " + " | ".join(head) + " |")
        parts.append("|---:|" + "|".join("---" for _ in head[1:]) + "|")
        parts += ["| " + " | ".join(b) + " |" for b in body]
        metric, done, pairs, _ = ranked(g)
        if len(done) > 1:
            parts.append("\n" + paired.render_md(done, metric, pairs))
        if any(is_partial(r) for r in g):
            parts.append(f"\n_{note}_")
        if any(bits_differ(r, g) for r in g):
            parts.append("\n" + "\n".join(f"_{line}_" for line in bits_note(g).splitlines()))
        parts.append("")
    return "\n".join(parts) + "\n"
