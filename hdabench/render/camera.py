"""Pinhole descent cameras: profiles, intrinsics, poses and projection.

Conventions are COLMAP's (Schoenberger & Frahm 2016), so poses can be written as a COLMAP
text model as they are: a world point X (scene map frame: x east, y north, z up, metres)
maps to camera coordinates ``x_cam = R @ X + t`` with the camera looking along +z, x to the
right of the image and y down it; pixel coordinates are ``(u, v) = (fx x/z + cx, fy y/z + cy)``
with the centre of the top-left pixel at (0.5, 0.5). The camera centre is ``C = -R.T @ t``.

Camera profiles live in ``hdabench/data/cameras.toml`` with a source note for every number
(like lander profiles); :func:`frame_camera` scales a profile to the frame size used, keeping
its field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from hdabench.render.sensor import Sensor
from hdabench.util import fixedla
from hdabench.util.errors import InputError, did_you_mean
from hdabench.util.tomlfile import builtin_profiles

_FIELDS = (
    "width_px",
    "height_px",
    "fx_px",
    "fy_px",
    "cx_px",
    "cy_px",
    "bits",
    "full_well_e",
    "read_noise_e",
    "blur_px",
    "exposure_if",
)


@dataclass(frozen=True)
class CameraProfile:
    """A descent camera as published: native frame size, intrinsics (px) and sensor."""

    name: str
    description: str
    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    bits: int
    full_well_e: float
    read_noise_e: float
    blur_px: float
    exposure_if: float
    sources: dict[str, str] = field(default_factory=dict, compare=False, hash=False)

    @property
    def fov_x_deg(self) -> float:
        """Horizontal field of view (deg)."""
        return math.degrees(2.0 * math.atan(self.width_px / 2.0 / self.fx_px))

    @property
    def fov_y_deg(self) -> float:
        """Vertical field of view (deg)."""
        return math.degrees(2.0 * math.atan(self.height_px / 2.0 / self.fy_px))

    def sensor(self) -> Sensor:
        """The profile's sensor (noise, blur, quantisation)."""
        return Sensor(self.full_well_e, self.exposure_if, self.read_noise_e, self.blur_px, self.bits)


def camera_profiles() -> dict[str, CameraProfile]:
    """The built-in camera profiles by name."""
    return {
        n: CameraProfile(**kw)
        for n, kw in builtin_profiles("cameras.toml", _FIELDS, "camera profile").items()
    }


