"""``learned`` version 2: features on the grid of centres, the numba tree walker (bit for bit
scikit-learn's probabilities), and version 1 kept selectable."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hdabench.baselines.learned import Learned
from hdabench.baselines.learned import grid_features as gf
from hdabench.baselines.learned.features import feature_names, pixel_features
from hdabench.baselines.learned.trees import TreeWalker, proba_safe
from hdabench.model.crs import local_metric_crs
from hdabench.model.scene import SceneInput, Sun
from hdabench.util.errors import InputError


def _image(shape=(130, 150), seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), 2.0) + 0.2
    img[20:40, 30:70] = 0.01  # a shadow
    return img.astype(np.float32)


def test_grid_derivatives_and_blocks_equal_the_full_resolution_operators() -> None:
    g = cv2.GaussianBlur(np.random.default_rng(1).random((64, 72)).astype(np.float32), (0, 0), 2.0)
    at = np.ix_(gf.grid_pixels(16, 4), gf.grid_pixels(18, 4))
    full = [gf._sobel(g, dx, dy) for dx, dy in ((1, 0), (0, 1), (2, 0), (0, 2), (1, 1))]
    for got, want in zip(gf._derivatives_at(g, 4), full, strict=True):
        np.testing.assert_allclose(got, want[at], atol=1e-6)
    q = g.reshape(16, 4, 18, 4)
    assert np.array_equal(gf._blocks(g, 4, "max"), q.max(axis=(1, 3)))
    assert np.array_equal(gf._blocks(g, 4, "min"), q.min(axis=(1, 3)))
    np.testing.assert_allclose(gf._blocks(g, 4, "mean"), q.mean(axis=(1, 3)), atol=1e-6)


def test_grid_features_shape_names_and_agreement_with_the_pixel_features() -> None:
    img = _image()
    f = gf.grid_features(img, 0.1, 2.25, 20.0, 120.0, 4)
    assert f.shape == (33, 38, len(feature_names())) and np.isfinite(f).all()  # 130 -> 33 (padded)
    px = pixel_features(img, 0.1, 2.25, 20.0, 120.0)
    at = np.ix_(gf.grid_pixels(32, 4), gf.grid_pixels(37, 4))
    names = feature_names()
    for name in ("intensity_s0", "intensity_s4", "fp_mean", "fp_dark_0.05", "sun_elevation_deg"):
        k = names.index(name)
        a, b = f[:32, :37, k][8:-8, 8:-8], px[at][..., k][8:-8, 8:-8]  # away from the borders
        assert np.allclose(a, b) or np.corrcoef(a.ravel(), b.ravel())[0, 1] > 0.9, name


def test_the_tree_walker_gives_scikit_learns_probabilities_bit_for_bit() -> None:
    from sklearn.ensemble import HistGradientBoostingClassifier

    rng = np.random.default_rng(2)
    x = rng.normal(size=(3000, 6)).astype(np.float32)
    y = (x[:, 0] + 0.5 * x[:, 1] ** 2 - x[:, 2] * x[:, 3] > 0.2) | (rng.random(3000) < 0.05)
    x[rng.random(x.shape) < 0.02] = np.nan  # missing values take their learned side
    model = HistGradientBoostingClassifier(max_iter=60, max_leaf_nodes=15, random_state=0).fit(x, y)
    test = rng.normal(size=(5000, 6)).astype(np.float32)
    test[::37, 2] = np.nan
    want = model.predict_proba(test)[:, list(model.classes_).index(True)]
    assert np.array_equal(TreeWalker(model).proba_safe(test), want)
    assert np.array_equal(proba_safe(model, test), want)

    class Plain:  # a model without scikit-learn's internals: its own predict_proba is used
        classes_ = np.array([False, True])

        def predict_proba(self, a: np.ndarray) -> np.ndarray:
            return np.tile([0.25, 0.75], (len(a), 1))

    assert (proba_safe(Plain(), test) == 0.75).all()


class _Half:
    classes_ = np.array([False, True])

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        p = 1.0 / (1.0 + np.exp(-x[:, 0] * 3.0))  # brighter = safer
        return np.stack([1 - p, p], axis=1)


def test_versions_and_their_parameters() -> None:
    v2, v1 = Learned(), Learned(version=1)
    assert v2.version == "2" and v2.params["grid_step"] == 4 and "predict_stride" not in v2.params
    assert v1.version == "1" and v1.grid_step == 0 and v1.params["predict_stride"] == 2
    with pytest.raises(InputError, match="version"):
        Learned(version=3)
    with pytest.raises(InputError, match="grid_step"):
        Learned(grid_step=1)
    img = _image((96, 96))
    scene = SceneInput("g", "moon", 0.1, local_metric_crs("moon", 0.0, 0.0).to_wkt(),
                       (0.1, 0.0, 0.0, 0.0, -0.1, 0.0), Sun(70.0, 120.0), img)  # fmt: skip
    for m in (v1, v2):
        m.model = _Half()
        det = m(scene)
        assert det.safety.shape == img.shape and det.safety.min() >= 0.0 and det.safety.max() <= 1.0
        assert det.sites and all(23 <= s.row <= 72 and 23 <= s.col <= 72 for s in det.sites)  # inside
        assert (det.safety[25:35, 35:65] < 0.5).all()  # the shadow


AUGMENT = """
import hashlib
import numpy as np
from hdabench.baselines.learned.method import augmented
img = np.random.default_rng(2).uniform(0.0, 0.3, (96, 96)).astype(np.float32)
rng = np.random.default_rng(5)
print("".join(hashlib.sha256(augmented(img, rng).tobytes()).hexdigest()[:16] for _ in range(6)))
"""


def test_augmentation_gives_the_same_bits_whatever_numpy_dispatches() -> None:
    """(issue 35) ``image ** gamma`` ran numpy's AVX-512 power, so learned's augmented fits
    scored otherwise on an AVX-512 CPU; through fixedmath they give numpy's baseline bits."""
    import os
    import subprocess
    import sys

    import numpy._core._multiarray_umath as um

    features = " ".join(f for f in um.__cpu_dispatch__ if um.__cpu_features__.get(f))
    run = [sys.executable, "-c", AUGMENT]
    here = subprocess.run(run, capture_output=True, text=True, check=True).stdout
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": features}
    baseline = subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout
    assert here == baseline and len(here.strip()) == 96
