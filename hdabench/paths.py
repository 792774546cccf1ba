"""hdabench 0.1's ``hdabench.paths`` (deprecated): import from :mod:`hdabench.util.paths`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.paths")
