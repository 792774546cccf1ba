"""hdabench 0.1's ``hdabench.suites`` (deprecated): import from :mod:`hdabench.datasets.catalog`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(
    __name__,
    "hdabench.datasets.catalog",
    "hdabench.datasets.build",
    "hdabench.io.manifest",
    "hdabench.synth.classes",
)
