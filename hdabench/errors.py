"""hdabench 0.1's ``hdabench.errors`` (deprecated): import from :mod:`hdabench.util.errors`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.errors")
