"""Lidar sensors: profiles, the parallel and perspective models, one simulate()."""
