"""The guidance model of the ``landing`` track: the terminal phase, the reach, the divert ΔV.

The descent suites record the glide from about 400 m to about 150 m (Posada 2020, sec. 4.4;
:mod:`hdabench.render.trajectory`); nothing below the last frame is rendered. The model
defines what follows and what a retarget costs. Every formula is elementary kinematics; the
numbers it uses come from the lander profile (``divert_accel_m_s2``, ``divert_dv_m_s``, with
their sources in ``landers.toml``) and from the descent itself.

* **Terminal phase.** From the last frame the vehicle brakes at a constant deceleration from
  its descent rate ``v`` (m/s, from the last two poses) to rest at touchdown, over the height
  ``h`` (m) it still has above the aim point: it lasts ``2 h / v`` s, and its height ``tau`` s
  after the last frame is ``h - v tau + v^2 tau^2 / (4 h)``.
* **Commit.** Below ``commit_altitude_m`` (a track setting) no retarget is taken: a decision
  must take effect before the vehicle passes it.
* **Reach.** A divert moves the touchdown point laterally, rest to rest, with at most
  ``a = divert_accel_m_s2`` of lateral acceleration. With ``T`` s to go the farthest it can move
  it is ``a T^2 / 4`` (accelerate for T/2, brake for T/2: the bang-bang optimum of a double
  integrator, e.g. Bryson & Ho 1975, sec. 3.9). A new target must lie within that radius of
  the current target (where the vehicle is flying) *and* of the nominal aim point. The second
  condition is conservative, and it makes the regions nested: every target a method can ever
  take lies in the disk of the first decision, so the oracle that takes the best target there
  is optimal (``docs/methods.md``, the landing track).
* **ΔV.** A divert of ``d`` m with ``T`` s to go is charged ``2 d / T`` m/s: the two impulses of
  the cheapest rest-to-rest translation (a finite-thrust divert needs more, up to twice that at
  the edge of reach). Linear in ``d``, so a chain of diverts never costs less than one divert
  straight to its end, which the oracle's optimality also needs. A retarget whose ΔV would
  take the total past ``divert_dv_m_s`` is refused.

Positions are integer pixels of the landing-area grid ((row, col); the truth's landing
centres), distances metres (pixel distance x ``gsd_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hdabench.util.errors import InputError

Pixel = tuple[int, int]


@dataclass(frozen=True)
class DivertModel:
    """The lander's divert capability (the module docstring): lateral acceleration margin
    (m/s^2) and the ΔV budget for diverts (m/s)."""

    accel_m_s2: float
    budget_m_s: float

    def __post_init__(self) -> None:
        for name, v in (("divert_accel_m_s2", self.accel_m_s2), ("divert_dv_m_s", self.budget_m_s)):
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a positive number, got {v!r}")

    def reach_m(self, time_to_go_s: float) -> float:
        """The farthest rest-to-rest divert (m) with ``time_to_go_s`` left: a T^2 / 4."""
        return self.accel_m_s2 * max(0.0, time_to_go_s) ** 2 / 4.0

    def dv_m_s(self, distance_m: float, time_to_go_s: float) -> float:
        """ΔV (m/s) charged for a divert of ``distance_m`` with ``time_to_go_s`` left: 2 d / T."""
        if distance_m <= 0:
            return 0.0
        if time_to_go_s <= 0:
            return math.inf
        return 2.0 * distance_m / time_to_go_s


@dataclass(frozen=True)
class Timeline:
    """The times (s from the first frame) and heights (m above the aim point) of one flight:
    the frames', the commit time and the touchdown."""

    frame_times_s: tuple[float, ...]
    frame_heights_m: tuple[float, ...]
    commit_s: float
    touchdown_s: float
    commit_altitude_m: float

    @classmethod
    def of(
        cls, times_s: tuple[float, ...], heights_m: tuple[float, ...], commit_altitude_m: float
    ) -> Timeline:
        """The timeline of a glide recorded at ``times_s`` with the camera ``heights_m`` above the
        aim point, braked to touchdown below its last frame (module docstring)."""
        if len(times_s) < 2 or len(times_s) != len(heights_m):
            raise InputError("a flight needs at least 2 frames, each with a time and a height")
        if any(b <= a for a, b in zip(times_s, times_s[1:], strict=False)):  # noqa: RUF007
            raise InputError(f"frame times must increase, got {times_s}")
        h, v = heights_m[-1], (heights_m[-2] - heights_m[-1]) / (times_s[-1] - times_s[-2])
        if h <= 0 or v <= 0:
            raise InputError(
                f"the descent must still be above the aim point and descending at its last frame "
                f"(height {h:.1f} m, descent rate {v:.2f} m/s)"
            )
        term = 2.0 * h / v
        if commit_altitude_m >= heights_m[0]:
            commit = times_s[0]
        elif commit_altitude_m >= h:  # passed during the glide: where the frames' heights cross it
            k = next(i for i, hi in enumerate(heights_m) if hi <= commit_altitude_m)
            h0, h1 = heights_m[k - 1], heights_m[k]
            commit = times_s[k - 1] + (h0 - commit_altitude_m) / (h0 - h1) * (times_s[k] - times_s[k - 1])
        else:  # h - v tau + (v^2 / 4h) tau^2 = commit altitude, the earlier root
            b = v * v / (2.0 * h)
            tau = (v - math.sqrt(max(0.0, v * v - 2.0 * b * (h - commit_altitude_m)))) / b
            commit = times_s[-1] + tau
        return cls(tuple(times_s), tuple(heights_m), commit, times_s[-1] + term, commit_altitude_m)

    def height_at(self, t_s: float) -> float:
        """Height above the aim point (m) at ``t_s``: linear between frames, then the brake."""
        ts, hs = self.frame_times_s, self.frame_heights_m
        if t_s <= ts[-1]:
            return float(np.interp(t_s, ts, hs))
        h, term = hs[-1], self.touchdown_s - ts[-1]
        tau = min(t_s - ts[-1], term)
        v = 2.0 * h / term
        return max(0.0, h - v * tau + v * v * tau * tau / (4.0 * h))

    def time_to_go(self, t_s: float) -> float:
        """Seconds from ``t_s`` to touchdown."""
        return self.touchdown_s - t_s


