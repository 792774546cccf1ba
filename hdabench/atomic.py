"""hdabench 0.1's ``hdabench.atomic`` (deprecated): import from :mod:`hdabench.util.atomic`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.atomic")
