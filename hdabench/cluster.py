"""hdabench 0.1's ``hdabench.cluster`` (deprecated): import from :mod:`hdabench.exec.cluster`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.exec.cluster")
