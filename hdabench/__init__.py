"""hdabench: the open benchmark for planetary landing hazard detection and avoidance."""

from __future__ import annotations

__version__ = "0.1.1"
