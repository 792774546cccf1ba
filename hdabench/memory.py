"""hdabench 0.1's ``hdabench.memory`` (deprecated): import from :mod:`hdabench.util.memory`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.memory")
