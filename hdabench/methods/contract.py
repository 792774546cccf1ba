"""The method contract: ``SceneInput -> Detection``.

A method is any callable taking a :class:`~hdabench.model.scene.SceneInput` and returning a
:class:`Detection`, or a class whose instances are such callables, optionally with
``fit(scenes)`` (called with the train-split scenes, truth included, before
evaluation). Optional attributes: ``version`` (recorded in results) and ``params``
(a dict recorded in results; never passed back to the method). ``needs_truth = True``
is refused for every method but the registered ``oracle``, which the harness then
hands the whole :class:`~hdabench.model.scene.Scene`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from hdabench.model.scene import SceneInput

MAX_SITES = 5


class Method(Protocol):
    """What ``hdabench eval`` runs."""

    def __call__(self, scene: SceneInput) -> Detection: ...


@dataclass(frozen=True)
class Site:
    """A ranked landing site: pixel row and column on the scene grid, and a score."""

    row: float
    col: float
    score: float


@dataclass(frozen=True, eq=False)
class Detection:
    """A method's answer for one scene.

    ``safety``: float map on the scene grid, 1 = safe landing centre, 0 = hazard.
    ``sites``: up to 5 sites, best first.
    ``dem``: optional reconstructed elevation map on the scene grid (m, in the scene's
    map frame, NaN where not reconstructed), scored by the ``recon-v1`` metric group.
    ``state``: optional, anything picklable: on the ``landing`` track the harness hands it back
    at the method's next decision point (``SceneInput.landing.state``); elsewhere ignored.
    """

    safety: NDArray[np.float32]
    sites: tuple[Site, ...] = ()
    dem: NDArray[np.float32] | None = None
    state: Any = None


class MethodOutputError(Exception):
    """A method returned something that is not a valid Detection for the scene."""


def validate_detection(out: Any, shape: tuple[int, int]) -> Detection:
    """Check a method's return value against the scene grid; raise with the reason."""
    if not isinstance(out, Detection):
        raise MethodOutputError(
            f"returned {type(out).__name__}, expected hdabench.methods.contract.Detection"
        )
    safety = np.asarray(out.safety)
    if safety.shape != shape:
        raise MethodOutputError(f"safety map has shape {safety.shape}, scene grid is {shape}")
    if not np.issubdtype(safety.dtype, np.number) or np.issubdtype(safety.dtype, np.complexfloating):
        raise MethodOutputError(f"safety map dtype {safety.dtype} is not real-valued")
    safety = safety.astype(np.float32)
    if not np.isfinite(safety).all():
        raise MethodOutputError("safety map holds NaN or infinite values")
    if safety.min() < 0.0 or safety.max() > 1.0:
        raise MethodOutputError(
            f"safety map values span [{safety.min():g}, {safety.max():g}], must be in [0, 1]"
        )
    raw_sites = tuple(out.sites)
    if len(raw_sites) > MAX_SITES:
        raise MethodOutputError(f"returned {len(raw_sites)} sites, at most {MAX_SITES} allowed")
    sites = []
    for n, s in enumerate(raw_sites):
        try:
            row, col, score = (float(v) for v in ((s.row, s.col, s.score) if isinstance(s, Site) else s))
        except (TypeError, ValueError):
            raise MethodOutputError(f"site {n} is not (row, col, score): {s!r}") from None
        if not all(math.isfinite(v) for v in (row, col, score)):
            raise MethodOutputError(f"site {n} has a non-finite value: {(row, col, score)}")
        if not (-0.5 <= row < shape[0] - 0.5 and -0.5 <= col < shape[1] - 0.5):
            raise MethodOutputError(f"site {n} at (row {row:g}, col {col:g}) is outside the {shape} grid")
        sites.append(Site(row, col, score))
    return Detection(safety=safety, sites=tuple(sites), dem=_validate_dem(out.dem, shape), state=out.state)


def _validate_dem(dem: Any, shape: tuple[int, int]) -> NDArray[np.float32] | None:
    """A returned elevation map: None, or real values on the scene grid (NaN = not reconstructed)."""
    if dem is None:
        return None
    arr = np.asarray(dem)
    if arr.shape != shape:
        raise MethodOutputError(f"dem has shape {arr.shape}, scene grid is {shape}")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise MethodOutputError(f"dem dtype {arr.dtype} is not real-valued")
    arr = arr.astype(np.float32)
    if np.isinf(arr).any():
        raise MethodOutputError("dem holds infinite values (use NaN where not reconstructed)")
    return arr
