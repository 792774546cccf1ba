"""hdabench 0.1's ``hdabench.scene_io`` (deprecated): import from :mod:`hdabench.io.scene_io`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.io.scene_io", "hdabench.util.hashing")
