"""The Scene contract: one typed object that flows through hdabench.

A :class:`Scene` holds everything known about a landing area: the nadir image, the
optional descent frames and lidar DEM, the DEM-derived truth and the labelled
craters and rocks. A method only ever sees a :class:`SceneInput` (``Scene.input``:
a scene holds its input, it is not one), which has no truth and no labels. Arrays stored in a scene are
read-only views, so a frozen scene cannot be changed by accident.

Conventions: rows grow southwards, columns eastwards; feature positions ``x``
(column) and ``y`` (row) are in pixels, with pixel (r, c) centred at x = c, y = r.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.model.crs import BODIES
from hdabench.model.flight import LandingContext
from hdabench.util.errors import InputError

FloatMap = NDArray[np.float32]
BoolMap = NDArray[np.bool_]
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")


def _frozen_array(obj: object, name: str, value: Any, dtype: type, ndim: int) -> NDArray[Any]:
    arr = np.asarray(value)
    if arr.ndim != ndim:
        raise InputError(f"{type(obj).__name__}.{name}: expected {ndim}-D array, got shape {arr.shape}")
    if dtype is np.bool_ and arr.dtype != np.bool_ and not np.isin(arr, (0, 1)).all():
        raise InputError(f"{type(obj).__name__}.{name}: mask must hold only 0/1")
    view: NDArray[Any] = np.array(arr, dtype=dtype, copy=True)
    view.flags.writeable = False
    object.__setattr__(obj, name, view)
    return view


@dataclass(frozen=True)
class Sun:
    """Sun direction at the scene centre: incidence from vertical and azimuth clockwise from north (deg)."""

    incidence_deg: float
    azimuth_deg: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.incidence_deg <= 180.0:
            raise InputError(f"sun incidence must be in [0, 180] deg, got {self.incidence_deg}")
        object.__setattr__(self, "azimuth_deg", float(self.azimuth_deg) % 360.0)

    @property
    def elevation_deg(self) -> float:
        """Sun elevation above the horizon (deg)."""
        return 90.0 - self.incidence_deg


@dataclass(frozen=True, eq=False)
class DescentFrame:
    """One descent-camera frame: image and pinhole pose (x_cam = R @ X_world + t).

    ``K`` is the 3x3 intrinsic matrix in pixels; ``R`` (3x3) and ``t`` (3, metres)
    map scene map coordinates (x east, y north, z up, metres) to the camera frame.
    ``time_s``: the frame's time (s after the first frame), None where the sequence does not
    record it (the ``landing`` track needs it: :func:`hdabench.harness.landing.plan.frame_times`).
    """

    image: FloatMap
    K: NDArray[np.float64]
    R: NDArray[np.float64]
    t: NDArray[np.float64]
    bits: int = 16  # the image holds DN / (2^bits - 1); frames are stored as these DN
    time_s: float | None = None  # when it was taken (s from the sequence's first frame), where known

    def __post_init__(self) -> None:
        if not 1 <= int(self.bits) <= 16:
            raise InputError(f"DescentFrame.bits must be 1..16, got {self.bits}")
        if self.time_s is not None:
            number = isinstance(self.time_s, int | float) and not isinstance(self.time_s, bool)
            if not number or not math.isfinite(float(self.time_s)) or self.time_s < 0:
                raise InputError(f"DescentFrame.time_s must be finite seconds >= 0, got {self.time_s!r}")
            object.__setattr__(self, "time_s", float(self.time_s))
        _frozen_array(self, "image", self.image, np.float32, 2)
        for name, shape in (("K", (3, 3)), ("R", (3, 3)), ("t", (3,))):
            arr = _frozen_array(self, name, getattr(self, name), np.float64, len(shape))
            if arr.shape != shape or not np.isfinite(arr).all():
                raise InputError(
                    f"DescentFrame.{name}: expected finite array of shape {shape}, got {arr.shape}"
                )


@dataclass(frozen=True, eq=False)
class FramePose:
    """A true camera pose of a descent frame (x_cam = R @ X_world + t): truth, never method input."""

    R: NDArray[np.float64]
    t: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name, shape in (("R", (3, 3)), ("t", (3,))):
            arr = _frozen_array(self, name, getattr(self, name), np.float64, len(shape))
            if arr.shape != shape or not np.isfinite(arr).all():
                raise InputError(f"FramePose.{name}: expected finite array of shape {shape}, got {arr.shape}")


@dataclass(frozen=True, eq=False)
class FeatureTable:
    """Labelled features: position (px), diameter (m) and vertical size (m).

    For craters ``size_m`` is depth below the pre-impact surface; for rocks it is
    height above the ground.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    diameter_m: NDArray[np.float64]
    size_m: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):
            arr = _frozen_array(self, f.name, getattr(self, f.name), np.float64, 1)
            if n is not None and arr.shape[0] != n:
                raise InputError(f"FeatureTable.{f.name}: {arr.shape[0]} rows, expected {n}")
            n = arr.shape[0]

    def __len__(self) -> int:
        return int(self.x.shape[0])

    @classmethod
    def empty(cls) -> FeatureTable:
        """A table with no features."""
        z = np.zeros(0)
        return cls(z, z, z, z)


