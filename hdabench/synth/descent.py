"""A synthetic descent scene: a landing-area scene plus a rendered descent image sequence.

The landing area (truth grid, nadir image, labels) is exactly the scene
:func:`hdabench.synth.scene_gen.generate_scene` makes for the same spec. The camera flies
the glide approach of :mod:`hdabench.render.trajectory` and sees far more ground than the
landing area at 400 m, so the landing area is set into a wider terrain of the same class on
a coarser grid (``outer_gsd_m``, 0.25 m: frames at 400 m resolve about 0.25 m per pixel), whose heights
are pulled onto the landing area's along a 20 m band around it so the two meet without a
step. Frames are perspective renders of both grids (:mod:`hdabench.render.perspective`)
through the camera profile scaled to ``frame_px``, with the sun of the scene; the method
gets the navigation poses, the scene keeps the true ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.ndimage import distance_transform_edt, map_coordinates

from hdabench.model.scene import DescentFrame, FramePose, Scene, SceneInput
from hdabench.render.camera import PinholeCamera, frame_camera, get_camera, rays_through
from hdabench.render.perspective import PERSPECTIVE_VERSION, HeightGrid, TerrainScene, render_frame
from hdabench.render.trajectory import GlideApproach, Pose, glide_poses, navigation_estimate
from hdabench.synth.albedo import albedo_map
from hdabench.synth.scene_gen import SceneSpec, generate_scene_albedo
from hdabench.synth.terrain import generate_terrain
from hdabench.util.errors import InputError
from hdabench.util.fixedfilters import gaussian_filter

BLEND_M = 20.0  # width of the band where the outer terrain is pulled onto the landing area
DETAIL_M = 1.0  # ... and where the landing area's small-scale relief at its edge fades out
SMOOTH_M = 3.0  # Gaussian scale (m) separating that relief from the smooth height offset
MARGIN_M = 15.0  # ground beyond the frames' view that the outer terrain still covers
MAX_FRAMES = 50


@dataclass(frozen=True)
class DescentSpec:
    """What determines one descent scene: the landing-area spec and the sequence's settings."""

    scene: SceneSpec
    n_frames: int = 20
    frame_px: int = 1024
    camera: str = "rpi-5mp"
    approach: GlideApproach = field(default_factory=GlideApproach)
    outer_gsd_m: float = 0.25

    def __post_init__(self) -> None:
        if not 2 <= self.n_frames <= MAX_FRAMES:
            raise InputError(f"--frames must be in 2..{MAX_FRAMES}, got {self.n_frames}")
        if self.frame_px < 16:
            raise InputError(f"frames must be at least 16 px, got {self.frame_px}")

    @property
    def scene_id(self) -> str:
        return self.scene.scene_id

    def params(self) -> dict[str, object]:
        """Plain-data description recorded in provenance (resume checks it)."""
        a = self.approach
        return {
            **self.scene.params(),
            "frames": self.n_frames,
            "frame_px": self.frame_px,
            "camera": self.camera,
            "outer_gsd_m": self.outer_gsd_m,
            "renderer": PERSPECTIVE_VERSION,
            "approach": {k: getattr(a, k) for k in a.__dataclass_fields__},
        }


def ground_extent(cam: PinholeCamera, poses: list[Pose], z_m: float) -> float:
    """Largest |x| or |y| (m) where the frames' border rays meet the plane z = ``z_m``."""
    cu = np.arange(cam.width) + 0.5
    rv = np.arange(cam.height) + 0.5
    u = np.concatenate([cu, cu, np.full(cam.height, 0.5), np.full(cam.height, cam.width - 0.5)])
    v = np.concatenate([np.full(cam.width, 0.5), np.full(cam.width, cam.height - 0.5), rv, rv])
    far = 0.0
    for p in poses:  # only the border pixels' rays
        o, edge = rays_through(cam, p.R, p.t, u, v)
        if (edge[:, 2] >= -1e-6).any():
            raise InputError("a frame looks at or above the horizon; the approach is too oblique")
        s = (z_m - o[2]) / edge[:, 2]
        g = o[None, :2] + edge[:, :2] * s[:, None]
        far = max(far, float(np.abs(g).max()))
    return far


