"""hdabench 0.1's ``hdabench.demo`` (deprecated): import from :mod:`hdabench.datasets.demo`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.datasets.demo")
