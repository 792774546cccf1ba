"""hdabench 0.1's ``hdabench.registry`` (deprecated): import from :mod:`hdabench.methods.registry`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.methods.registry")
