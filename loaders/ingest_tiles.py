"""hdabench 0.1's ``hdabench.loaders.ingest_tiles`` (deprecated):
import from :mod:`hdabench.loaders.ingest_scenes`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.loaders.ingest_scenes")
