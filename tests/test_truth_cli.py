"""``hdabench truth`` on GeoTIFF DEMs: outputs, blocked processing, and bad input."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine
from conftest import write_dem
from rasterio.crs import CRS

from hdabench.cli import main
from hdabench.datasets.demo import example_dem
from hdabench.loaders.truth_file import truth_file
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth


def _only(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir())


def test_truth_cli_writes_bands_on_same_grid(tmp_path, capsys):
    z = example_dem(128, 0.1, seed=2)[:100, :120]
    dem = write_dem(tmp_path / "dem.tif", z)
    out = tmp_path / "truth.tif"
    assert main(["truth", str(dem), "--lander", "alhat", "--definition", "plane", "--out", str(out)]) == 0
    with rasterio.open(out) as t, rasterio.open(dem) as d:
        assert t.descriptions == ("slope_deg", "roughness_m", "safe", "valid")
        assert t.crs == d.crs and t.transform == d.transform and t.shape == d.shape
        bands = t.read()
    ref = compute_truth(z, 0.1, get_lander("alhat"), "plane")
    np.testing.assert_allclose(bands[0], ref.slope_deg, atol=1e-4, equal_nan=True)
    np.testing.assert_allclose(bands[1], ref.roughness_m, atol=1e-5, equal_nan=True)
    np.testing.assert_array_equal(bands[2] == 1, ref.safe)
    np.testing.assert_array_equal(bands[3] == 1, ref.valid)
    assert "valid centres" in capsys.readouterr().out


def test_each_codec_writes_the_same_values(tmp_path):
    dem = write_dem(tmp_path / "dem.tif", example_dem(128, 0.1, seed=5)[:100, :110])
    read = {}
    for codec in ("zstd", "deflate", "none"):
        out = tmp_path / f"{codec}.tif"
        assert (
            main(["--quiet", "truth", str(dem), "--lander", "alhat", "--compress", codec, "--out", str(out)])
            == 0
        )
        with rasterio.open(out) as t:
            read[codec] = t.read()
            assert (t.compression.name.lower() if t.compression else "none") == codec
    assert np.array_equal(read["zstd"], read["deflate"], equal_nan=True)
    assert np.array_equal(read["zstd"], read["none"], equal_nan=True)
    assert main(["truth", str(dem), "--lander", "alhat", "--compress", "lzma", "--out", "x.tif"]) == 2


@pytest.mark.parametrize("definition", ["plane", "pads"])
def test_tiled_equals_whole(tmp_path, definition):
    z = example_dem(128, 0.1, seed=4)[:90, :110].copy()
    z[10:14, 60:70] = -9999.0
    dem = write_dem(tmp_path / "dem.tif", z, nodata=-9999.0)
    lander = get_lander("alhat")
    truth_file(dem, tmp_path / "a.tif", lander, definition, tile=16)
    truth_file(dem, tmp_path / "b.tif", lander, definition, tile=4096)
    with rasterio.open(tmp_path / "a.tif") as a, rasterio.open(tmp_path / "b.tif") as b:
        np.testing.assert_allclose(a.read(), b.read(), atol=2e-4, equal_nan=True)
        assert (a.read(4)[10:14, 60:70] == 0).all()


def test_read_units_give_each_tile_its_own_window(tmp_path):
    """A unit of tiles read in one call gives every tile the heights a read of its own padded
    window gives, bit for bit, edges and no-data included."""
    from hdabench.loaders.dem import open_dem, read_window
    from hdabench.loaders.truth_file import UNIT_TILES, _read_unit, _read_units
    from hdabench.util.windows import tile_windows

    z = example_dem(128, 0.1, seed=5)[:70, :150].copy()
    z[:5, 140:] = -9999.0
    dem_path = write_dem(tmp_path / "dem.tif", z, nodata=-9999.0)
    halo = 6
    windows = tile_windows(70, 150, 16)
    units = _read_units(windows, halo)
    assert [w for u in units for w in u] == windows
    assert max(len(u) for u in units) == UNIT_TILES and len({w[0] for w in units[0]}) == 1
    with open_dem(dem_path) as dem:
        for unit in units:
            z_unit, shade = _read_unit(dem, None, unit, 0, 0, halo)
            assert shade is None
            for r, c, h, w in unit:
                own = read_window(dem, r, c, h, w, halo)
                cut = z_unit[:, c - unit[0][1] : c - unit[0][1] + w + 2 * halo]
                assert np.array_equal(cut, own, equal_nan=True)


def test_a_shadow_mask_in_tiles_is_the_whole_mask(tmp_path):
    """``--shadow``: read unit by unit with the DEM, the mask makes the same centres unsafe as
    one tile over the whole DEM, and only near the shadow (nova-c treats shadow as a hazard)."""
    cols = np.arange(150, dtype=np.float32)
    dem = write_dem(tmp_path / "dem.tif", np.tile(0.01 * cols, (110, 1)))  # a 0.1 deg plane: safe
    shade = np.zeros((110, 150), np.float32)
    shade[50:60, 100:112] = 1.0
    mask = write_dem(tmp_path / "shadow.tif", shade)
    lander = get_lander("nova-c")
    for name, tile, sp in (("tiled", 32, mask), ("whole", 4096, mask), ("lit", 32, None)):
        truth_file(dem, tmp_path / f"{name}.tif", lander, "plane", shadow_path=sp, tile=tile)
    with rasterio.open(tmp_path / "tiled.tif") as a, rasterio.open(tmp_path / "whole.tif") as b:
        safe, whole = a.read(3), b.read(3)
    with rasterio.open(tmp_path / "lit.tif") as c:
        lit = c.read(3)
    assert np.array_equal(safe, whole)
    assert lit[20:90, 20:130].all() and not safe[55, 106]  # the shadow, not the plane, is unsafe
    assert safe[20:90, 20:70].all()  # far from it, every valid centre stays safe


def test_scale_applied_offset_ignored(tmp_path):
    """LOLA-style int16 DN x scale + radius offset: truth uses DN x scale only."""
    z = example_dem(128, 0.1, seed=6)[:80, :80]
    dn = np.round(z / 0.001).astype(np.int16)
    path = tmp_path / "dn.tif"
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=80,
        width=80,
        count=1,
        dtype="int16",
        crs=CRS.from_user_input("IAU_2015:30110"),
        transform=Affine(0.1, 0, 0, 0, -0.1, 0),
    ) as dst:
        dst.write(dn, 1)
        dst.scales = (0.001,)
        dst.offsets = (1737400.0,)
    truth_file(path, tmp_path / "t.tif", get_lander("alhat"), "plane")
    ref = compute_truth(dn * 0.001, 0.1, get_lander("alhat"), "plane")
    with rasterio.open(tmp_path / "t.tif") as t:
        np.testing.assert_allclose(t.read(2), ref.roughness_m, atol=1e-5, equal_nan=True)


def test_geographic_with_gsd_override(tmp_path):
    z = np.zeros((64, 64), np.float32)
    dem = write_dem(
        tmp_path / "geo.tif",
        z,
        crs=CRS.from_user_input("IAU_2015:30100"),
        transform=Affine(1e-5, 0, 0, 0, -1e-5, 0),
    )
    out = tmp_path / "t.tif"
    assert main(["truth", str(dem), "--lander", "alhat", "--gsd", "0.1", "--out", str(out), "--quiet"]) == 0
    with rasterio.open(out) as t:
        assert t.read(3)[32, 32] == 1


def test_peak_memory_is_one_tile_not_the_dem(tmp_path):
    """A 2000x2000 DEM (16 MB as float32) is processed in tiles: numpy peak stays far below it."""
    z = np.zeros((2000, 2000), np.float32)
    z += np.linspace(0, 10, 2000, dtype=np.float32)[None, :]
    dem = write_dem(tmp_path / "big.tif", z)
    lander = get_lander("alhat")
    truth_file(dem, tmp_path / "warm.tif", lander, "plane", tile=256)  # compile kernels first
    tracemalloc.start()
    truth_file(dem, tmp_path / "t.tif", lander, "plane", tile=256)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 8e6, peak


def _fails(tmp_path, argv, needle, capsys):
    before = set(_only(tmp_path))
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1, err
    assert needle in err, err
    assert set(_only(tmp_path)) == before  # no partial output, no temp files


def test_bad_geographic_without_gsd(tmp_path, capsys):
    dem = write_dem(
        tmp_path / "geo.tif",
        np.zeros((64, 64)),
        crs=CRS.from_user_input("IAU_2015:30100"),
        transform=Affine(1e-5, 0, 0, 0, -1e-5, 0),
    )
    _fails(
        tmp_path, ["truth", str(dem), "--lander", "alhat", "--out", str(tmp_path / "o.tif")], "--gsd", capsys
    )


def test_bad_non_square_pixels(tmp_path, capsys):
    dem = write_dem(tmp_path / "ns.tif", np.zeros((64, 64)), transform=Affine(0.1, 0, 0, 0, -0.2, 0))
    _fails(
        tmp_path,
        ["truth", str(dem), "--lander", "alhat", "--out", str(tmp_path / "o.tif")],
        "not square",
        capsys,
    )


def test_bad_dem_smaller_than_footprint(tmp_path, capsys):
    dem = write_dem(tmp_path / "small.tif", np.zeros((20, 20)))
    _fails(
        tmp_path,
        ["truth", str(dem), "--lander", "alhat", "--out", str(tmp_path / "o.tif")],
        "smaller than",
        capsys,
    )


def test_bad_all_nodata(tmp_path, capsys):
    dem = write_dem(tmp_path / "nd.tif", np.full((64, 64), -9999.0), nodata=-9999.0)
    _fails(
        tmp_path,
        ["truth", str(dem), "--lander", "alhat", "--out", str(tmp_path / "o.tif")],
        "no landing centre",
        capsys,
    )


def test_bad_unreadable_file(tmp_path, capsys):
    bad = tmp_path / "garbage.tif"
    bad.write_bytes(b"this is not a raster at all" * 10)
    _fails(
        tmp_path,
        ["truth", str(bad), "--lander", "alhat", "--out", str(tmp_path / "o.tif")],
        "garbage.tif",
        capsys,
    )


def test_bad_missing_file(tmp_path, capsys):
    _fails(
        tmp_path,
        ["truth", str(tmp_path / "nope.tif"), "--lander", "alhat", "--out", str(tmp_path / "o.tif")],
        "no such file",
        capsys,
    )


def test_bad_unknown_lander(tmp_path, capsys):
    dem = write_dem(tmp_path / "d.tif", np.zeros((64, 64)))
    _fails(
        tmp_path,
        ["truth", str(dem), "--lander", "novac", "--out", str(tmp_path / "o.tif")],
        "did you mean 'nova-c'",
        capsys,
    )


def test_bad_gsd_too_coarse(tmp_path, capsys):
    dem = write_dem(tmp_path / "c.tif", np.zeros((64, 64)), gsd=5.0)
    _fails(
        tmp_path, ["truth", str(dem), "--lander", "alhat", "--out", str(tmp_path / "o.tif")], "m/px", capsys
    )


def test_existing_output_kept_on_failure(tmp_path, capsys):
    out = tmp_path / "o.tif"
    out.write_bytes(b"previous result")
    dem = write_dem(tmp_path / "nd.tif", np.full((64, 64), -9999.0), nodata=-9999.0)
    assert main(["truth", str(dem), "--lander", "alhat", "--out", str(out)]) == 2
    assert out.read_bytes() == b"previous result"
    capsys.readouterr()
