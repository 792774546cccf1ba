"""Metrics ``landing-v1``: a flown descent (the ``landing`` track) scored against the truth.

Per scene, from its :class:`~hdabench.model.flight.FlightLog`:

* ``p_safe_landing``: P(safe landing) aiming at the final target, by the same fixed-seed
  Monte Carlo under the lander's Gaussian dispersion as ``hda-v1``'s ``p_safe_top1``
  (:func:`hdabench.truth.dispersion.p_safe_at`, ``mc_samples`` draws, seed ``mc_seed``): the
  touchdown drawn under the dispersion around the final target. The primary metric.
* ``divert_dv_m_s``: ΔV spent on diverts (m/s; :mod:`hdabench.model.flight`).
* ``retargets``: decisions that moved the target.
* ``dropped_decisions``: decisions whose answer was ready after their deadline (the next
  decision point, or the commit time).
* ``on_nominal``: 1 if the flight ends on the nominal aim point (the suite mean: the share of
  runs that do).
* ``last_decision_altitude_m``: the height above the aim point (m) at which the last accepted
  decision (``retarget`` or ``kept``) took effect; NaN when none was accepted.

A failed scene scores ``p_safe_landing`` 0 and NaN for the rest (left out of their means).
The settings below are the track's too (decision points, commit altitude, the
flight-processor factor, the cost source): their signature goes into every result, so runs
flown under other settings never mix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hdabench.metrics.hda_v1 import MetricDef, scene_means
from hdabench.model.flight import FlightLog
from hdabench.model.landers import LanderProfile
from hdabench.model.scene import TruthLayers
from hdabench.truth.dispersion import p_safe_at
from hdabench.util.errors import InputError
from hdabench.util.hashing import settings_signature

VERSION = "landing-v1"
NAN = float("nan")

METRICS = (
    MetricDef("p_safe_landing", True, 0.0),
    MetricDef("divert_dv_m_s", False, NAN, "m/s"),
    MetricDef("retargets", False, NAN, ranked=False),
    MetricDef("dropped_decisions", False, NAN),
    MetricDef("on_nominal", True, NAN, ranked=False),
    MetricDef("last_decision_altitude_m", True, NAN, "m", ranked=False),
)
METRIC_NAMES = tuple(m.name for m in METRICS)
COSTS = ("declared", "wall")


@dataclass(frozen=True)
class LandingConfig:
    """Settings of ``landing-v1`` and of the flight it scores (docs/methods.md, the landing track).

    ``decision_every``: a decision point after every n-th frame (and at the last);
    ``commit_altitude_m``: no retarget below it (assumed: low enough for a decision started at
    the last frame, 150 m, to be acted on; high enough to leave the terminal descent time to
    null a divert); ``flight_factor``: a call's latency is its cost times this (a flight
    processor's slowness against the reference CPU); ``cost``: ``declared`` (the method's
    ``decision_cost_s``, reproducible) or ``wall`` (the call's measured wall time)."""

    version: str = VERSION
    decision_every: int = 5
    commit_altitude_m: float = 50.0
    flight_factor: float = 10.0
    cost: str = "declared"
    mc_samples: int = 4096
    mc_seed: int = 0

    def signature(self) -> str:
        """Short sha256 of the settings."""
        return settings_signature(self)


def worst_case() -> dict[str, float]:
    """Every metric at its worst value (a failed scene)."""
    return {m.name: m.worst for m in METRICS}


def score_flight(
    flight: FlightLog, truth: TruthLayers, lander: LanderProfile, gsd_m: float, cfg: LandingConfig
) -> dict[str, float]:
    """All ``landing-v1`` metrics of one flight against the scene's truth."""
    r, c = flight.final_target
    p = p_safe_at(
        truth.safe, float(r), float(c), gsd_m, lander.dispersion_sigma_m, cfg.mc_samples, cfg.mc_seed
    )
    accepted = [d for d in flight.decisions if d.outcome in ("retarget", "kept")]
    return {
        "p_safe_landing": p,
        "divert_dv_m_s": float(sum(d.dv_m_s for d in flight.decisions)),
        "retargets": float(sum(d.outcome == "retarget" for d in flight.decisions)),
        "dropped_decisions": float(sum(d.outcome == "late" for d in flight.decisions)),
        "on_nominal": float(tuple(flight.final_target) == tuple(flight.aim)),
        "last_decision_altitude_m": accepted[-1].height_m if accepted else NAN,
    }


def touchdowns(target: tuple[int, int], gsd_m: float, sigma_m: float, cfg: LandingConfig) -> np.ndarray:
    """The touchdown cloud ``p_safe_landing`` integrates: the fixed-seed draws about ``target``
    as (row, col) pixels (the estimator's own draws, :func:`p_safe_at`)."""
    rng = np.random.default_rng(cfg.mc_seed)
    off = rng.normal(0.0, sigma_m / gsd_m, size=(cfg.mc_samples, 2))
    return np.rint(np.asarray(target, np.float64) + off)


def aggregate(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Suite figures: the mean of each metric over scenes (NaN-skipping)."""
    return scene_means(rows, METRIC_NAMES)


def check_config(cfg: LandingConfig) -> None:
    """Refuse settings no flight can be flown with, naming the setting."""
    if cfg.cost not in COSTS:
        raise InputError(f"--cost must be one of {', '.join(COSTS)}, got {cfg.cost!r}")
    if not (math.isfinite(cfg.flight_factor) and cfg.flight_factor >= 0):
        raise InputError(f"--flight-factor must be a number >= 0, got {cfg.flight_factor!r}")
    if cfg.decision_every < 1:
        raise InputError(f"decision_every must be >= 1, got {cfg.decision_every}")
    if not (math.isfinite(cfg.commit_altitude_m) and cfg.commit_altitude_m >= 0):
        raise InputError(f"commit altitude must be >= 0 m, got {cfg.commit_altitude_m!r}")
