"""Every relative link of README.md, docs/ and leaderboard/*.md resolves (issue 35): the file
exists, relative to the page, and an ``#anchor`` names a heading of its target (GitHub's
slugs). Links inside fenced code are not links."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
PAGES += sorted((ROOT / "leaderboard").glob("*.md"))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation but ``-`` and ``_``
    dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    out: set[str] = set()
    for m in re.finditer(r"^#{1,6}\s+(.*?)\s*#*\s*$", text, re.M):
        s, n = slug(m.group(1)), 1
        while s in out:  # GitHub numbers repeated headings
            s = f"{slug(m.group(1))}-{n}"
            n += 1
        out.add(s)
    return out


def links(page: Path) -> list[tuple[int, str]]:
    text = FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), page.read_text(encoding="utf-8"))
    return [(n, m.group(1)) for n, line in enumerate(text.splitlines(), 1) for m in LINK.finditer(line)]


def test_the_slugs_are_githubs() -> None:
    assert slug("Cross-check with pydem's ALHAT-style `dhd`") == "cross-check-with-pydems-alhat-style-dhd"
    assert slug("The two commands") == "the-two-commands"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page: Path) -> None:
    broken = []
    for n, target in links(page):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, mailto:, ...
            continue
        path, _, frag = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{page.relative_to(ROOT)}:{n}: {target} (no such file)")
        elif frag and dest.suffix == ".md" and frag not in anchors(dest):
            broken.append(f"{page.relative_to(ROOT)}:{n}: {target} (no heading #{frag})")
    assert not broken, "links that do not resolve:\n" + "\n".join(broken)
