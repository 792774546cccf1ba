"""Descent trajectories for the sequence track: true camera poses and navigation estimates.

The approach (after the RPI/SEAL Nova-C sequences of the seed thesis: Posada 2020, sec. 4.4
and Fig. 4.17, HDA from about 400 m down to about 150 m over about 10 s) is a straight
glide with the camera always pointed at the aim point (the landing area's centre). A pure
vertical drop onto the aim point, or a glide aimed at it, keeps the aim point at the focus
of expansion, where frames have no parallax and structure from motion sees no depth. So the
glide here is aimed past the landing area: the line of sight to the aim point starts
``start_off_nadir_deg`` off the vertical and ends ``end_off_nadir_deg`` off it, and that swing
(15 deg by default) is the stereo angle structure from motion works with. With the defaults
the flight path descends 250 m over 132 m of ground track (62 deg below the horizontal).

Frames are evenly spaced in time over ``duration_s``; the navigation estimate a method
receives is the true pose with seeded Gaussian errors (1 sigma per axis) on the camera
centre and on the attitude (a small rotation about a random axis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdabench.render.camera import look_at
from hdabench.util import fixedla
from hdabench.util.errors import InputError


@dataclass(frozen=True)
class GlideApproach:
    """A straight descent with the camera on the aim point; numbers are "assumed" unless noted.

    ``start_altitude_m`` / ``end_altitude_m``: about 400 m and 150 m (Posada 2020, sec. 4.4);
    ``duration_s``: about 10 s (same); ``nav_position_sigma_m`` and ``nav_attitude_sigma_deg``:
    1-sigma navigation errors per axis (assumed: terrain-relative navigation at a few hundred
    metres, e.g. Johnson et al. 2017 report metre-level position errors).
    """

    start_altitude_m: float = 400.0
    end_altitude_m: float = 150.0
    start_off_nadir_deg: float = 20.0
    end_off_nadir_deg: float = 5.0
    duration_s: float = 10.0
    nav_position_sigma_m: float = 1.0
    nav_attitude_sigma_deg: float = 0.05

    def __post_init__(self) -> None:
        if not 0 < self.end_altitude_m < self.start_altitude_m:
            raise InputError("approach altitudes must satisfy 0 < end < start")
        if not 0 <= self.end_off_nadir_deg < self.start_off_nadir_deg < 80:
            raise InputError("off-nadir angles must satisfy 0 <= end < start < 80 deg")
        if self.duration_s <= 0 or self.nav_position_sigma_m < 0 or self.nav_attitude_sigma_deg < 0:
            raise InputError("duration must be positive and navigation sigmas non-negative")


@dataclass(frozen=True, eq=False)
class Pose:
    """A camera pose (x_cam = R @ X + t), its centre (m, map frame) and time (s)."""

    R: NDArray[np.float64]
    t: NDArray[np.float64]
    time_s: float

    @property
    def centre(self) -> NDArray[np.float64]:
        """Camera centre in the map frame (m)."""
        return fixedla.tmatvec(-self.R, self.t)  # fixedla: no BLAS, the same bits on every CPU


def glide_poses(
    approach: GlideApproach, aim: NDArray[np.floating], heading_deg: float, n_frames: int
) -> list[Pose]:
    """True poses of ``n_frames`` frames flying towards ``heading_deg`` (clockwise from north)."""
    if n_frames < 2:
        raise InputError(f"a descent sequence needs at least 2 frames, got {n_frames}")
    a = np.asarray(aim, dtype=np.float64)
    h = math.radians(heading_deg)
    fwd = np.array([math.sin(h), math.cos(h), 0.0])
    p0 = a - fwd * approach.start_altitude_m * math.tan(math.radians(approach.start_off_nadir_deg))
    p1 = a - fwd * approach.end_altitude_m * math.tan(math.radians(approach.end_off_nadir_deg))
    p0[2] = a[2] + approach.start_altitude_m
    p1[2] = a[2] + approach.end_altitude_m
    poses = []
    for k in range(n_frames):
        s = k / (n_frames - 1)
        c = (1 - s) * p0 + s * p1
        R, t = look_at(c, a, up=tuple(fwd))
        poses.append(Pose(R, t, s * approach.duration_s))
    return poses


def _axis_angle(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    k = axis / fixedla.norm3(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + fixedla.matmul3((1 - math.cos(angle)) * kx, kx)


def navigation_estimate(poses: list[Pose], approach: GlideApproach, rng: np.random.Generator) -> list[Pose]:
    """The poses a navigation filter would report: centre and attitude perturbed (seeded)."""
    out = []
    for p in poses:
        c = p.centre + rng.normal(0.0, approach.nav_position_sigma_m, 3)
        rot = rng.normal(0.0, math.radians(approach.nav_attitude_sigma_deg), 3)  # small-angle vector
        ang = fixedla.norm3(rot)
        dR = _axis_angle(rot, ang) if ang > 0 else np.eye(3)
        R = fixedla.matmul3(dR, p.R)
        out.append(Pose(R, fixedla.matvec(-R, c), p.time_s))
    return out