def get_camera(name: str) -> CameraProfile:
    """A built-in camera profile, with "did you mean" on a typo."""
    profiles = camera_profiles()
    if name not in profiles:
        raise InputError(f"unknown camera {name!r}{did_you_mean(name, list(profiles))}")
    return profiles[name]


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of one frame size: ``K`` (3x3, px) and the frame's width and height (px)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise InputError(f"camera frame must be at least 1x1 px, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0 and math.isfinite(self.fx) and math.isfinite(self.fy)):
            raise InputError(f"camera focal lengths must be positive, got fx={self.fx}, fy={self.fy}")

    @property
    def K(self) -> NDArray[np.float64]:  # noqa: N802 (the standard name of the intrinsic matrix)
        """The intrinsic matrix (Posada 2020, eq. 2.3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K: NDArray[np.floating], width: int, height: int) -> PinholeCamera:
        """A camera from a 3x3 intrinsic matrix (no skew)."""
        k = np.asarray(K, dtype=np.float64)
        if k.shape != (3, 3) or abs(k[0, 1]) > 1e-9 or not np.allclose(k[2], [0, 0, 1]):
            raise InputError(f"intrinsic matrix must be [[fx,0,cx],[0,fy,cy],[0,0,1]], got {k.tolist()}")
        return cls(width, height, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]))


def frame_camera(profile: CameraProfile, width: int, height: int | None = None) -> PinholeCamera:
    """``profile`` scaled to a ``width`` x ``height`` frame (default square), same field of view."""
    h = width if height is None else height
    sx, sy = width / profile.width_px, h / profile.height_px
    return PinholeCamera(
        width, h, profile.fx_px * sx, profile.fy_px * sy, profile.cx_px * sx, profile.cy_px * sy
    )


def look_at(
    centre: NDArray[np.floating],
    target: NDArray[np.floating],
    up: tuple[float, float, float] = (0.0, 1.0, 0.0),
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pose (R, t) of a camera at ``centre`` looking at ``target`` (world metres).

    The image's "up" (-y) points as close to the world direction ``up`` as possible
    (default north); ``up`` must not be parallel to the viewing direction.
    """
    c = np.asarray(centre, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - c
    if not fixedla.norm3(z) > 0:
        raise InputError("camera centre and target coincide")
    z /= fixedla.norm3(z)  # fixedla: products in a fixed order, no BLAS (the same bits on every CPU)
    x = np.cross(z, np.asarray(up, dtype=np.float64))
    if fixedla.norm3(x) < 1e-9:
        raise InputError("camera 'up' direction is parallel to the viewing direction")
    x /= fixedla.norm3(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, fixedla.matvec(-R, c)


def project(
    cam: PinholeCamera, R: NDArray[np.floating], t: NDArray[np.floating], points: NDArray[np.floating]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixel coordinates (n, 2: u, v) and depths (n, metres along the optical axis) of world points."""
    xc = rows_times(np.asarray(points, dtype=np.float64), np.asarray(R, dtype=np.float64).T) + np.asarray(
        t, dtype=np.float64
    )
    z = xc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack([cam.fx * xc[:, 0] / z + cam.cx, cam.fy * xc[:, 1] / z + cam.cy], axis=1)
    return uv, z


def pixel_rays(
    cam: PinholeCamera, R: NDArray[np.floating], t: NDArray[np.floating]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World origin (3,) and unit directions (height, width, 3) of the rays through pixel centres."""
    cols, rows = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    return rays_through(cam, R, t, cols + 0.5, rows + 0.5)


def rays_through(
    cam: PinholeCamera,
    R: NDArray[np.floating],
    t: NDArray[np.floating],
    u: NDArray[np.floating],
    v: NDArray[np.floating],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World origin (3,) and unit directions (``u.shape`` + (3,)) of the rays through image
    points ``(u, v)`` (pixel coordinates, COLMAP convention)."""
    Rm = np.asarray(R, dtype=np.float64)
    uu = np.asarray(u, dtype=np.float64)
    d = np.empty((*uu.shape, 3))
    d[..., 0] = (uu - cam.cx) / cam.fx
    d[..., 1] = (np.asarray(v, dtype=np.float64) - cam.cy) / cam.fy
    d[..., 2] = 1.0
    d = rows_times(d, Rm)  # rows of R are the camera axes in world coordinates: world dir = R.T @ d
    d /= fixedla.row_norms(d)
    return fixedla.tmatvec(-Rm, t), d


def rows_times(v: NDArray[np.floating], M: NDArray[np.floating]) -> NDArray[np.float64]:
    """``v @ M`` for vectors of 3 on the last axis of ``v`` and a 3x3 ``M``, as products summed
    in order (no BLAS kernel, whose fused multiply-adds depend on the CPU): the same bits on
    every machine."""
    v = np.asarray(v, np.float64)
    return np.asarray(v[..., 0:1] * M[0] + v[..., 1:2] * M[1] + v[..., 2:3] * M[2], np.float64)


def check_rotation(R: NDArray[np.floating], where: str) -> NDArray[np.float64]:
    """``R`` as float64 if it is a proper rotation matrix (orthonormal, det +1), else a clear error."""
    m = np.asarray(R, dtype=np.float64)
    if m.shape != (3, 3) or not np.isfinite(m).all():
        raise InputError(f"{where}: rotation must be a finite 3x3 matrix")
    err = float(np.abs(fixedla.matmul3(m, m.T) - np.eye(3)).max())
    det = fixedla.det3(m)
    if err > 1e-6 or det < 0:
        raise InputError(f"{where}: not a rotation matrix (|R R^T - I| = {err:.2g}, det = {det:.3g})")
    return m
