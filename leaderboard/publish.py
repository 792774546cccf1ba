"""The leaderboard in each of its formats: Markdown and CSV (:mod:`.tables`; Markdown ends
with the transfer view of :mod:`.transfer`) and one self-contained HTML page (:mod:`.html`)."""

from __future__ import annotations

from pathlib import Path

from hdabench.leaderboard.csv_table import render_csv
from hdabench.leaderboard.html import render_html
from hdabench.leaderboard.tables import Row, collect, render_md
from hdabench.leaderboard.transfer import render_transfer_md
from hdabench.util.errors import InputError

FORMATS = ("md", "html", "csv")
__all__ = ["FORMATS", "collect", "render"]


def render(
    rows: list[Row], fmt: str = "md", out: str | Path | None = None, gallery: str | None = None
) -> str:
    """The leaderboard as Markdown, HTML (one self-contained page; links relative to ``out``,
    a gallery of method ``gallery``) or CSV text."""
    if fmt not in FORMATS:
        raise InputError(f"unknown leaderboard format {fmt!r}; use md, html or csv")
    if fmt == "html":
        return render_html(rows, out, gallery)
    return render_csv(rows) if fmt == "csv" else render_md(rows) + render_transfer_md(rows)
