"""hdabench 0.1's ``hdabench.workpool`` (deprecated): import from :mod:`hdabench.exec.workpool`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.exec.workpool", "hdabench.exec.worker")
