"""The registry of tracks: what a method is given, and what it is scored with.

========== ============================================= =====================
track      the method's input                            metric groups
========== ============================================= =====================
``2d``     the nadir image                               ``hda-v1``
``sequence`` descent frames with navigation poses          ``hda-v1``, ``recon-v1``
``lidar``  a noisy DEM seen by a lidar profile           ``hda-v1``
``landing`` the descent in time order: at each decision   ``hda-v1`` (the last
           point the frames so far, their navigation      map), ``landing-v1``
           poses and times, the method's own state        (the flight)
========== ============================================= =====================

Each track is scored against a truth view (:mod:`hdabench.truth.views`): the camera tracks
(``2d``, ``sequence``) against the suite's truth, in which shadow is a hazard where the
lander profile says so; ``lidar`` against the ``geometric`` view (a lidar needs no light).

On the ``lidar`` track the lidar DEM is simulated from the truth DEM in the main process
(:mod:`hdabench.lidar.simulate`), seeded by the scene and profile; the method never gets the
truth DEM. On the ``landing`` track the method's input is a
:class:`~hdabench.harness.landing.fly.FlightJob`: the worker flies the descent and calls the
method at each decision point (:mod:`hdabench.harness.landing`). A new track is one
:class:`Track` here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdabench.harness.landing.fly import FlightJob, UnflownJob
from hdabench.harness.landing.plan import flight_setup, frame_times
from hdabench.lidar.profile import LidarProfile, get_lidar
from hdabench.lidar.simulate import scene_seed, simulate_dem
from hdabench.metrics.landing_v1 import LandingConfig
from hdabench.model.landers import get_lander
from hdabench.model.scene import DescentFrame, Scene, SceneInput
from hdabench.truth.views import view_truth
from hdabench.util.constants import DEFAULT_LIDAR
from hdabench.util.errors import InputError


@dataclass(frozen=True)
class Track:
    """A track (module docstring): its name, the metric groups it scores, whether a method
    gets the descent frames, whether it gets a lidar DEM, and the truth view it is scored on."""

    name: str
    groups: tuple[str, ...]
    frames: bool = False
    lidar: bool = False
    truth_view: str = "camera"
    flight: bool = False  # the method is called along a flown descent (the landing track)

    def scored_scene(self, scene: Scene) -> Scene:
        """``scene`` with its truth in this track's view (what the metrics and the oracle see)."""
        if self.truth_view == "camera":
            return scene
        truth = view_truth(scene.truth, get_lander(scene.lander), self.truth_view)
        return dataclasses.replace(scene, truth=truth)

    def check_suite(self, suite_name: str, suite_meta: dict[str, Any]) -> None:
        """Refuse a suite this track cannot run on."""
        if self.frames and not suite_meta.get("frames"):
            raise InputError(
                f"suite {suite_name} has no descent frames; the {self.name} track needs a sequence suite "
                "(hdabench build synth-moon-descent-v1, or hdabench ingest DEM --frames DIR --poses DIR)"
            )

    def method_input(
        self, scene: Scene, needs_truth: bool, profile: LidarProfile | None,
        landing: LandingConfig | None = None,
    ) -> Scene | SceneInput | FlightJob | UnflownJob:  # fmt: skip
        """What the method is handed: the whole scene (the oracle), or the scene's input for
        this track, with the lidar DEM on a lidar track; on a flight track, the flight to fly."""
        if self.flight:
            cfg = landing or LandingConfig()
            try:
                times = frame_times(scene)
                setup = flight_setup(scene, cfg.decision_every, cfg.commit_altitude_m)
            except InputError as err:  # this scene cannot be flown: it fails, the run goes on
                return UnflownJob(str(err))
            frames = tuple(
                DescentFrame(f.image, f.K, f.R, f.t, f.bits, t)
                for f, t in zip(scene.frames, times, strict=True)
            )
            bare = dataclasses.replace(scene.input, frames=())  # the frames travel once, with their times
            whole = dataclasses.replace(scene, input=bare, true_poses=()) if needs_truth else bare
            return FlightJob(whole, frames, setup, cfg.flight_factor, cfg.cost, cfg.mc_samples, cfg.mc_seed)
        if needs_truth:
            return scene
        if self.lidar and profile is not None:
            rng = np.random.default_rng(scene_seed(scene.id, profile))
            dem = simulate_dem(scene.truth.dem_m, scene.gsd_m, profile, scene.sun.azimuth_deg, rng)
            return dataclasses.replace(scene.input, lidar_dem_m=dem)
        return scene.input

    def folder(
        self, run: str, lidar: str | None = DEFAULT_LIDAR, landing: LandingConfig | None = None
    ) -> str:
        """A run's folder under its method's: the run name, then ``-TRACK`` off the 2d track,
        then ``-PROFILE`` for a lidar profile other than the default (so runs of one method
        with two lidars never meet in one folder); on the landing track ``-xF`` for a
        flight-processor factor and ``-wall`` for a cost other than the defaults."""
        if self.name == "2d":
            return run
        if self.flight and landing is not None:
            default = LandingConfig()
            out = f"{run}-{self.name}"
            out += f"-x{landing.flight_factor:g}" if landing.flight_factor != default.flight_factor else ""
            out += f"-{landing.cost}" if landing.cost != default.cost else ""
            return out
        if self.lidar and lidar not in (None, DEFAULT_LIDAR):
            return f"{run}-{self.name}-{lidar}"
        return f"{run}-{self.name}"


TRACKS: dict[str, Track] = {
    t.name: t
    for t in (
        Track("2d", ("hda-v1",)),
        Track("sequence", ("hda-v1", "recon-v1"), frames=True),
        Track("lidar", ("hda-v1",), lidar=True, truth_view="geometric"),
        Track("landing", ("hda-v1", "landing-v1"), frames=True, flight=True),
    )
}


def get_track(name: str) -> Track:
    """A registered track, or a clear error naming the available ones."""
    if name not in TRACKS:
        raise InputError(f"track {name!r} is not available yet (available: {', '.join(TRACKS)})")
    return TRACKS[name]


def lidar_record(name: str) -> dict[str, Any]:
    """What ``run.json`` records of a lidar profile: its model's version and its values."""
    prof = get_lidar(name)
    return {"version": prof.version, **prof.to_dict()}


def run_folder_name(run: str, track: str, lidar: str | None = DEFAULT_LIDAR) -> str:
    """:meth:`Track.folder` of the track named ``track``."""
    return get_track(track).folder(run, lidar)
