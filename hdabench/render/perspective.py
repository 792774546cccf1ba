"""Perspective frames of a DEM by ray casting (open3d ``RaycastingScene``, Embree).

The terrain is a triangle mesh of one or more height grids in the scene's map frame
(x east, y north, z up, metres; two triangles per grid cell). A primary ray through every
pixel centre finds the visible surface; a second ray from each hit towards the sun decides
cast shadow. The hit is shaded with the same lunar-Lambert photometry as the nadir images
(:mod:`.photometry`, McEwen 1991), but with this ray's own emission and phase angles, and
with the grid's central-difference normals and albedo interpolated bilinearly at the hit, so
a nadir perspective frame at the grid's GSD reproduces the nadir renderer. Sensor noise and
quantisation come last (:mod:`.sensor`).

Grids are listed finest first. A coarser grid that surrounds a finer one (terrain seen only
from far away) is lowered by ``drop_m`` under the finer one's extent, so it never hides it
and fills any crack at the seam; shading uses the finest grid that holds the hit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.render import shading
from hdabench.render.camera import PinholeCamera
from hdabench.render.photometry import sun_vector, surface_normals
from hdabench.render.sensor import Sensor, expose
from hdabench.util import fixedla
from hdabench.util.errors import HdabenchError

PERSPECTIVE_VERSION = "perspective-1"
CRACK_NUDGE = 2e-6  # direction change (rad) of a re-cast ray that slipped through an edge
SHADOW_EPS_M = (
    0.01  # shadow rays start 1 cm off the surface: clear of the flat facets under the smooth normal
)


@dataclass(frozen=True, eq=False)
class HeightGrid:
    """Heights (m) on a north-up grid: pixel (r, c) centred at (x0 + c gsd, y0 - r gsd)."""

    dem_m: NDArray[np.floating]
    albedo: NDArray[np.floating]
    x0_m: float
    y0_m: float
    gsd_m: float

    def contains(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether map points lie within the grid's outer pixel centres."""
        c = (x - self.x0_m) / self.gsd_m
        r = (self.y0_m - y) / self.gsd_m
        rows, cols = self.dem_m.shape
        return (c >= 0) & (r >= 0) & (c <= cols - 1) & (r <= rows - 1)


def as_tensor(a: NDArray[Any]) -> Any:
    """An open3d tensor sharing ``a``'s memory (its stubs do not know numpy arrays)."""
    import open3d as o3d

    return o3d.core.Tensor.from_numpy(np.ascontiguousarray(a))


def _triangles(rows: int, cols: int) -> NDArray[np.uint32]:
    idx = np.arange(rows * cols, dtype=np.uint32).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # counter-clockwise seen from above (x east, y north; rows grow southwards)
    return np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])


