"""hdabench 0.1's ``hdabench.tomlfile`` (deprecated): import from :mod:`hdabench.util.tomlfile`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.util.tomlfile")
