"""``learned``: gradient-boosted trees on multi-scale image features, trained on hdabench tiles."""

from hdabench.baselines.learned.method import Learned

__all__ = ["Learned"]