@dataclass(frozen=True, eq=False)
class TruthLayers:
    """DEM-derived truth on the scene grid.

    ``dem_m`` heights (m, NaN = no data); ``slope_deg`` and ``roughness_m`` at each
    landing centre (NaN where invalid); ``shadow`` cast-shadow mask; ``valid`` (whole
    footprint has data) and ``safe`` masks; ``lander`` and ``definition`` name the
    profile and versioned truth definition that produced them.
    """

    dem_m: FloatMap
    slope_deg: FloatMap
    roughness_m: FloatMap
    shadow: BoolMap
    valid: BoolMap
    safe: BoolMap
    lander: str
    definition: str

    def __post_init__(self) -> None:
        shape = None
        for name, dtype in (
            ("dem_m", np.float32),
            ("slope_deg", np.float32),
            ("roughness_m", np.float32),
            ("shadow", np.bool_),
            ("valid", np.bool_),
            ("safe", np.bool_),
        ):
            arr = _frozen_array(self, name, getattr(self, name), dtype, 2)
            if shape is not None and arr.shape != shape:
                raise InputError(f"TruthLayers.{name}: shape {arr.shape} differs from dem_m {shape}")
            shape = arr.shape
        if (self.safe & ~self.valid).any():
            raise InputError("TruthLayers: a centre is marked safe but not valid")


@dataclass(frozen=True)
class Provenance:
    """Where a scene came from: source product ids, generator, version and seed."""

    generator: str
    generator_version: str
    seed: int | None = None
    sources: tuple[str, ...] = ()
    params: dict[str, Any] = field(default_factory=dict, hash=False)


LAYER_NAMES = ("image", "lidar_dem_m")


