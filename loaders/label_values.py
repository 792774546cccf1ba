"""Reading values out of parsed labels (pvl or XML text): numbers, lengths in metres,
groups, short quotes for messages, and the check that every number used is finite."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from hdabench.util.errors import InputError

M = TypeVar("M", bound=Mapping[str, Any])


def number(v: Any, default: float | None = None) -> float | None:
    """A label number as float; ``default`` where absent or not a number (NaN and inf pass,
    for :func:`finite` to refuse with the keyword's name)."""
    if v is None:
        return default
    value = getattr(v, "value", v)
    if isinstance(value, bool):
        return default
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return default


def metres(v: Any) -> float | None:
    """A PDS3 length (Quantity with units such as <METERS/PIXEL> or <KM/PIXEL>) in metres."""
    x = number(v)
    if x is None:
        return None
    units = str(getattr(v, "units", "")).upper()
    return x * 1000.0 if units.startswith("KM") else x


def group(parent: Any, key: str, path: Path) -> Mapping[str, Any]:
    """A group or object of a label (empty where absent); a scalar in its place is refused."""
    v = parent.get(key) if isinstance(parent, Mapping) else None
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise InputError(f"{path}: label keyword {key} is {short(v)}, where a group or object is expected")
    return v


def short(v: Any, n: int = 60) -> str:
    text = repr(getattr(v, "value", v))
    return text if len(text) <= n else text[:n] + "..."


def finite(meta: M, path: Path, keywords: dict[str, str]) -> M:
    """Refuse a label whose numbers hdabench uses are NaN or infinite, naming the keyword."""
    for key, value in meta.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"{path}: label keyword {keywords.get(key, key)} = {value}: not a finite number")
        numbers = value if isinstance(value, tuple) and not hasattr(value, "units") else ()
        if any(isinstance(x, float) and not math.isfinite(x) for x in numbers):
            raise InputError(f"{path}: label keyword {keywords.get(key, key)} = {value}: not finite numbers")
    return meta


def text(v: Any) -> str | None:
    if v is None:
        return None
    return str(getattr(v, "value", v)).strip() or None


def pair(a: Any, b: Any) -> tuple[float, float] | None:
    x, y = number(a), number(b)
    return (x, y) if x is not None and y is not None else None
