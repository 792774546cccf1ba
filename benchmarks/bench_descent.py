"""Benchmark of the sequence track's rendering (issue 11), figures beside their goals.

    .venv/bin/python benchmarks/bench_descent.py [--frames 20] [--frame-px 1024]

Generates one scene of ``synth-moon-descent-v1`` (rocky mare, sun 10 deg) and prints: the
time of one 1024x1024 perspective frame with cast shadows (primary and shadow rays, shading,
sensor; goal <= 0.5 s), the one-off ray-casting structure build, the whole scene's
generation, and the suite build time that implies for 16 scenes on this machine's CPUs
(goal <= 10 minutes on 2 cores). Then it runs posada's 3D branch on the scene's frames
(goal <= 10 s for 20 frames, <= 15 s for 50: ``--frames 50``), with its stage times and
the recon-v1 scores of its DEM against the scene's truth.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import hdabench.render.perspective as perspective
from hdabench.datasets.catalog import get_suite
from hdabench.synth.descent import generate_descent_scene

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # render_reference


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--frame-px", type=int, default=1024)
    args = ap.parse_args()
    d = get_suite("synth-moon-descent-v1")
    spec = next(
        s for s, _ in d.specs() if s.scene.terrain.name == "rocky-mare" and s.scene.sun_elevation_deg == 10
    )
    from dataclasses import replace

    spec = replace(spec, n_frames=args.frames, frame_px=args.frame_px)
    frame_s: list[float] = []
    orig = perspective.render_frame

    last: list[tuple] = []  # type: ignore[type-arg]

    def timed(*a, **k):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = orig(*a, **k)
        frame_s.append(time.perf_counter() - t0)
        last[:] = [a]
        return out

    import hdabench.synth.descent as descent

    descent.render_frame = timed  # type: ignore[assignment]
    t0 = time.perf_counter()
    scene = generate_descent_scene(spec)
    total = time.perf_counter() - t0
    cpus = len(os.sched_getaffinity(0))
    steady = sorted(frame_s[1:])[len(frame_s[1:]) // 2]
    print(f"descent scene {spec.scene_id}: {args.frames} frames of {args.frame_px}^2, {cpus} CPUs")
    print(f"{'figure':<44} {'measured':>10} {'goal':>8}")
    print(f"{'perspective frame with shadows (median), s':<44} {steady:10.2f} {0.5:8.2f}")
    print(f"{'first frame (includes the BVH build), s':<44} {frame_s[0]:10.2f} {'-':>8}")
    print(f"{'whole scene generation, s':<44} {total:10.1f} {'-':>8}")
    print(f"{'16-scene suite build (estimate, 1 process), min':<44} {16 * total / 60:10.1f} {10.0:8.1f}")
    frame_against_casts(*last[0][:7])
    three_d(scene, args.frames)


def frame_against_casts(scene3d, cam, R, t, inc, az, sensor, repeats: int = 5) -> None:  # type: ignore[no-untyped-def]
    """The last frame rendered again, interleaved: 0.1's NumPy shading
    (``render_reference.py``), today's, and its two ray casts alone (issue 27: the frame
    <= 1.2 x its own ray casts); the sensor on top."""
    import numpy as np
    import render_reference

    from hdabench.render import shading
    from hdabench.render.photometry import sun_vector
    from hdabench.render.sensor import expose

    origin = -np.asarray(R, np.float64).T @ np.asarray(t, np.float64)
    d, rays = shading.ray_directions(cam.width, cam.height, cam.cx, cam.cy, cam.fx, cam.fy, R, origin)
    fr = perspective.render_radiance(scene3d, cam, R, t, inc, az)
    dist = scene3d.cast_rays(rays)
    sun_rays = shading.shade_hits(
        origin, d, dist, cam.width, scene3d.shading_grids, perspective.SHADOW_EPS_M, sun_vector(inc, az)
    )[1]
    calls = {
        "0.1 NumPy shading": lambda: render_reference.render_radiance(scene3d, cam, R, t, inc, az),
        "numba shading": lambda: perspective.render_radiance(scene3d, cam, R, t, inc, az),
        "its two ray casts": lambda: (scene3d.cast_rays(rays), scene3d.occluded_rays(sun_rays)),
        "sensor (expose)": lambda: expose(fr.radiance_if, sensor, np.random.default_rng(0)),
    }
    times: dict[str, list[float]] = {k: [] for k in calls}
    for _ in range(repeats):
        for k, f in calls.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    casts = med["its two ray casts"]
    print(
        f"one {cam.width}x{cam.height} frame, median of {repeats} interleaved runs (s, and x its ray casts)"
    )
    for k, v in med.items():
        print(f"  {k:<42} {v:10.3f} {v / casts:8.2f}x")
    whole = med["numba shading"] + med["sensor (expose)"]
    before = med["0.1 NumPy shading"] + med["sensor (expose)"]
    print(f"  {'frame with sensor, today / 0.1':<42} {whole:10.3f} {before:8.3f}  goal <= {1.2 * casts:.3f}")


def three_d(scene, n_frames: int) -> None:  # type: ignore[no-untyped-def]
    """posada's 3D branch on the scene (through the method API), version 3 (0.1.1's
    defaults) and the default version (5: version 4's speed, and its DEM's outlier filter)
    interleaved, the faster of two runs each: times, stage times and DEM scores."""
    import open3d  # noqa: F401  (imported once here, so neither version's time holds it)

    from hdabench.baselines.posada import Posada
    from hdabench.metrics import recon_v1

    goal_ratio = 8.0 / 14.8  # issue 27: <= 8 s at 50 frames, from 14.8 s
    runs = {}
    now = Posada(branches="3d")
    methods = (("version 3", Posada(version=3, branches="3d")), (f"version {now.version}", now))
    for _ in range(2):  # interleaved, the faster of two runs each: this machine drifts by 30 %
        for name, method in methods:
            t0 = time.perf_counter()
            res = method.run(scene.input)
            dt = time.perf_counter() - t0
            if name not in runs or dt < runs[name][0]:
                runs[name] = (dt, res)
    (_, (t3, _)), (name_now, (t4, _)) = runs.items()
    print(f"posada 3D branch, {n_frames} frames (s; the faster of two interleaved runs each)")
    print(
        f"  version 3 {t3:8.2f}   {name_now} {t4:8.2f}   ratio {t4 / t3:.2f} "
        f"(goal <= {goal_ratio:.2f}: 8 s of 14.8 s)"
    )
    for name, (_, res) in runs.items():
        if res.terrain is None:
            print(f"  {name}: no reconstruction")
            continue
        stages = "  ".join(f"{k} {v:.2f}" for k, v in res.terrain.times_s.items())
        m = recon_v1.score_dem(res.terrain.dem, scene.truth)
        print(
            f"  {name}: dem_rmse_m {m['dem_rmse_m']:.4f} (goal 0.15), "
            f"coverage_lit {m['dem_coverage_lit']:.3f}"
        )
        print(f"    {stages}")


if __name__ == "__main__":
    main()
