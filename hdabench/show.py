"""hdabench 0.1's ``hdabench.show`` (deprecated): import from :mod:`hdabench.harness.show`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.harness.show", "hdabench.util.figure")
