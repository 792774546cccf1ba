"""hdabench 0.1's ``hdabench.interrupts`` (deprecated): import from :mod:`hdabench.util.interrupts`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.interrupts")
