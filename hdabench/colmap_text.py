"""hdabench 0.1's ``hdabench.colmap_text`` (deprecated): import from :mod:`hdabench.io.colmap_text`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.io.colmap_text")
