"""hdabench 0.1's ``hdabench.fitting`` (deprecated): import from :mod:`hdabench.harness.fitting`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.harness.fitting")
