"""Ground floor: errors, atomic writes, paths, TOML, hashing, GeoTIFF writing, signals."""
