"""hdabench 0.1's ``hdabench.sweep`` (deprecated): import from :mod:`hdabench.harness.sweep`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.harness.sweep")
