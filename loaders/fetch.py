"""``hdabench fetch RECIPE``: download the public products a recipe lists, resumably, verified.

A recipe is a TOML file::

    [[product]]
    url = "https://.../NAC_DTM_APOLLO11.TIF"
    sha256 = "<64 hex digits>"
    size = 123456789          # bytes
    name = "NAC_DTM_APOLLO11.TIF"   # optional; default: the URL's last path part

A recipe may instead set a top-level ``base_url`` and give each product a ``path`` below
it; ``--mirror URL`` then replaces the base (a local mirror, or a loopback server in
tests). Built-in recipes (``hdabench list recipes``) are named without ``.toml``.

Each product is downloaded to ``<out>/<name>.part`` and renamed to ``<name>`` only after
its size and sha256 match. An interrupted download resumes with an HTTP ``Range``
request (a server that ignores it restarts the file from zero). Products already
present with the right hash are skipped.
"""

from __future__ import annotations

import hashlib
import os
import urllib.error
import urllib.request
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import hdabench
from hdabench.util.errors import InputError, did_you_mean
from hdabench.util.tomlfile import read_toml

CHUNK = 1 << 20


@dataclass(frozen=True)
class RecipeItem:
    """One product of a recipe."""

    url: str
    sha256: str
    size: int
    name: str


RECIPES_DIR = Path(hdabench.__file__).resolve().parent / "data" / "recipes"


def builtin_recipes() -> dict[str, Path]:
    """The recipes shipped with hdabench, by name."""
    return {p.stem: p for p in sorted(RECIPES_DIR.glob("*.toml"))}


def recipe_path(recipe: str | Path) -> Path:
    """A recipe file: the path itself, else a built-in recipe of that name."""
    p = Path(recipe)
    if p.exists():
        return p
    known = builtin_recipes()
    if str(recipe) in known:
        return known[str(recipe)]
    raise InputError(
        f"{recipe}: no such recipe file or built-in recipe{did_you_mean(str(recipe), list(known))}"
        f" (built-in: {', '.join(known) or 'none'})"
    )


def load_recipe(path: str | Path, mirror: str | None = None) -> list[RecipeItem]:
    """Parse and check a recipe file (or built-in recipe name); ``mirror`` replaces its base_url."""
    p = recipe_path(path)
    data = read_toml(p, "recipe")
    base = mirror or data.get("base_url")
    if base is not None and (not isinstance(base, str) or urlparse(base).scheme not in ("http", "https")):
        raise InputError(f"{p}: base_url must be an http(s) URL, got {base!r}")
    items = data.get("product")
    if not isinstance(items, list) or not items:
        raise InputError(f"{p}: a recipe needs [[product]] tables with url, sha256 and size")
    out = []
    for n, it in enumerate(items):
        where = f"{p}: product {n + 1}"
        if not isinstance(it, dict):
            raise InputError(f"{where}: must be a table")
        url, sha, size = it.get("url"), it.get("sha256"), it.get("size")
        rel = it.get("path")
        if url is None and isinstance(rel, str) and base:
            url = base.rstrip("/") + "/" + rel.lstrip("/")
        if not isinstance(url, str) or urlparse(url).scheme not in ("http", "https"):
            raise InputError(f"{where}: url must be an http(s) URL, got {url!r}")
        if (
            not isinstance(sha, str)
            or len(sha) != 64
            or any(c not in "0123456789abcdef" for c in sha.lower())
        ):
            raise InputError(f"{where}: sha256 must be 64 hex digits")
        if isinstance(size, bool) or not isinstance(size, int) or size < 0:
            raise InputError(f"{where}: size must be a non-negative integer (bytes)")
        name = it.get("name")
        if name is not None and (
            not isinstance(name, str) or "/" in name or "\\" in name or name in (".", "..") or "\0" in name
        ):
            raise InputError(f"{where}: name {name!r} must be a plain file name, without a directory")
        name = name or Path(urlparse(url).path).name
        if not name or name in (".", ".."):
            raise InputError(f'{where}: cannot derive a file name from the URL; give name = "..."')
        out.append(RecipeItem(url, sha.lower(), size, name))
    return out


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(CHUNK), b""):
            h.update(block)
    return h.hexdigest()


def fetch_item(
    item: RecipeItem, out: Path, progress: Callable[[int], None] | None = None, timeout: float = 60.0
) -> str:
    """Download one product; returns 'present', 'downloaded' or 'resumed'."""
    final = out / item.name
    if final.exists() and final.stat().st_size == item.size and _sha256(final) == item.sha256:
        return "present"
    part = out / (item.name + ".part")
    have = part.stat().st_size if part.exists() else 0
    if have > item.size:
        part.unlink()
        have = 0
    req = urllib.request.Request(item.url, headers={"Range": f"bytes={have}-"} if have else {})
    try:
        resp = urllib.request.urlopen(req, timeout=timeout)
    except urllib.error.HTTPError as err:
        if err.code == 416 and have == item.size:  # already complete
            resp = None
        else:
            raise InputError(f"{item.url}: HTTP {err.code} {err.reason}") from None
    except (urllib.error.URLError, OSError) as err:
        raise InputError(f"{item.url}: cannot connect ({getattr(err, 'reason', err)})") from None
    status = "resumed" if have else "downloaded"
    if resp is not None:
        with resp:
            if have and resp.status != 206:  # server ignored Range: start over
                have, status = 0, "downloaded"
            _copy_at_most(resp, part, have, item, progress)
    got = part.stat().st_size
    if got != item.size:
        raise InputError(
            f"{item.url}: got {got} bytes, the recipe says {item.size} (partial file kept: {part})"
        )
    digest = _sha256(part)
    if digest != item.sha256:
        part.unlink()
        raise InputError(
            f"{item.url}: sha256 {digest[:12]}... does not match the recipe's {item.sha256[:12]}..."
        )
    os.replace(part, final)
    return status


def _copy_at_most(
    resp: Any, part: Path, have: int, item: RecipeItem, progress: Callable[[int], None] | None
) -> None:
    """Append the response body to ``part`` (or start it, when ``have`` is 0), reading at most
    one byte past the recipe's size: a server that sends more (a stream without
    Content-Length) never fills the disk, and a ``.part`` larger than the size is never kept."""
    limit = item.size - have + 1
    with open(part, "ab" if have else "wb") as f:
        while limit > 0:
            block = resp.read(min(CHUNK, limit))
            if not block:
                break
            f.write(block)
            limit -= len(block)
            if progress:
                progress(len(block))
        f.flush()
        os.fsync(f.fileno())
    if part.stat().st_size > item.size:
        part.unlink()
        raise InputError(
            f"{item.url}: the server sent more than the recipe's {item.size} bytes; "
            "not kept (wrong URL or recipe?)"
        )


def fetch(
    recipe: str | Path, out: str | Path, log: Callable[[str], None] = print, mirror: str | None = None
) -> list[Path]:
    """Fetch every product of ``recipe`` into ``out``; returns the product paths."""
    items = load_recipe(recipe, mirror)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for it in items:
        status = fetch_item(it, folder)
        log(f"{it.name}: {status}")
        paths.append(folder / it.name)
    return paths
