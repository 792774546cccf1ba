"""Names the command line offers and the library defines, in one light module.

The CLI builds its parser from these without importing the library (``hdabench --help``
starts in a fraction of a second); the library defines its registries with the same
names, and ``tests/test_architecture.py`` checks that they agree.
"""

from __future__ import annotations

BODY_NAMES = ("moon", "mars", "earth")  # hdabench.model.crs.BODIES
SPLITS = ("train", "val", "test", "all")  # the usual splits, and "all" of them; a suite may name more
# (synth-moon-v2's test-ood-*: hdabench/data/suites), checked against the suite when it is opened
TRUTH_DEFINITIONS = ("pads", "pads-v2", "plane")  # hdabench.truth.compute.DEFINITIONS
TRACK_NAMES = ("2d", "sequence", "lidar", "landing")  # hdabench.harness.tracks.TRACKS
DEFAULT_SUITE = "synth-moon-v1"
DEFAULT_LIDAR = "alhat-flash-lidar"  # the lidar track's profile unless --lidar names another
DEFAULT_TIMEOUT_S = 300.0  # per scene; recorded in run.json ("harness")
TILE_LAYERS = ("image", "safe", "valid", "slope_deg", "roughness_m", "shadow", "hazard")
TILE_FORMATS = ("geotiff", "npz")
TILE_LAYOUTS = ("flat", "torchgeo")  # hdabench tiles --layout
LIST_TOPICS = ("landers", "suites", "methods", "recipes", "terrains", "lidars")
