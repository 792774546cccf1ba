"""Running per-scene work: the eval worker pool, process pools, Dask, one map_scenes()."""
