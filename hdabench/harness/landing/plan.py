"""What the ``landing`` track knows of one scene before it flies it: the frame times, the
timeline (terminal phase, commit, touchdown), the aim point, the decision points, the divert
model of the lander, and how a decision's cost is counted.

Frame times: a frame's own ``time_s`` where the scene records it; else, for a scene made by
hdabench's descent generator, the times its provenance records (the glide's frames are evenly
spaced over ``approach.duration_s``, :func:`hdabench.render.trajectory.glide_poses`); a scene
with neither is refused in one line. Heights come from the true camera poses (the vehicle's
real flight), or the navigation poses where a scene has no true ones.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hdabench.metrics.landing_v1 import LandingConfig, check_config
from hdabench.model.flight import DivertModel, Pixel, Timeline
from hdabench.model.landers import LanderProfile, get_lander
from hdabench.model.scene import Scene
from hdabench.util.errors import InputError


def frame_times(scene: Scene) -> tuple[float, ...]:
    """The scene's frame times (s from the first frame): the module docstring's rule."""
    frames = scene.frames
    if not frames:
        raise InputError(f"scene {scene.id}: no descent frames; the landing track needs a sequence suite")
    own = [f.time_s for f in frames]
    if all(t is not None for t in own):
        return tuple(float(t) for t in own if t is not None)
    times = _generator_times(scene.provenance.generator, scene.provenance.params or {}, len(frames))
    if times is None:
        raise InputError(_NO_TIMES.format(scene.id))
    return times


_NO_TIMES = (
    "scene {}: its descent frames carry no times, and the landing track plays the descent in time "
    "order (ingest the sequence with a times.txt beside the poses: NAME SECONDS per line)"
)


def _generator_times(generator: Any, params: dict[str, Any], n: int) -> tuple[float, ...] | None:
    """The frame times hdabench's descent generator records (evenly spaced over the glide), or None."""
    approach = params.get("approach") if generator == "hdabench.synth" else None
    if not (isinstance(approach, dict) and "duration_s" in approach and params.get("frames") == n and n > 1):
        return None
    d = float(approach["duration_s"])
    return tuple(k / (n - 1) * d for k in range(n))


def check_times(suite: Any, ids: list[str]) -> None:
    """Refuse, before anything runs, a suite whose scenes' frames have no times (from each
    ``scene.json``: ``frames.times_s``, or the generator's recorded glide)."""
    for sid in ids:
        meta = json.loads((Path(suite.scene_dir(sid)) / "scene.json").read_text(encoding="utf-8"))
        fm = meta.get("frames") or {}
        prov = meta.get("provenance") or {}
        made = _generator_times(prov.get("generator"), prov.get("params") or {}, int(fm.get("count") or 0))
        own = fm.get("times_s")
        if own is not None and not all(isinstance(t, int | float) and not isinstance(t, bool) for t in own):
            raise InputError(
                f"{suite.scene_dir(sid)}/scene.json: frames.times_s must hold numbers of seconds"
            )
        if not own and made is None:
            raise InputError(_NO_TIMES.format(sid))


def divert_model(lander: LanderProfile) -> DivertModel:
    """The lander's divert model, or a clear error for a profile without its two fields."""
    if lander.divert_accel_m_s2 is None or lander.divert_dv_m_s is None:
        raise InputError(
            f"lander {lander.name!r} has no divert_accel_m_s2 and divert_dv_m_s; the landing track needs "
            "both (add them to its profile, with their sources)"
        )
    return DivertModel(lander.divert_accel_m_s2, lander.divert_dv_m_s)


