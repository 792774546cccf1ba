"""An example hdabench method: call terrain safe where the image is smooth and lit.

Run it with:  hdabench eval examples/my_method.py
"""

import numpy as np
from scipy.ndimage import uniform_filter

from hdabench.methods import Detection, SceneInput, region_centre_sites


def method(scene: SceneInput) -> Detection:
    img = scene.image.astype(np.float64)
    size = int(2.0 / scene.gsd_m)  # ~2 m window
    mean = uniform_filter(img, size)
    std = np.sqrt(np.maximum(uniform_filter(img * img, size) - mean * mean, 0.0))
    lit = mean > 0.5 * np.median(img)
    safety = np.clip(1.0 - std / (std.mean() * 2.0), 0.0, 1.0) * lit
    return Detection(safety=safety.astype(np.float32), sites=region_centre_sites(safety >= 0.5, 5))
