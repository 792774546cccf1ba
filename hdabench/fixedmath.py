"""hdabench 0.1's ``hdabench.fixedmath`` (deprecated): import from :mod:`hdabench.util.fixedmath`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.fixedmath")