def aim_pixel(shape: tuple[int, int]) -> Pixel:
    """The nominal touchdown: the landing area's centre pixel (the glide aims at the area's centre)."""
    return (shape[0] // 2, shape[1] // 2)


@dataclass(frozen=True)
class FlightSetup:
    """One scene's flight, fixed before it is flown (module docstring)."""

    timeline: Timeline
    aim: Pixel
    aim_xyz_m: tuple[float, float, float]
    decisions: tuple[int, ...]  # frame index of each decision point
    divert: DivertModel
    gsd_m: float = 0.1

    def to_dict(self) -> dict[str, Any]:
        """Plain data, for the run's flight record."""
        t = self.timeline
        return {
            "aim": list(self.aim), "aim_xyz_m": list(self.aim_xyz_m), "decision_frames": list(self.decisions),
            "frame_times_s": list(t.frame_times_s), "frame_heights_m": list(t.frame_heights_m),
            "commit_s": t.commit_s, "touchdown_s": t.touchdown_s,
            "divert_accel_m_s2": self.divert.accel_m_s2, "divert_dv_m_s": self.divert.budget_m_s,
            "gsd_m": self.gsd_m,
        }  # fmt: skip


def decision_frames(n_frames: int, every: int) -> tuple[int, ...]:
    """Frame indices of the decision points: after every ``every``-th frame, and at the last."""
    if every < 1:
        raise InputError(f"decision_every must be >= 1, got {every}")
    picks = list(range(every - 1, n_frames, every))
    if not picks or picks[-1] != n_frames - 1:
        picks.append(n_frames - 1)
    return tuple(picks)


def flight_setup(scene: Scene, every: int, commit_altitude_m: float) -> FlightSetup:
    """The :class:`FlightSetup` of ``scene`` (truth used only for the vehicle's real heights and
    the aim point's height, a laser altimeter's reading)."""
    times = frame_times(scene)
    aim = aim_pixel(scene.shape)
    a, b, c, d, e, f = scene.transform
    x = a * (aim[1] + 0.5) + b * (aim[0] + 0.5) + c
    y = d * (aim[1] + 0.5) + e * (aim[0] + 0.5) + f
    z = float(scene.truth.dem_m[aim])
    if not math.isfinite(z):
        raise InputError(f"scene {scene.id}: the DEM has no height at the aim point {aim}")
    poses = scene.true_poses or scene.frames
    heights = tuple(float(-(p.R.T @ p.t)[2]) - z for p in poses)
    timeline = Timeline.of(times, heights, commit_altitude_m)
    divert = divert_model(get_lander(scene.lander))
    return FlightSetup(timeline, aim, (x, y, z), decision_frames(len(times), every), divert, scene.gsd_m)


def nan_image(shape: tuple[int, int]) -> np.ndarray:
    """The ``image`` of a landing-track input: no nadir ortho, every pixel NaN."""
    return np.full(shape, np.nan, np.float32)


def check_flight(
    track: Any, lm: Any, suite: Any, landing: LandingConfig | None, ids: list[str]
) -> LandingConfig | None:
    """The landing settings of a run, checked before anything is written (None off the landing
    track; settings given for another track are refused): valid values, a lander with a divert
    model, and a declared cost when the cost is ``declared``."""
    if not track.flight:
        if landing is not None:
            raise InputError(
                f"landing settings (--flight-factor, --cost) apply to --track landing, not {track.name}"
            )
        return None
    cfg = landing or LandingConfig()
    check_config(cfg)
    check_times(suite, ids)
    divert_model(get_lander(str(suite.meta.get("lander") or "nova-c")))
    cost = getattr(lm.method, "decision_cost_s", None)
    if cfg.cost == "declared" and cost is None:
        raise InputError(
            f"method {lm.name} declares no decision_cost_s (seconds per decision on the reference CPU), "
            "which the landing track's default cost needs; declare one, or fly with --cost wall"
        )
    bad = isinstance(cost, bool) or not (callable(cost) or isinstance(cost, int | float))
    if cost is not None and (bad or (not callable(cost) and not (math.isfinite(cost) and cost >= 0))):
        raise InputError(
            f"method {lm.name}: decision_cost_s must be seconds >= 0 (or a function), got {cost!r}"
        )
    return cfg
