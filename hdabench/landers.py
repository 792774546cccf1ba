"""hdabench 0.1's ``hdabench.landers`` (deprecated): import from :mod:`hdabench.model.landers`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.model.landers")
