"""hdabench 0.1's ``hdabench.lidar_cast`` (deprecated): import from :mod:`hdabench.lidar.perspective`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.lidar.perspective")
