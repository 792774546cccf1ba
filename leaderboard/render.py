"""hdabench 0.1's ``hdabench.leaderboard.render`` (deprecated):
import from :mod:`hdabench.leaderboard.tables`."""

from hdabench.util.compat import moved_module

__getattr__ = moved_module(__name__, "hdabench.leaderboard.tables", "hdabench.leaderboard.publish")
