"""hdabench 0.1's ``hdabench.procs`` (deprecated): import from :mod:`hdabench.exec.procs`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.exec.procs")
