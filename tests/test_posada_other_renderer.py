"""posada's 3D branch on a descent it did not render (issue 27): frames made by another
renderer than hdabench's (ray marching a height field, Lambert shading, no cast shadows),
along another trajectory (a steep, drifting descent from 80 m to 40 m instead of the glide
from 400 m), under another sun, over a DEM in another map projection (equirectangular, with
map coordinates of 1e5 m), brought in with ``ingest --frames --poses`` as a user would."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import rasterio
from affine import Affine
from conftest import write_dem
from scipy.ndimage import gaussian_filter, map_coordinates

from hdabench.baselines.posada import Posada
from hdabench.datasets.demo import example_dem
from hdabench.io.colmap_text import write_model
from hdabench.io.scene_io import read_scene
from hdabench.loaders.ingest import ingest
from hdabench.metrics import recon_v1
from hdabench.render.camera import PinholeCamera, look_at

GSD = 0.1
X0, Y0 = 152_000.0, -86_000.0  # the DEM's upper-left corner in the map projection (m)
SUITE_RMSE_M = 0.127  # version 5's dem_rmse_m on its own suite (bench_descent, 50 frames; version 4: 0.166)


def _march(z, albedo, cam, R, t, sun):  # type: ignore[no-untyped-def]
    """I/F of a height field by ray marching: for each pixel ray, the fixed point of
    t = (z(x(t), y(t)) - o_z) / d_z (converges for near-nadir views of moderate slopes),
    z and albedo bilinear, Lambert shading with central-difference normals."""
    h, w = cam.height, cam.width
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    dc = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], -1)
    d = dc @ R
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = -R.T @ t

    def grid(x, y):  # type: ignore[no-untyped-def]
        return (Y0 - GSD / 2 - y) / GSD, (x - X0 - GSD / 2) / GSD  # row, col of pixel centres

    tt = (float(z.mean()) - o[2]) / d[..., 2]
    for _ in range(25):
        x, y = o[0] + tt * d[..., 0], o[1] + tt * d[..., 1]
        tt = (map_coordinates(z, grid(x, y), order=1, mode="nearest") - o[2]) / d[..., 2]
    x, y = o[0] + tt * d[..., 0], o[1] + tt * d[..., 1]
    gy, gx = np.gradient(z, GSD)
    n = np.stack([-map_coordinates(gx, grid(x, y), order=1), map_coordinates(gy, grid(x, y), order=1),
                  np.ones(x.shape)], -1)  # fmt: skip
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return map_coordinates(albedo, grid(x, y), order=1) * np.clip(n @ sun, 0.0, None)


def test_3d_branch_on_another_renderers_descent_is_within_twice_its_suite_rmse(tmp_path: Path) -> None:
    size = 640
    z = (example_dem(size, GSD, seed=11) + 1730.0).astype(np.float32)  # an elevation datum far from 0
    rng = np.random.default_rng(3)
    albedo = 0.12 * (1 + 0.5 * gaussian_filter(rng.normal(size=z.shape), 1.5) / 0.19)
    crs = rasterio.crs.CRS.from_proj4("+proj=eqc +lat_ts=0 +lat_0=0 +lon_0=0 +R=1737400 +units=m +no_defs")
    dem = write_dem(tmp_path / "dem.tif", z, GSD, crs=crs, transform=Affine(GSD, 0, X0, 0, -GSD, Y0))
    centre = np.array([X0 + size * GSD / 2, Y0 - size * GSD / 2, 1730.0])
    cam = PinholeCamera(448, 448, 224 / math.tan(math.radians(15.0)), 224 / math.tan(math.radians(15.0)),
                        224.0, 224.0)  # fmt: skip
    el, az = math.radians(50.0), math.radians(200.0)  # the sun: 50 deg up, from the south-south-west
    sun = np.array([math.cos(el) * math.sin(az), math.cos(el) * math.cos(az), math.sin(el)])
    frames, posedir = tmp_path / "frames", tmp_path / "poses"
    frames.mkdir()
    poses, names = [], []
    for k in range(12):  # 80 m -> 40 m, drifting 1.5 m east and 1 m south per frame, looking ahead
        eye = centre + np.array([-8.0 + 1.5 * k, 6.0 - 1.0 * k, 80.0 - 40.0 * k / 11])
        R, t = look_at(eye, centre + np.array([1.0, -1.0, 0.0]))
        img = _march(z.astype(np.float64), albedo, cam, R, t, sun)
        names.append(f"f{k:02d}.png")
        cv2.imwrite(str(frames / names[-1]), np.clip(img / 0.2 * 65535, 0, 65535).astype(np.uint16))
        poses.append((R, t))
    write_model(posedir, cam, poses, names)
    quiet = {"log": lambda m: None}
    rep = ingest([dem], tmp_path / "suite", tile=size, frames_dir=frames, poses_dir=posedir, **quiet)
    scene = read_scene(tmp_path / "suite" / "scenes" / rep.scenes[0])
    assert len(scene.input.frames) == 12
    res = Posada(branches="3d").run(scene.input)
    assert res.terrain is not None and len(res.terrain.cloud.points) > 500
    m = recon_v1.score_dem(res.terrain.dem, scene.truth)
    assert m["dem_coverage"] > 0.2, m  # the last frames see about 21 m of the 64 m DEM
    assert m["dem_rmse_m"] <= 2 * SUITE_RMSE_M, m