@dataclass(frozen=True, eq=False)
class SceneInput:
    """What a method may see: the scene without truth or feature labels.

    ``lander`` names the lander profile the scene is judged for (the task, not truth).
    ``landing``: on the ``landing`` track, the decision point's guidance state (the frames are
    then the frames so far, and ``image`` holds no nadir ortho: it is NaN); None elsewhere.
    """

    id: str
    body: str
    gsd_m: float
    crs_wkt: str
    transform: tuple[float, float, float, float, float, float]
    sun: Sun
    image: FloatMap
    frames: tuple[DescentFrame, ...] = ()
    lidar_dem_m: FloatMap | None = None
    lander: str = "nova-c"
    landing: LandingContext | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not _ID.match(self.id):
            raise InputError(f"scene id {self.id!r} must be 1-128 of [A-Za-z0-9._-], starting alphanumeric")
        if self.body not in BODIES:
            raise InputError(f"scene {self.id}: unknown body {self.body!r} (known: {', '.join(BODIES)})")
        if not (np.isfinite(self.gsd_m) and self.gsd_m > 0):
            raise InputError(f"scene {self.id}: gsd_m must be positive, got {self.gsd_m}")
        if len(self.transform) != 6:
            raise InputError(f"scene {self.id}: transform needs 6 affine coefficients")
        object.__setattr__(self, "transform", tuple(float(v) for v in self.transform))
        object.__setattr__(self, "frames", tuple(self.frames))
        img = _frozen_array(self, "image", self.image, np.float32, 2)
        if self.lidar_dem_m is not None:
            lid = _frozen_array(self, "lidar_dem_m", self.lidar_dem_m, np.float32, 2)
            if lid.shape != img.shape:
                raise InputError(f"scene {self.id}: lidar_dem_m shape {lid.shape} != image {img.shape}")

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the scene grid."""
        return (int(self.image.shape[0]), int(self.image.shape[1]))


@dataclass(frozen=True, eq=False)
class Scene:
    """A benchmark scene: the method's input plus required truth, labels and provenance.

    Composition, not inheritance: a ``Scene`` *holds* its :class:`SceneInput` (``input``)
    and is not one, so nothing typed as method input can carry truth (mypy refuses a
    ``Scene`` where a ``SceneInput`` is expected). The read-only properties below forward
    the input's fields for convenience.
    """

    input: SceneInput
    truth: TruthLayers
    craters: FeatureTable = field(default_factory=FeatureTable.empty)
    rocks: FeatureTable = field(default_factory=FeatureTable.empty)
    provenance: Provenance = field(default_factory=lambda: Provenance("unknown", "0"))
    true_poses: tuple[FramePose, ...] = ()  # one per descent frame, where the poses are known

    def __post_init__(self) -> None:
        if not isinstance(self.input, SceneInput):
            raise InputError(f"Scene.input must be a SceneInput, got {type(self.input).__name__}")
        object.__setattr__(self, "true_poses", tuple(self.true_poses))
        if self.true_poses and len(self.true_poses) != len(self.input.frames):
            raise InputError(
                f"scene {self.input.id}: {len(self.true_poses)} true poses "
                f"for {len(self.input.frames)} frames"
            )
        if not isinstance(self.truth, TruthLayers):
            raise InputError(f"scene {self.input.id}: truth layers are required")
        if self.truth.dem_m.shape != self.shape:
            raise InputError(f"scene {self.id}: truth shape {self.truth.dem_m.shape} != image {self.shape}")
        if self.truth.lander != self.lander:
            raise InputError(
                f"scene {self.id}: truth is for {self.truth.lander!r}, scene lander {self.lander!r}"
            )

    @property
    def id(self) -> str:
        """The input's scene id."""
        return self.input.id

    @property
    def body(self) -> str:
        """The input's target body (moon, mars)."""
        return self.input.body

    @property
    def gsd_m(self) -> float:
        """The input's ground sample distance (m/px)."""
        return self.input.gsd_m

    @property
    def crs_wkt(self) -> str:
        """The input's CRS of the scene grid (WKT)."""
        return self.input.crs_wkt

    @property
    def transform(self) -> tuple[float, float, float, float, float, float]:
        """The input's affine transform of the grid."""
        return self.input.transform

    @property
    def sun(self) -> Sun:
        """The input's sun direction."""
        return self.input.sun

    @property
    def image(self) -> FloatMap:
        """The input's nadir image (float32)."""
        return self.input.image

    @property
    def frames(self) -> tuple[DescentFrame, ...]:
        """The input's descent frames."""
        return self.input.frames

    @property
    def lidar_dem_m(self) -> FloatMap | None:
        """The input's noisy lidar DEM (m), None without one."""
        return self.input.lidar_dem_m

    @property
    def lander(self) -> str:
        """The input's lander profile the scene is judged for."""
        return self.input.lander

    @property
    def shape(self) -> tuple[int, int]:
        """The input's (rows, cols) of the grid."""
        return self.input.shape
