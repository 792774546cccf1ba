"""``oracle``: the truth itself, the upper bound that proves the metrics.

It is the one method that sees the truth (``needs_truth = True``): its safety map is
the truth safe mask and its sites are the aim points with the highest P(safe landing)
under the lander's dispersion, at least 3 sigma apart.
"""

from __future__ import annotations

import numpy as np

from hdabench.methods.contract import Detection
from hdabench.methods.sites import best_score_sites
from hdabench.model.landers import get_lander
from hdabench.model.scene import Scene
from hdabench.truth.dispersion import p_safe_map


class Oracle:
    """Truth as the answer (upper bound)."""

    version = "1"
    needs_truth = True

    def __call__(self, scene: Scene) -> Detection:
        lander = get_lander(scene.lander)
        safe = scene.truth.safe
        p = p_safe_map(safe, scene.gsd_m, lander.dispersion_sigma_m)
        p = np.where(safe, p, -np.inf)  # aim only at safe centres
        sep = 3 * lander.dispersion_sigma_m / scene.gsd_m
        return Detection(safety=safe.astype(np.float32), sites=best_score_sites(p, 5, sep))
