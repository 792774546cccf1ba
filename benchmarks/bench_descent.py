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
import time

import hdabench.render.perspective as perspective
from hdabench.datasets.catalog import get_suite
from hdabench.synth.descent import generate_descent_scene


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

    def timed(*a, **k):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = orig(*a, **k)
        frame_s.append(time.perf_counter() - t0)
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
    three_d(scene, args.frames)


def three_d(scene, n_frames: int) -> None:  # type: ignore[no-untyped-def]
    """posada's 3D branch on the scene (through the method API), its times and DEM scores."""
    from hdabench.baselines.posada import Posada
    from hdabench.metrics import recon_v1

    method = Posada(branches="3d")
    t0 = time.perf_counter()
    res = method.run(scene.input)
    t = time.perf_counter() - t0
    goal = 10.0 if n_frames <= 20 else 15.0
    print(f"{f'posada 3D branch, {n_frames} frames, s':<44} {t:10.2f} {goal:8.1f}")
    if res.terrain is not None:
        for k, v in res.terrain.times_s.items():
            print(f"  {k:<42} {v:10.2f}")
        m = recon_v1.score_dem(res.terrain.dem, scene.truth)
        print(f"{'dem_rmse_m (this scene)':<44} {m['dem_rmse_m']:10.3f} {0.15:8.2f}")
        print(f"{'dem_coverage_lit (this scene)':<44} {m['dem_coverage_lit']:10.3f} {0.8:8.2f}")


if __name__ == "__main__":
    main()
