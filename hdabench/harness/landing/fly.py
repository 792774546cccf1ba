"""Flying one descent: the decision loop of the ``landing`` track, run where the method runs.

At each decision point (:func:`.plan.decision_frames`) the method is called with the frames so
far, their navigation poses and times, no nadir ortho (``image`` is NaN), and the
:class:`~hdabench.model.flight.LandingContext` (the guidance state and the state it returned
last). The call's wall time is measured; its cost is the method's declared
``decision_cost_s`` (seconds on the reference CPU: a number, or a function of the call's input)
or, with ``cost="wall"``, that wall time. Its latency is cost x ``flight_factor``; the answer
takes effect at the decision time plus the latency, and is dropped (``late``) if that is after
its deadline (the next decision point, or the commit time). An answer on time retargets the
vehicle to its best-ranked site that the guidance model accepts then
(:func:`~hdabench.model.flight.feasible_targets`), charging its ΔV; if none is, the target
stays (``refused``). A late answer's state is lost with it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

from hdabench.exec.worker import MethodJob
from hdabench.harness.landing.plan import FlightSetup, nan_image
from hdabench.methods.contract import Detection, MethodOutputError, validate_detection
from hdabench.model.flight import DecisionRecord, FlightLog, LandingContext, Pixel, feasible_targets
from hdabench.model.scene import DescentFrame, Scene, SceneInput
from hdabench.util.errors import InputError


def declared_cost(method: Any, inp: SceneInput) -> float:
    """The method's declared ``decision_cost_s`` for this call (s on the reference CPU)."""
    cost = getattr(method, "decision_cost_s", None)
    if cost is None:
        raise InputError(
            f"{type(method).__name__} declares no decision_cost_s (seconds per decision on the reference "
            "CPU); declare one, or fly with --cost wall"
        )
    value = cost(inp) if callable(cost) else cost
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise InputError(f"{type(method).__name__}.decision_cost_s must be seconds >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True, eq=False)
class FlightJob(MethodJob):
    """One scene's flight, sent to a worker: the method's whole input (a :class:`Scene` for the
    oracle), its frames with their times, the flight setup and the track's settings."""

    scene: Scene | SceneInput
    frames: tuple[DescentFrame, ...]
    setup: FlightSetup
    flight_factor: float
    cost: str
    mc_samples: int = 4096
    mc_seed: int = 0

    def run_with(self, method: Any) -> FlightLog:
        """Fly the descent with ``method`` (module docstring)."""
        s, tl = self.setup, self.setup.timeline
        base = self.scene.input if isinstance(self.scene, Scene) else self.scene
        shape, gsd = base.shape, base.gsd_m
        blank = nan_image(shape)
        target, spent, state = s.aim, 0.0, None
        records: list[DecisionRecord] = []
        last_det: Detection | None = None
        for k, fi in enumerate(s.decisions):
            now = tl.frame_times_s[fi]
            nxt = tl.frame_times_s[s.decisions[k + 1]] if k + 1 < len(s.decisions) else tl.commit_s
            deadline = min(nxt, tl.commit_s)
            ctx = LandingContext(k, now, tl.time_to_go(now), deadline, tl.height_at(now), s.aim, s.aim_xyz_m,
                                 target, spent, s.divert, gsd, self.flight_factor, state, self.mc_samples,
                                 self.mc_seed)  # fmt: skip
            inp = dataclasses.replace(base, frames=self.frames[: fi + 1], image=blank, landing=ctx)
            call_in: Scene | SceneInput = (
                dataclasses.replace(self.scene, input=inp) if isinstance(self.scene, Scene) else inp
            )
            t0 = time.perf_counter()
            raw = method(call_in)
            wall = time.perf_counter() - t0
            try:
                det = validate_detection(raw, shape)
            except MethodOutputError as err:
                raise MethodOutputError(f"decision {k} (frame {fi}): {err}") from None
            cost = wall if self.cost == "wall" else declared_cost(method, inp)
            latency = cost * self.flight_factor
            ready = now + latency
            rec = _decide(k, fi, now, wall, cost, latency, ready, deadline, target, spent, det, s, gsd, tl)
            if rec.outcome != "late":  # the vehicle got this answer: its map, and the method's memory
                state, last_det = det.state, det
            elif last_det is None and k == len(s.decisions) - 1:
                last_det = det  # no answer was on time: the last map is the last one computed
            target, spent = rec.target_after, spent + rec.dv_m_s
            records.append(rec)
        shown = (
            dataclasses.replace(last_det, state=None) if last_det is not None else None
        )  # state stays here
        return FlightLog(tuple(records), s.aim, target, shown, s.to_dict())


@dataclass(frozen=True)
class UnflownJob(MethodJob):
    """A scene the track cannot fly (no height at the aim point, a last frame that does not
    descend): it fails with the reason, and the run goes on."""

    reason: str

    def run_with(self, method: Any) -> FlightLog:
        """Fail the scene with the reason; the method is not called."""
        raise InputError(self.reason)


def _decide(
    k: int, fi: int, now: float, wall: float, cost: float, latency: float, ready: float, deadline: float,
    target: Pixel, spent: float, det: Detection, s: FlightSetup, gsd: float, tl: Any,
) -> DecisionRecord:  # fmt: skip
    """What becomes of one answer (the module docstring's rule)."""
    sites = tuple((st.row, st.col, st.score) for st in det.sites)

    def record(outcome: str, after: Pixel, dv: float, height: float) -> DecisionRecord:
        return DecisionRecord(k, fi, now, wall, cost, latency, ready, deadline, outcome, target, after, dv,
                              height, sites)  # fmt: skip

    if ready > deadline:
        return record("late", target, 0.0, float("nan"))
    ttg = tl.time_to_go(now) - latency  # as LandingContext.feasible computes it, to the last bit
    height = tl.height_at(ready)
    for row, col, _ in sites:
        px = (round(row), round(col))
        if px == target:
            return record("kept", target, 0.0, height)
        if bool(feasible_targets(px[0], px[1], s.aim, target, spent, s.divert, ttg, gsd)):
            dv = s.divert.dv_m_s(math.hypot(px[0] - target[0], px[1] - target[1]) * gsd, ttg)
            return record("retarget", px, dv, height)
    return record("refused" if sites else "kept", target, 0.0, height)
