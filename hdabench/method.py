"""Deprecated alias of :mod:`hdabench.methods.contract` (the hdabench 0.1 name), kept so that code written
against 0.1 keeps working; import from :mod:`hdabench.methods.contract` instead."""

from __future__ import annotations

import warnings

from hdabench.methods.contract import (
    MAX_SITES,
    Detection,
    Method,
    MethodOutputError,
    Site,
    validate_detection,
)

__all__ = ["MAX_SITES", "Detection", "Method", "MethodOutputError", "Site", "validate_detection"]

warnings.warn(
    f"{__name__} is deprecated; import from hdabench.methods.contract", DeprecationWarning, stacklevel=2
)
