"""hdabench 0.1's ``hdabench.evaluate`` (deprecated): import from :mod:`hdabench.harness.evaluate`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(
    __name__,
    "hdabench.harness.evaluate",
    "hdabench.datasets.suite_ref",
    "hdabench.exec.worker",
    "hdabench.harness.scoring",
    "hdabench.harness.tracks",
    "hdabench.util.constants",
)
