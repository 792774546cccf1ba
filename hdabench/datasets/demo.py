"""An example DEM for ``hdabench demo``, the truth benchmark and tests: fractal ground with boulders.

Seeded and deterministic; built from the synthetic generator's pieces
(:mod:`hdabench.synth`), but simpler and faster than a suite scene.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hdabench.synth.fractal import fractal_surface
from hdabench.synth.rocks import MIN_ROCK_PX, stamp_rock


def example_dem(size: int = 1024, gsd_m: float = 0.1, seed: int = 0) -> NDArray[np.float32]:
    """A rough lunar-like DEM (m): 6 deg RMS-slope fBm (H = 0.8) with boulders.

    Boulders: 0.05 per m^2, exponentially distributed diameters of mean 0.3 m, drawn as
    the generator's half-ellipsoid rocks (:func:`hdabench.synth.rocks.stamp_rock`) with
    height D / 4; those under 1.5 px are skipped.
    """
    rng = np.random.default_rng(seed)
    z = fractal_surface((size, size), gsd_m, 6.0, 0.8, rng)
    n = int(0.05 * (size * gsd_m) ** 2)
    for d, x, y in zip(
        rng.exponential(0.3, n), rng.uniform(0, size, n), rng.uniform(0, size, n), strict=True
    ):
        if d / gsd_m >= MIN_ROCK_PX:
            stamp_rock(z, float(x), float(y), float(d), gsd_m, height_frac=0.25)
    return z


def write_demo(out: Path, lander_name: str, size: int, seed: int, quiet: bool = False) -> int:
    """Write an example DEM GeoTIFF (local lunar frame) and its truth for both definitions."""
    import time

    from affine import Affine

    from hdabench.loaders.truth_file import truth_file
    from hdabench.model.crs import local_metric_crs
    from hdabench.model.landers import get_lander
    from hdabench.util.errors import InputError
    from hdabench.util.geotiff import write_geotiff

    if size < 64:
        raise InputError(f"--size must be at least 64 px, got {size}")
    lander = get_lander(lander_name)
    gsd = 0.1
    z = example_dem(size, gsd, seed)
    out.mkdir(parents=True, exist_ok=True)
    dem_path = out / "example_dem.tif"
    crs = local_metric_crs("moon", -8.97, 15.50)  # near Apollo 11's region, nominal
    half = size * gsd / 2
    write_geotiff(dem_path, z, crs, Affine(gsd, 0, -half, 0, -gsd, half), nodata=float("nan"), compress=False)
    for definition in ("plane", "pads-v2"):
        t0 = time.perf_counter()
        s = truth_file(dem_path, out / f"truth_{definition}.tif", lander, definition)
        if not quiet:
            print(
                f"{definition:>5}: {s.out}  {s.n_safe / max(s.n_valid, 1):6.1%} of {s.n_valid} valid "
                f"centres safe for {lander.name}  ({time.perf_counter() - t0:.2f} s)"
            )
    return 0
