"""hdabench 0.1's ``hdabench.crs`` (deprecated): import from :mod:`hdabench.model.crs`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.model.crs")
