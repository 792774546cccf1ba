"""P(safe) of a fitted ``HistGradientBoostingClassifier``, its trees walked by numba.

scikit-learn's own predictor walks each tree over all samples in turn (one pass over the
samples per tree, 200 trees); here each sample walks all the trees in one go, in
parallel over samples. The answer is scikit-learn's bit for bit: the same comparisons
(the features as float64, ``x <= threshold``, a NaN goes where the node sends missing
values), the raw scores summed in the same order (the baseline, then tree by tree), and
scikit-learn's own loss turning them into probabilities (tests/test_learned.py checks the
identity). A model this walker does not know (categorical splits, several trees per
iteration, a scikit-learn without these internals) is predicted by scikit-learn itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

BLOCK = 256  # samples walked through one tree at a time: the tree and the block stay in L1


@njit(cache=True, parallel=True)
def _walk(x, start, feature, threshold, missing_left, left, right, leaf, value, base, out):  # type: ignore[no-untyped-def]
    n = x.shape[0]
    n_blocks = (n + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        lo, hi = b * BLOCK, min((b + 1) * BLOCK, n)
        for i in range(lo, hi):
            out[i] = base
        for t in range(start.size):  # tree by tree: each sample's sum runs in tree order
            off = start[t]
            for i in range(lo, hi):
                k = off
                while not leaf[k]:
                    v = np.float64(x[i, feature[k]])
                    go_left = missing_left[k] if np.isnan(v) else v <= threshold[k]
                    k = off + (left[k] if go_left else right[k])
                out[i] += value[k]


class TreeWalker:
    """The trees of a fitted binary ``HistGradientBoostingClassifier`` as flat arrays."""

    def __init__(self, model: Any) -> None:
        preds = [it[0] for it in model._predictors]
        if any(len(it) != 1 for it in model._predictors):
            raise ValueError("several trees per iteration")
        nodes = [p.nodes for p in preds]
        if any(bool(n["is_categorical"].any()) for n in nodes):
            raise ValueError("categorical splits")
        all_nodes = np.concatenate(nodes)
        self.start = np.cumsum([0] + [len(n) for n in nodes[:-1]]).astype(np.int64)
        self.feature = all_nodes["feature_idx"].astype(np.int64)
        self.threshold = all_nodes["num_threshold"].astype(np.float64)
        self.missing_left = all_nodes["missing_go_to_left"].astype(np.bool_)
        self.left = all_nodes["left"].astype(np.int64)
        self.right = all_nodes["right"].astype(np.int64)
        self.leaf = all_nodes["is_leaf"].astype(np.bool_)
        self.value = all_nodes["value"].astype(np.float64)
        base = np.asarray(model._baseline_prediction, np.float64)
        if base.size != 1:
            raise ValueError("more than one baseline")
        self.base = float(base.ravel()[0])
        self.loss = model._loss
        self.column = list(model.classes_).index(True)

    def proba_safe(self, x: NDArray[np.floating]) -> NDArray[np.float64]:
        """P(class True) of each row of ``x`` (n, n_features)."""
        raw = np.empty(x.shape[0], np.float64)
        _walk(
            np.ascontiguousarray(x), self.start, self.feature, self.threshold, self.missing_left, self.left,
            self.right, self.leaf, self.value, self.base, raw,
        )  # fmt: skip
        proba = self.loss.predict_proba(raw.reshape(-1, 1) if raw.ndim == 1 else raw)
        return np.asarray(proba[:, self.column], np.float64)


def proba_safe(model: Any, x: NDArray[np.floating]) -> NDArray[np.float64]:
    """P(safe) of each row of ``x``: the tree walker where it knows the model, else scikit-learn."""
    try:
        walker = TreeWalker(model)
    except (AttributeError, KeyError, TypeError, ValueError):
        return np.asarray(model.predict_proba(x)[:, list(model.classes_).index(True)], np.float64)
    return walker.proba_safe(x)