def _blend(outer: np.ndarray, inner: np.ndarray, og: HeightGrid, ig: HeightGrid) -> np.ndarray:
    """Outer heights set to the landing area's inside it, pulled onto them across BLEND_M."""
    rows, cols = outer.shape
    yy, xx = np.mgrid[0:rows, 0:cols]
    x = og.x0_m + xx * og.gsd_m
    y = og.y0_m - yy * og.gsd_m
    inside = ig.contains(x, y)
    r = (ig.y0_m - y[inside]) / ig.gsd_m
    c = (x[inside] - ig.x0_m) / ig.gsd_m
    diff = np.zeros_like(outer)
    diff[inside] = map_coordinates(inner, [r, c], order=1) - outer[inside]
    dist, (ir, ic) = distance_transform_edt(~inside, return_indices=True)
    nearest = diff[ir, ic]  # continuous at the edge, but streaks the edge's detail outwards
    smooth = gaussian_filter(nearest, SMOOTH_M / og.gsd_m, mode="nearest")
    d_m = dist * og.gsd_m

    def smoothstep(width_m: float) -> np.ndarray:
        w = np.clip(1.0 - d_m / width_m, 0.0, 1.0)
        return w * w * (3 - 2 * w)  # no kink at either edge of the band

    # the smooth part of the difference fades over BLEND_M, its detail within DETAIL_M
    ext = smooth + (nearest - smooth) * smoothstep(DETAIL_M)
    return np.asarray(outer + ext * smoothstep(BLEND_M), dtype=np.float64)


def generate_descent_scene(spec: DescentSpec) -> Scene:
    """Generate the descent scene described by ``spec`` (deterministic)."""
    base, albedo = generate_scene_albedo(spec.scene)
    s = spec.scene
    rng = np.random.default_rng(np.random.SeedSequence([s.seed, s.index, 0xDE5C]))
    half = s.size * s.gsd_m / 2.0
    ig = HeightGrid(
        base.truth.dem_m.astype(np.float64), albedo, -half + s.gsd_m / 2, half - s.gsd_m / 2, s.gsd_m
    )
    centre = (s.size - 1) / 2.0
    aim = np.array([0.0, 0.0, float(map_coordinates(ig.dem_m, [[centre], [centre]], order=1)[0])])
    heading = float(rng.uniform(0.0, 360.0))
    poses = glide_poses(spec.approach, aim, heading, spec.n_frames)
    nav = navigation_estimate(poses, spec.approach, rng)
    profile = get_camera(spec.camera)
    cam = frame_camera(profile, spec.frame_px)

    relief = float(np.ptp(ig.dem_m))
    reach = ground_extent(cam, poses, aim[2] - relief - 5.0) + MARGIN_M
    n_out = 2 * math.ceil(reach / spec.outer_gsd_m) + 1
    terrain = generate_terrain(s.terrain, n_out, spec.outer_gsd_m, rng)
    o_half = (n_out - 1) / 2.0 * spec.outer_gsd_m
    og = HeightGrid(terrain.dem_m, albedo_map(terrain.dem_m.shape, rng), -o_half, o_half, spec.outer_gsd_m)
    outer = _blend(np.asarray(terrain.dem_m, np.float64), ig.dem_m, og, ig)
    og = replace(og, dem_m=outer)
    scene3d = TerrainScene([ig, og])
    sun = base.sun
    frames = []
    for k, (true_p, nav_p) in enumerate(zip(poses, nav, strict=False)):
        image = render_frame(
            scene3d,
            cam,
            true_p.R,
            true_p.t,
            sun.incidence_deg,
            sun.azimuth_deg,
            profile.sensor(),
            rng,
            where=f"scene {base.id} frame {k}",
        )
        frames.append(DescentFrame(image=image, K=cam.K, R=nav_p.R, t=nav_p.t, bits=profile.bits))
    inp: SceneInput = replace(base.input, frames=tuple(frames))
    prov = replace(
        base.provenance, params={**base.provenance.params, **spec.params(), "heading_deg": heading}
    )
    return replace(base, input=inp, provenance=prov, true_poses=tuple(FramePose(p.R, p.t) for p in poses))
