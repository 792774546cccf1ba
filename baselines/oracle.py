"""``oracle``: the truth itself, the upper bound that proves the metrics.

It is the one method that sees the truth (``needs_truth = True``): its safety map is
the truth safe mask and its sites are the aim points with the highest P(safe landing)
under the lander's dispersion, at least 3 sigma apart.

On the ``landing`` track, at each decision point it takes the feasible target
(:meth:`~hdabench.model.flight.LandingContext.feasible`) of highest P(safe landing) by the very
fixed-seed estimator that scores the touchdown (:func:`~hdabench.truth.touchdown.p_safe_at_pixels`),
keeping its current target on a tie; so with no latency no method lands better on any scene
(docs/methods.md). ``delay_s`` declares a fixed cost per decision (seconds on the reference CPU):
the slow oracle of the track's tests.
"""

from __future__ import annotations

import math

import numpy as np

from hdabench.methods.contract import Detection, Site
from hdabench.methods.sites import best_score_sites
from hdabench.model.landers import get_lander
from hdabench.model.scene import Scene
from hdabench.truth.dispersion import p_safe_map
from hdabench.truth.touchdown import p_safe_at_pixels
from hdabench.util.errors import InputError


class Oracle:
    """Truth as the answer (upper bound)."""

    version = "1"
    needs_truth = True

    def __init__(self, delay_s: float = 0.0) -> None:
        d = float(delay_s)
        if not (math.isfinite(d) and d >= 0):
            raise InputError(f"oracle delay_s must be seconds >= 0, got {delay_s!r}")
        self.decision_cost_s = d
        self.params = {"delay_s": d} if d else {}  # the default records what version 1 always did

    def __call__(self, scene: Scene) -> Detection:
        lander = get_lander(scene.lander)
        safe = scene.truth.safe
        if scene.input.landing is not None:
            return self._decide(scene)
        p = p_safe_map(safe, scene.gsd_m, lander.dispersion_sigma_m)
        p = np.where(safe, p, -np.inf)  # aim only at safe centres
        sep = 3 * lander.dispersion_sigma_m / scene.gsd_m
        return Detection(safety=safe.astype(np.float32), sites=best_score_sites(p, 5, sep))

    def _decide(self, scene: Scene) -> Detection:
        """The landing track's decision: the best feasible target when the answer takes effect."""
        ctx = scene.input.landing
        if ctx is None:
            raise InputError(f"scene {scene.id}: no decision point to answer")
        p = ctx.state
        if p is None:  # the scoring estimator's map (landing-v1's draws, from the context), once per flight
            sigma = get_lander(scene.lander).dispersion_sigma_m
            p = p_safe_at_pixels(scene.truth.safe, scene.gsd_m, sigma, ctx.mc_samples, ctx.mc_seed)
        ok = ctx.feasible_mask(scene.shape, self.decision_cost_s * ctx.flight_factor)
        cur = ctx.target
        best = float(np.max(np.where(ok, p, -1.0)))
        if p[cur] >= best:  # a tie keeps the current target: no retarget for nothing
            r, c = cur
        else:
            r, c = (int(v) for v in np.unravel_index(int(np.argmax(np.where(ok, p, -1.0))), p.shape))
        site = Site(float(r), float(c), float(p[r, c]))
        return Detection(safety=scene.truth.safe.astype(np.float32), sites=(site,), state=p)
