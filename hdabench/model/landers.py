"""Lander profiles: the footprint and the limits a landing centre is judged by.

Built-in profiles live in ``hdabench/data/landers.toml``; users add their own with
:func:`load_profiles` from a TOML file of the same layout (one table per lander,
and an optional ``[NAME.sources]`` table of source notes; a value without a note is
recorded as "assumed").
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any

from hdabench.util.errors import InputError, did_you_mean
from hdabench.util.tomlfile import read_toml

_NUMERIC = (
    "footprint_diameter_m",
    "pad_diameter_m",
    "max_slope_deg",
    "max_roughness_m",
    "dispersion_sigma_m",
)


@dataclass(frozen=True)
class LanderProfile:
    """A lander's footprint and hazard limits.

    Attributes:
        name: registry name, e.g. ``nova-c``.
        description: one line on what the lander is.
        footprint_diameter_m: diameter of the smallest circle holding every pad (m).
        pad_diameter_m: diameter of one footpad (m).
        n_pads: number of legs (>= 3), evenly spaced on the pad circle.
        max_slope_deg: largest safe resting tilt (deg).
        max_roughness_m: largest safe terrain height above the resting plane (m).
        dispersion_sigma_m: 1-sigma landing dispersion per horizontal axis (m).
        shadow_is_hazard: unobservable (shadowed) terrain in the footprint is unsafe.
        max_shadow_fraction: when shadow is a hazard, the largest fraction of the footprint
            area that may be in shadow (0 = any shadowed pixel makes the centre unsafe).
        divert_m: optional: how far (m, horizontal) the lander can still move its aim at the
            last hazard-detection decision, the reach of ``hda-v2``'s site queries; None for
            a profile that does not say (the metrics then use their documented default).
        divert_accel_m_s2: optional: the lateral acceleration (m/s^2) left for a divert in the
            terminal descent, the reach of the ``landing`` track (:mod:`hdabench.model.flight`).
        divert_dv_m_s: optional: the ΔV (m/s) budgeted for diverts, charged by the same track.
        sources: a source note for every field above ("assumed" where none exists).
    """

    name: str
    description: str
    footprint_diameter_m: float
    pad_diameter_m: float
    n_pads: int
    max_slope_deg: float
    max_roughness_m: float
    dispersion_sigma_m: float
    shadow_is_hazard: bool
    max_shadow_fraction: float = 0.0
    sources: dict[str, str] = field(default_factory=dict, compare=False, hash=False)
    divert_m: float | None = None
    divert_accel_m_s2: float | None = None
    divert_dv_m_s: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, as recorded in results and scene metadata (an unset optional field
        is left out, so records of profiles without it read as before)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in _OPTIONAL:
            if out[name] is None:
                del out[name]
        return out


_OPTIONAL = ("divert_m", "divert_accel_m_s2", "divert_dv_m_s")


def _profile_from_table(name: str, table: dict[str, Any], origin: str) -> LanderProfile:
    where = f"{origin}: lander {name!r}"
    known = {f.name for f in fields(LanderProfile)} - {"name"}
    unknown = set(table) - known
    if unknown:
        raise InputError(f"{where}: unknown field(s) {sorted(unknown)}; known: {sorted(known)}")
    values: dict[str, Any] = {}
    for key in _NUMERIC:
        if key not in table:
            raise InputError(f"{where}: missing field {key!r}")
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
            raise InputError(f"{where}: {key} must be a non-negative number, got {v!r}")
        values[key] = float(v)
    n_pads = table.get("n_pads")
    if isinstance(n_pads, bool) or not isinstance(n_pads, int) or n_pads < 3:
        raise InputError(f"{where}: n_pads must be an integer >= 3, got {n_pads!r}")
    if values["footprint_diameter_m"] <= 0 or values["max_slope_deg"] >= 90:
        raise InputError(f"{where}: footprint must be > 0 m and max_slope_deg < 90")
    if values["pad_diameter_m"] >= values["footprint_diameter_m"] / 2:
        raise InputError(f"{where}: pad_diameter_m must be under half the footprint diameter")
    shadow = table.get("shadow_is_hazard", True)
    if not isinstance(shadow, bool):
        raise InputError(f"{where}: shadow_is_hazard must be true or false, got {shadow!r}")
    frac = table.get("max_shadow_fraction", 0.0)
    if isinstance(frac, bool) or not isinstance(frac, int | float) or not 0.0 <= frac < 1.0:
        raise InputError(f"{where}: max_shadow_fraction must be in [0, 1), got {frac!r}")
    values["max_shadow_fraction"] = float(frac)
    for key, unit in (("divert_m", "metres"), ("divert_accel_m_s2", "m/s^2"), ("divert_dv_m_s", "m/s")):
        v = table.get(key)
        bad = isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
        if v is not None and (bad or v <= 0):
            raise InputError(f"{where}: {key} must be a positive number of {unit}, got {v!r}")
        values[key] = None if v is None else float(v)
    sources_in = table.get("sources", {})
    if not isinstance(sources_in, dict):
        raise InputError(f"{where}: [sources] must be a table of strings")
    keys: tuple[str, ...] = (*_NUMERIC, "n_pads", "shadow_is_hazard", "max_shadow_fraction")
    keys += tuple(k for k in _OPTIONAL if values[k] is not None)
    sources = {k: str(sources_in.get(k, "assumed")) for k in keys}
    return LanderProfile(
        name=name,
        description=str(table.get("description", "")),
        n_pads=n_pads,
        shadow_is_hazard=shadow,
        sources=sources,
        **values,
    )


def load_profiles(path: str | Path) -> dict[str, LanderProfile]:
    """Read lander profiles from a TOML file (same layout as the built-in table)."""
    return _profiles_from_data(read_toml(path, "lander file"), str(path))


def _profiles_from_data(data: dict[str, Any], origin: str) -> dict[str, LanderProfile]:
    out = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            raise InputError(f"{origin}: top-level key {name!r} must be a [table] of one lander")
        out[name] = _profile_from_table(name, table, origin)
    if not out:
        raise InputError(f"{origin}: no lander profiles found")
    return out


def builtin_profiles() -> dict[str, LanderProfile]:
    """The profiles shipped with hdabench."""
    text = resources.files("hdabench").joinpath("data/landers.toml").read_text(encoding="utf-8")
    return _profiles_from_data(tomllib.loads(text), "built-in landers.toml")


def get_lander(name: str, extra_file: str | Path | None = None) -> LanderProfile:
    """Look up a profile by name, or load it from a ``.toml`` path holding one profile.

    ``extra_file`` adds the profiles of a user TOML file to the built-ins.
    """
    if name.endswith(".toml") and Path(name).exists():
        found = load_profiles(name)
        if len(found) != 1:
            raise InputError(
                f"{name}: holds {len(found)} landers ({', '.join(found)}); "
                "pass --landers FILE and --lander NAME to choose one"
            )
        return next(iter(found.values()))
    profiles = builtin_profiles()
    if extra_file is not None:
        profiles.update(load_profiles(extra_file))
    if name not in profiles:
        raise InputError(f"unknown lander {name!r}{did_you_mean(name, list(profiles))}")
    return profiles[name]
