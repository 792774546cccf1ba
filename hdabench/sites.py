"""Deprecated alias of :mod:`hdabench.methods.sites` (the hdabench 0.1 name), kept so that code written
against 0.1 keeps working; import from :mod:`hdabench.methods.sites` instead."""

from __future__ import annotations

import warnings

from hdabench.methods.sites import best_score_sites, region_centre_sites

__all__ = ["best_score_sites", "region_centre_sites"]

warnings.warn(
    f"{__name__} is deprecated; import from hdabench.methods.sites", DeprecationWarning, stacklevel=2
)
