"""Reading user TOML files with one clear error naming the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from hdabench.util.errors import InputError


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse the TOML file at ``path``; ``what`` names it in errors (e.g. "lander file")."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{p}: {what} not found") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InputError(f"{p}: not a valid TOML {what} ({err})") from None


def builtin_profiles(
    resource: str, fields: tuple[str, ...], what: str, optional: tuple[str, ...] = ()
) -> dict[str, dict[str, Any]]:
    """The tables of a built-in profile file (``hdabench/data/<resource>``) by name, each as
    keyword arguments: ``name``, ``description``, the ``fields``, those of the ``optional``
    fields a table has, and ``sources`` (the note of every field from its
    ``[NAME.sources]`` table, "assumed" where it has none)."""
    from importlib import resources

    raw = tomllib.loads(resources.files("hdabench").joinpath(f"data/{resource}").read_text(encoding="utf-8"))
    out = {}
    for name, tab in raw.items():
        missing = [k for k in fields if k not in tab]
        if missing:
            raise InputError(f"{what} {name!r}: missing {', '.join(missing)}")
        notes = dict(tab.get("sources", {}))
        out[name] = {
            "name": name,
            "description": str(tab.get("description", "")),
            **{k: tab[k] for k in fields},
            **{k: tab[k] for k in optional if k in tab},
            "sources": {k: notes.get(k, "assumed") for k in fields},
        }
    return out