@dataclass(frozen=True)
class LandingContext:
    """What a method is told at one decision point of the ``landing`` track (beside the frames so
    far and their navigation poses in ``SceneInput.frames``).

    ``index``: the decision's number (0 first); ``time_s``: now (s from the first frame);
    ``time_to_go_s``: to touchdown; ``deadline_s``: when the answer must take effect (the next
    decision point, or the commit time), else it is dropped; ``height_m``: the vehicle's height
    above the aim point (a laser altimeter's); ``aim``: the nominal touchdown pixel;
    ``aim_xyz_m``: it in the map frame of the poses (x east, y north, z up); ``target``: the
    current target pixel; ``dv_spent_m_s``: ΔV already spent on diverts; ``divert``: the
    lander's divert model; ``gsd_m``: the grid's pixel size; ``flight_factor``: a call's latency
    is its cost times this; ``state``: what the method returned as ``Detection.state`` at its
    last decision that was on time (None at the first; a method keeps per-flight memory here,
    not on ``self``, so that a dropped answer's memory is dropped with it)."""

    index: int
    time_s: float
    time_to_go_s: float
    deadline_s: float
    height_m: float
    aim: Pixel
    aim_xyz_m: tuple[float, float, float]
    target: Pixel
    dv_spent_m_s: float
    divert: DivertModel
    gsd_m: float
    flight_factor: float = 1.0
    state: Any = None
    mc_samples: int = 4096  # the touchdown estimator's draws and seed (landing-v1's), for a method
    mc_seed: int = 0  # that wants the scoring estimator itself (the oracle)

    def feasible(self, rows: Any, cols: Any, latency_s: float = 0.0) -> NDArray[np.bool_]:
        """Which pixels (integer ``rows``, ``cols``, broadcast) the harness would accept as the new
        target if the answer takes effect ``latency_s`` s from now (before the deadline)."""
        ttg = self.time_to_go_s - latency_s  # the harness computes it the same way (fly.py)
        return feasible_targets(
            rows, cols, self.aim, self.target, self.dv_spent_m_s, self.divert, ttg, self.gsd_m
        )

    def feasible_mask(self, shape: tuple[int, int], latency_s: float = 0.0) -> NDArray[np.bool_]:
        """:meth:`feasible` for every pixel of a grid of ``shape``."""
        rr, cc = np.mgrid[0 : shape[0], 0 : shape[1]]
        return self.feasible(rr, cc, latency_s)


def feasible_targets(
    rows: Any, cols: Any, aim: Pixel, target: Pixel, spent_m_s: float, divert: DivertModel,
    time_to_go_s: float, gsd_m: float,
) -> NDArray[np.bool_]:  # fmt: skip
    """The reach and budget rules of the module docstring, per pixel: within ``a T^2/4`` of both
    the aim point and the current target, and ``2 d / T`` within the ΔV left. The current
    target itself is always feasible (keeping it is no retarget)."""
    r = np.asarray(rows, dtype=np.float64)
    c = np.asarray(cols, dtype=np.float64)
    reach = divert.reach_m(time_to_go_s)
    d_aim = np.hypot(r - aim[0], c - aim[1]) * gsd_m
    d_cur = np.hypot(r - target[0], c - target[1]) * gsd_m
    left = divert.budget_m_s - spent_m_s
    ok = (d_aim <= reach) & (d_cur <= reach)
    ok &= (2.0 * d_cur <= left * time_to_go_s) if time_to_go_s > 0 else (d_cur == 0)
    return np.asarray(ok | (d_cur == 0))


OUTCOMES = ("retarget", "kept", "refused", "late")  # what became of a decision (docs/methods.md)


@dataclass(frozen=True)
class DecisionRecord:
    """One decision point of a flight: when it was, what the call cost and took, when its answer
    was ready, and what became of it (:data:`OUTCOMES`): ``retarget`` (a new target taken),
    ``kept`` (on time, its best feasible site is the current target, or it gave none),
    ``refused`` (on time, none of its sites feasible), ``late`` (ready after its deadline:
    dropped). ``height_m`` is the vehicle's height when the answer took effect (NaN if late)."""

    index: int
    frame: int
    time_s: float
    wall_s: float
    cost_s: float
    latency_s: float
    ready_s: float
    deadline_s: float
    outcome: str
    target_before: Pixel
    target_after: Pixel
    dv_m_s: float
    height_m: float
    sites: tuple[tuple[float, float, float], ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the run's ``flights/<scene>.json``)."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


@dataclass(frozen=True, eq=False)
class FlightLog:
    """What a flown descent left: every decision, the final target, the aim point, and the
    detection of the last decision that answered (scored with ``hda-v1`` as the map the vehicle
    had at the end)."""

    decisions: tuple[DecisionRecord, ...]
    aim: Pixel
    final_target: Pixel
    last_detection: Any
    setup: dict[str, Any]
