"""hdabench 0.1's ``hdabench.loaders.tiling`` (deprecated): import from :mod:`hdabench.loaders.grid`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(
    __name__,
    "hdabench.loaders.grid",
    "hdabench.loaders.regions",
    "hdabench.loaders.cutting",
    "hdabench.util.windows",
)
