"""A flash-lidar sensor model for the ``lidar`` track: a noisy DEM on the scene grid.

The lidar looks at the landing area from ``altitude_m`` along a line of sight
``off_nadir_deg`` off nadir, from the sun's side (azimuth of the sun: the approach flies
down-sun, as landers do to see the terrain lit). It samples the terrain at posts spaced
``altitude_m x ifov_mrad`` on the ground (the detector array is scanned over the area;
``ifov_mrad`` 0 = the scene grid's own posts) and measures each post's height with
Gaussian range noise (``range_sigma_m`` along the line of sight, so cos(off-nadir) of it
vertically). Posts the terrain hides from the line of sight (occlusion gaps, found by the
cast-shadow test along the view direction) and a random ``dropout_fraction`` of beams
return nothing. The posts are gridded back onto the scene grid bilinearly; a cell next to
a post without return is NaN. Noise and dropouts are seeded per scene.

That is the ``parallel`` model (version ``lidar-1``). A profile with ``model =
"perspective"`` casts the beams from one sensor position onto the terrain mesh instead
(:mod:`hdabench.lidar_cast`, version ``lidar-perspective-1``).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, fields

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.errors import InputError, did_you_mean
from hdabench.render.shadows import cast_shadows
from hdabench.tomlfile import builtin_profiles

VERSION = "lidar-1"
_FIELDS = ("array_px", "range_sigma_m", "altitude_m", "ifov_mrad", "off_nadir_deg", "dropout_fraction")
MODELS = ("parallel", "perspective")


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
        from hdabench import lidar_cast

        return VERSION if self.model == "parallel" else lidar_cast.VERSION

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


def scene_seed(scene_id: str, profile: LidarProfile) -> int:
    """The seed of a scene's lidar noise: fixed by the scene id and profile name."""
    return int.from_bytes(
        hashlib.sha256(f"{VERSION}:{profile.name}:{scene_id}".encode()).digest()[:8], "little"
    )


def simulate_dem(
    dem_m: NDArray[np.floating],
    gsd_m: float,
    profile: LidarProfile,
    view_azimuth_deg: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """The lidar DEM of the truth ``dem_m`` (m, NaN = no data) on the same grid (module docstring)."""
    if profile.model == "perspective":
        from hdabench.lidar_cast import cast_dem

        return cast_dem(dem_m, gsd_m, profile, view_azimuth_deg, rng)
    z = np.asarray(dem_m, np.float64)
    h, w = z.shape
    hidden = ~np.isfinite(z)
    if profile.off_nadir_deg > 0:
        filled = np.where(hidden, np.nanmedian(z) if (~hidden).any() else 0.0, z)
        hidden = hidden | cast_shadows(filled, gsd_m, profile.off_nadir_deg, view_azimuth_deg)
    step = max(1.0, profile.post_spacing_m / gsd_m)  # posts finer than the grid (or 0): one per cell
    # posts at fractional grid positions (rows, cols), spaced step cells
    pr = np.arange(0.0, h - 1 + 1e-9, step)
    pc = np.arange(0.0, w - 1 + 1e-9, step)
    mr, mc = np.meshgrid(pr.astype(np.float32), pc.astype(np.float32), indexing="ij")
    zf = np.where(np.isfinite(z), z, 0.0).astype(np.float32)
    post = cv2.remap(zf, mc, mr, cv2.INTER_LINEAR).astype(np.float64)
    bad = cv2.remap(hidden.astype(np.float32), mc, mr, cv2.INTER_LINEAR) > 0
    sigma_z = profile.range_sigma_m * math.cos(math.radians(profile.off_nadir_deg))
    if sigma_z > 0:
        post = post + rng.normal(0.0, sigma_z, post.shape)
    if profile.dropout_fraction > 0:
        bad |= rng.random(post.shape) < profile.dropout_fraction
    post[bad] = np.nan
    if step == 1.0 and post.shape == z.shape:
        return post.astype(np.float32)
    # back to the grid: bilinear between posts (NaN where a neighbouring post is missing)
    gr = (np.arange(h) / step).astype(np.float32)
    gc = (np.arange(w) / step).astype(np.float32)
    gm_r, gm_c = np.meshgrid(gr, gc, indexing="ij")
    out = cv2.remap(post.astype(np.float32), gm_c, gm_r, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(out, np.float32)
