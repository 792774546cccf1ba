"""Product families ../shared/realdata lacks, as faithful generated fixtures, and the quirks
they expose (COMPRESSED_FILE scaling, LINE_SUFFIX_BYTES, west-positive longitudes)."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import rasterio
from conftest import REALDATA
from pds_fixtures import (
    hirise_dteec,
    hirise_edr_suffix,
    hirise_rdr_jp2,
    lola_ldem,
    lola_ldem_jp2,
    lroc_nac_dtm_geotiff,
)

from hdabench.cli import main
from hdabench.loaders.product import inspect, open_product, read_physical
from hdabench.util.errors import InputError


def _read(path):
    src, info, phys = open_product(path)
    with src:
        return info, read_physical(src, phys)


def _meridian(wkt: str) -> float:
    return float(re.search(r'central_meridian",([-\d.eE+]+)', wkt).group(1))


def test_hirise_dteec_float_dtm_with_missing_constant(tmp_path):
    path, z = hirise_dteec(tmp_path)
    info = inspect(path)
    assert (info.kind, info.body, info.shape, info.dtype) == ("dem", "mars", (40, 32), "float32")
    assert info.gsd_m == 1.0
    assert info.product_id.startswith("DTEEC_") and info.instrument == "HIRISE"
    assert info.nodata_fraction == pytest.approx(3 / 32)
    assert info.min == pytest.approx(np.nanmin(z)) and info.max == pytest.approx(np.nanmax(z))
    _, v = _read(path)
    np.testing.assert_array_equal(np.isnan(v), np.isnan(z))
    np.testing.assert_allclose(v, z, equal_nan=True)
    # label longitudes 0-360 (CENTER_LONGITUDE 326.85): reported east-positive in (-180, 180]
    assert any(q.startswith("longitude-domain-360") for q in info.quirks)
    with rasterio.open(path) as src:  # independent: equirectangular inverse by hand
        x, y = src.transform @ (16, 20)
    lon = 326.85 + math.degrees(x / (3396190.0 * math.cos(math.radians(-28.8)))) - 360.0
    assert info.center_lon_deg == pytest.approx(lon, abs=1e-6)
    assert info.center_lat_deg == pytest.approx(math.degrees(y / 3396190.0), abs=1e-6)


def test_west_positive_longitude_meridian_is_corrected(tmp_path):
    east, _ = hirise_dteec(tmp_path, center_lon=-30.0)
    west, _ = hirise_dteec(tmp_path, west=True, center_lon=30.0)  # 30 W is -30 E
    with rasterio.open(west) as src:
        assert _meridian(src.crs.to_wkt()) == 30.0  # what GDAL 3.10 makes of it (wrong)
    a, b = inspect(east), inspect(west)
    assert _meridian(b.crs) == -30.0 and any(q.startswith("west-positive") for q in b.quirks)
    assert b.center_lon_deg == pytest.approx(a.center_lon_deg, abs=1e-9)


def test_west_positive_isis_cube(tmp_path):
    src = REALDATA / "isis3/isis2pds/ldem_4_reduced.cub"
    if not src.exists():
        pytest.skip(f"realdata not present at {REALDATA}")
    raw = src.read_bytes()
    cube = tmp_path / "west.cub"
    cube.write_bytes(
        raw.replace(b"LongitudeDirection = PositiveEast", b"LongitudeDirection = PositiveWest").replace(
            b"CenterLongitude    = 180.0", b"CenterLongitude    =  90.0"
        )
    )
    info = inspect(cube)
    assert _meridian(info.crs) == -90.0 and info.min == inspect(src).min


def test_hirise_rdr_jp2_label_scaling(tmp_path):
    lbl, jp2, iof = hirise_rdr_jp2(tmp_path)
    with rasterio.open(lbl) as src:  # GDAL opens the JP2 through the label but drops the scaling
        assert src.scales[0] == 1.0 and src.offsets[0] == 0.0 and src.nodata is None
    for path in (lbl, jp2):  # the label is found beside the JP2 too
        info, v = _read(path)
        assert info.kind == "image" and info.body == "mars" and info.gsd_m == 0.25
        assert info.scale == 2e-4 and info.offset == 0.01
        assert any(q.startswith("compressed-file-scaling") for q in info.quirks)
        assert not any(q.startswith("truncated") for q in info.quirks)
        np.testing.assert_allclose(v, iof, rtol=1e-12, equal_nan=True)
        assert (info.incidence_deg, info.subsolar_azimuth_deg) == (62.5, 201.25)
        # PDS3 SUB_SOLAR_AZIMUTH runs clockwise from 3 o'clock; north-up map: north at 270
        assert info.sun_azimuth_deg == pytest.approx(291.25)
    assert inspect(lbl).nodata_fraction == pytest.approx(2 / 64)
    jp2.unlink()
    with pytest.raises(InputError, match=r"RED\.LBL: COMPRESSED_FILE names ESP_011491_1760_RED\.JP2"):
        inspect(lbl)


def test_line_prefix_and_suffix_bytes(tmp_path):
    path, dn = hirise_edr_suffix(tmp_path)
    with rasterio.open(path) as src:
        gdal = src.read(1).astype(np.float64)
    info, v = _read(path)
    np.testing.assert_array_equal(v, dn)
    assert any(q.startswith("line-suffix-bytes") for q in info.quirks)
    if np.array_equal(gdal, dn):  # pragma: no cover - a GDAL that learnt LINE_SUFFIX_BYTES
        pytest.xfail("GDAL now reads LINE_SUFFIX_BYTES itself; the quirk is harmless but unneeded")


def test_lroc_nac_dtm_geotiff(tmp_path, capsys):
    path, z = lroc_nac_dtm_geotiff(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert (d["kind"], d["body"], d["shape"], d["gsd_m"]) == ("dem", "moon", [48, 48], 2.0)
    assert d["nodata_fraction"] == pytest.approx(25 / 48**2)
    assert d["min"] == pytest.approx(np.nanmin(z)) and d["max"] == pytest.approx(np.nanmax(z))
    assert d["center_lon_deg"] == pytest.approx(23.47, abs=1e-9)  # the grid is centred on x = 0


def test_lola_ldem_pds3_detached_heights_not_radii(tmp_path):
    lbl, h = lola_ldem(tmp_path)
    with rasterio.open(lbl) as src:  # GDAL applies OFFSET = radius: radii, not heights
        assert src.offsets[0] == 1737400.0 and src.scales[0] == 0.5
        assert src.transform.c == pytest.approx(-math.pi * 1737400.0, rel=1e-6)  # global, 0-360 E
    for path in (lbl, lbl.with_suffix(".IMG")):
        info, v = _read(path)
        assert (info.kind, info.body, info.product_id, info.instrument) == ("dem", "moon", "LDEM_1", "LOLA")
        assert info.reference_m == 1737400.0 and info.gsd_m == pytest.approx(2 * math.pi * 1737400.0 / 360)
        np.testing.assert_array_equal(v, h)
        assert info.center_lon_deg == pytest.approx(180.0) and info.center_lat_deg == pytest.approx(0.0)


def test_lola_ldem_jp2_with_detached_label_gives_heights_like_the_img(tmp_path):
    lbl_jp2, h_jp2 = lola_ldem_jp2(tmp_path)
    lbl_img, _h_img = lola_ldem(tmp_path)
    with rasterio.open(lbl_jp2) as src:  # GDAL opens the JP2 through the label and drops SCALING/OFFSET
        assert src.offsets[0] == 0.0 and src.scales[0] == 1.0
    info_j, v_j = _read(lbl_jp2)
    _info_i, v_i = _read(lbl_img)
    assert info_j.kind == "dem" and info_j.reference_m == 1737400.0 and info_j.scale == 0.5
    assert any(q.startswith("radius-offset") for q in info_j.quirks)
    assert any(q.startswith("compressed-file-scaling") for q in info_j.quirks)
    np.testing.assert_array_equal(v_j, h_jp2)
    # one product in two longitude domains: the JP2's column 0 is 180 W, the IMG's is 0 E
    np.testing.assert_array_equal(v_j, np.roll(v_i, -180, axis=1))
    assert (inspect(lbl_jp2).min, inspect(lbl_jp2).max) == (inspect(lbl_img).min, inspect(lbl_img).max)
    from hdabench.loaders.product import lat_lon

    for r, c in ((10, 0), (90, 45), (170, 359)):  # the same ground point holds the same height
        xj, yj = rasterio.transform.xy(rasterio.open(lbl_jp2).transform, r, c)
        _lat, lon = lat_lon(rasterio.crs.CRS.from_wkt(info_j.crs), "moon", xj, yj)
        ci = round((lon % 360.0) - 0.5)
        assert v_i[r, ci] == v_j[r, c]
    assert main(["info", str(lbl_jp2)]) == 0


def test_sun_azimuth_from_the_3_oclock_convention():
    from hdabench.loaders.product import sun_azimuth_from_north

    assert sun_azimuth_from_north(90.0, None, north_up=True) == 180.0  # 6 o'clock on a north-up map: south
    assert sun_azimuth_from_north(0.0, None, north_up=True) == 90.0  # 3 o'clock: east
    assert sun_azimuth_from_north(10.0, 100.0, north_up=False) == 270.0  # north at 100 deg in the image
    assert sun_azimuth_from_north(10.0, None, north_up=False) is None  # raw image, north unknown
    assert sun_azimuth_from_north(None, 100.0, north_up=True) is None