class TerrainScene:
    """The ray-casting scene of a list of height grids (finest first), built once per scene."""

    def __init__(self, grids: list[HeightGrid], drop_m: float = 1.0) -> None:
        import open3d as o3d  # heavy: imported only where rendering happens

        self.grids = grids
        self.shading_grids = shading.PackedGrids.pack(
            [(g.x0_m, g.y0_m, g.gsd_m, surface_normals(g.dem_m, g.gsd_m), g.albedo) for g in grids]
        )
        self.normals = [self.shading_grids.view(k) for k in range(len(grids))]
        self._scene = o3d.t.geometry.RaycastingScene()
        for k, g in enumerate(grids):
            rows, cols = g.dem_m.shape
            z = np.asarray(g.dem_m, dtype=np.float64).copy()
            yy, xx = np.mgrid[0:rows, 0:cols]
            x = g.x0_m + xx * g.gsd_m
            y = g.y0_m - yy * g.gsd_m
            if k > 0:  # under every finer grid: lowered, so it only fills seams
                inside = np.zeros(z.shape, bool)
                for fine in grids[:k]:
                    inside |= fine.contains(x, y)
                z[inside] -= drop_m
            verts = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).astype(np.float32)
            self._scene.add_triangles(as_tensor(verts), as_tensor(_triangles(rows, cols)))

    def cast(self, origins: NDArray[np.float64], dirs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance (m) along each unit ray to the terrain; inf where it misses."""
        return self.cast_rays(np.concatenate([origins, dirs], axis=1).astype(np.float32))

    def cast_rays(self, rays: NDArray[np.float32]) -> NDArray[np.float64]:
        """:meth:`cast` of rays given as open3d takes them: (n, 6) float32, origin then direction."""
        dist = np.asarray(self._scene.cast_rays(as_tensor(rays), nthreads=0)["t_hit"].numpy(), np.float64)
        miss = ~np.isfinite(dist)
        if miss.any():  # a ray through a shared triangle edge can slip through in float32: nudge it
            again = rays[miss].copy()
            again[:, 3:] += np.float32(CRACK_NUDGE)
            redo = self._scene.cast_rays(as_tensor(again), nthreads=0)["t_hit"].numpy()
            dist[np.flatnonzero(miss)] = np.asarray(redo, np.float64)
        return dist

    def occluded(self, origins: NDArray[np.float64], dirs: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each ray (from ``origins`` along unit ``dirs``) hits the terrain."""
        return self.occluded_rays(np.concatenate([origins, dirs], axis=1).astype(np.float32))

    def occluded_rays(self, rays: NDArray[np.float32]) -> NDArray[np.bool_]:
        """:meth:`occluded` of (n, 6) float32 rays."""
        return np.asarray(self._scene.test_occlusions(as_tensor(rays), nthreads=0).numpy(), np.bool_)


@dataclass(frozen=True, eq=False)
class Frame:
    """A rendered frame before the sensor: I/F, the shadow and miss masks, and hit depths."""

    radiance_if: NDArray[np.float32]
    shadow: NDArray[np.bool_]
    missed: NDArray[np.bool_]
    range_m: NDArray[np.float32]


def render_radiance(
    scene: TerrainScene,
    cam: PinholeCamera,
    R: NDArray[np.floating],
    t: NDArray[np.floating],
    incidence_deg: float,
    azimuth_deg: float,
) -> Frame:
    """I/F seen by camera ``cam`` at pose (R, t) under the sun, cast shadows black, sky black.

    The per-pixel work between and after the two ray casts runs in :mod:`.shading` (the
    same bits as the NumPy expressions it replaced)."""
    origin = fixedla.tmatvec(-np.asarray(R, np.float64), t)  # fixedla: no BLAS, the same bits on every CPU
    d, rays = shading.ray_directions(cam.width, cam.height, cam.cx, cam.cy, cam.fx, cam.fy, R, origin)
    dist = scene.cast_rays(rays)
    s = sun_vector(incidence_deg, azimuth_deg)
    slot, sun_rays, radiance, shadow, rng_m = shading.shade_hits(
        origin, d, dist, cam.width, scene.shading_grids, SHADOW_EPS_M, s
    )
    shading.cast_shadows(slot, scene.occluded_rays(sun_rays), radiance, shadow)
    shape = (cam.height, cam.width)
    return Frame(
        radiance_if=radiance.reshape(shape),
        shadow=shadow.reshape(shape),
        missed=(slot < 0).reshape(shape),
        range_m=rng_m.reshape(shape),
    )


def render_frame(
    scene: TerrainScene,
    cam: PinholeCamera,
    R: NDArray[np.floating],
    t: NDArray[np.floating],
    incidence_deg: float,
    azimuth_deg: float,
    sensor: Sensor,
    rng: np.random.Generator,
    where: str = "frame",
) -> NDArray[np.float32]:
    """A sensor image (float32 DN / (2^bits - 1)) of the terrain; every pixel must see terrain."""
    fr = render_radiance(scene, cam, R, t, incidence_deg, azimuth_deg)
    if fr.missed.any():
        raise HdabenchError(
            f"{where}: {int(fr.missed.sum())} pixels see past the rendered terrain; "
            "extend the DEM around the view"
        )
    return expose(fr.radiance_if, sensor, rng)
