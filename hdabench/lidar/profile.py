"""Flash-lidar sensor profiles for the ``lidar`` track (``hdabench/data/lidars.toml``).

A profile names the sensor geometry (altitude, line of sight off nadir, beam spacing) and its
errors (range noise, dropouts), each number with its source, and the sensor model that turns
a truth DEM into what the sensor sees: ``parallel`` (:mod:`.parallel`, version ``lidar-1``) or
``perspective`` (:mod:`.perspective`, version ``lidar-perspective-1``). :mod:`.simulate` is
the one entry point that runs the profile's model.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from hdabench.util.errors import InputError, did_you_mean
from hdabench.util.tomlfile import builtin_profiles

_FIELDS = ("array_px", "range_sigma_m", "altitude_m", "ifov_mrad", "off_nadir_deg", "dropout_fraction")
# each sensor model and its version (:mod:`.parallel`, :mod:`.perspective`); a change of a
# model is a new version here, never a silent edit
MODEL_VERSIONS = {"parallel": "lidar-1", "perspective": "lidar-perspective-1"}
MODELS = tuple(MODEL_VERSIONS)


@dataclass(frozen=True)
class LidarProfile:
    """A flash-lidar profile (``hdabench/data/lidars.toml``); ``sources`` say where each number comes from."""

    name: str
    array_px: int
    range_sigma_m: float
    altitude_m: float
    ifov_mrad: float
    off_nadir_deg: float
    dropout_fraction: float
    description: str = ""
    sources: dict[str, str] = field(default_factory=dict, hash=False, compare=False)
    model: str = "parallel"  # or "perspective" (module docstring)

    def __post_init__(self) -> None:
        ok = (
            self.array_px >= 1 and self.range_sigma_m >= 0 and self.altitude_m > 0 and self.ifov_mrad >= 0
            and 0 <= self.off_nadir_deg < 80 and 0 <= self.dropout_fraction < 1
        )  # fmt: skip
        if not ok:
            raise InputError(f"lidar profile {self.name!r}: a value is out of range ({self})")
        if self.model not in MODELS:
            raise InputError(f"lidar profile {self.name!r}: model must be one of {', '.join(MODELS)}")

    @property
    def version(self) -> str:
        """The version of the sensor model this profile uses."""
        return MODEL_VERSIONS[self.model]

    @property
    def post_spacing_m(self) -> float:
        """Ground spacing of the lidar posts (m); 0 = the scene grid's."""
        return self.altitude_m * self.ifov_mrad * 1e-3

    def to_dict(self) -> dict[str, object]:
        """The profile as recorded in run.json (``model`` only where it is not the original
        parallel one, so the runs made before it existed keep their identity)."""
        skip = {"sources"} | ({"model"} if self.model == "parallel" else set())
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}


def lidar_profiles() -> dict[str, LidarProfile]:
    """The built-in lidar profiles by name."""
    out = {}
    for name, kw in builtin_profiles("lidars.toml", _FIELDS, "lidar profile", optional=("model",)).items():
        kw["array_px"] = int(kw["array_px"])
        kw.update({k: float(kw[k]) for k in _FIELDS[1:]})
        out[name] = LidarProfile(**kw)
    return out


def get_lidar(name: str) -> LidarProfile:
    """A built-in lidar profile, with "did you mean" on a typo."""
    profiles = lidar_profiles()
    if name not in profiles:
        raise InputError(f"unknown lidar profile {name!r}{did_you_mean(name, list(profiles))}")
    return profiles[name]
