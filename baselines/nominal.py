"""``nominal``: no hazard detection at all; the vehicle lands where it was aimed.

Its one site is the landing area's centre pixel (the nominal aim point of the descent suites'
glide, :func:`hdabench.harness.landing.plan.aim_pixel`), and its safety map says nothing (0.5
everywhere). On the ``landing`` track it never retargets and costs nothing, so its
``p_safe_landing`` is P(safe landing) at the aim point: the floor every HDA method must beat.
On the other tracks it scores the same aim point as a site.
"""

from __future__ import annotations

import numpy as np

from hdabench.methods.contract import Detection, Site
from hdabench.model.scene import SceneInput


class Nominal:
    """Land at the aim point (module docstring)."""

    version = "1"
    decision_cost_s = 0.0

    def __call__(self, scene: SceneInput) -> Detection:
        rows, cols = scene.shape
        r, c = scene.landing.aim if scene.landing is not None else (rows // 2, cols // 2)
        return Detection(
            safety=np.full((rows, cols), 0.5, np.float32), sites=(Site(float(r), float(c), 0.5),)
        )
