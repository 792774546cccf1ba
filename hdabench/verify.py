"""hdabench 0.1's ``hdabench.verify`` (deprecated): import from :mod:`hdabench.datasets.verify`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.datasets.verify")
