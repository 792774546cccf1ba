"""posada on the ``landing`` track: the 2D branch on the latest descent frame, mapped onto the
landing-area grid with the frame's navigation pose.

A descending camera has only its frames, no nadir ortho. Each grid centre (map x, y from the
scene's transform) is placed on the plane of the aim point's height (``LandingContext.aim_xyz_m``,
a laser altimeter's reading) and projected into the latest frame through its navigation pose
(x_cam = R X + t, pinhole K, COLMAP pixel centres); the frame is sampled there (bilinear). The
flat-ground mapping shifts a point of height dz by about dz tan(off-nadir angle): under 1 m
for the suites' few metres of relief at 5-20 deg. Centres the frame does not see are hazards.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.baselines.posada.terrain3d import grid_to_map
from hdabench.model.scene import DescentFrame


def frame_on_grid(
    frame: DescentFrame, transform: tuple[float, ...], shape: tuple[int, int], z_m: float
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """The frame sampled at the grid's centres on the plane z = ``z_m`` (NaN where unseen), and
    where it sees them."""
    rr, cc = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float64)
    x, y = grid_to_map(rr, cc, transform)
    R, t, K = frame.R, frame.t, frame.K
    pc = [R[i, 0] * x + R[i, 1] * y + R[i, 2] * z_m + t[i] for i in range(3)]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (K[0, 0] * pc[0] / pc[2] + K[0, 2] - 0.5).astype(np.float32)
        v = (K[1, 1] * pc[1] / pc[2] + K[1, 2] - 0.5).astype(np.float32)
    h, w = frame.image.shape
    seen = (pc[2] > 0) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    src = np.asarray(frame.image, np.float32)
    img = cv2.remap(src, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=float("nan"))  # fmt: skip
    return np.where(seen, img, np.nan).astype(np.float32), np.asarray(seen)
