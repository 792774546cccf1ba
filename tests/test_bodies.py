"""Truth and ingest on every body's CRS (issue 21): UTM zones on the Earth, lunar polar
stereographic and equirectangular maps, a Mars equirectangular map, each a tilted plane
whose slope is computed by hand; the body a product is on comes from its CRS and a
mismatch with ``--body`` is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio
from affine import Affine
from conftest import write_dem
from rasterio.crs import CRS

from hdabench.io.scene_io import read_scene
from hdabench.loaders.ingest import ingest
from hdabench.loaders.truth_file import truth_file
from hdabench.model.crs import body_of_crs
from hdabench.model.landers import get_lander
from hdabench.util.errors import InputError

MOON_R, MARS_R = 1737400.0, 3396190.0
A, B = 0.10, -0.05  # dz/dx and dz/dy of the plane, in map metres (x east, y north)


def _eqc(radius: float, lat_ts: float) -> CRS:
    return CRS.from_proj4(f"+proj=eqc +lat_ts={lat_ts} +lat_0=0 +lon_0=0 +R={radius} +units=m +no_defs")


# name, CRS, map origin (upper-left x, y), body, east scale of the map at the site (true m per map m)
PRODUCTS = {
    "utm-north": (CRS.from_epsg(32633), (400000.0, 5000000.0), "earth", 1.0),
    "utm-south": (CRS.from_epsg(32733), (500000.0, 7000000.0), "earth", 1.0),
    "utm-equator": (CRS.from_epsg(32601), (500000.0, 0.0), "earth", 1.0),
    "moon-polar-stereographic": (
        CRS.from_proj4(f"+proj=stere +lat_0=-90 +lon_0=0 +k=1 +R={MOON_R} +units=m +no_defs"),
        (3000.0, 5000.0), "moon", 1.0,
    ),
    "moon-eqc-0": (_eqc(MOON_R, 0.0), (0.0, 0.0), "moon", 1.0),
    "moon-eqc-60": (_eqc(MOON_R, 60.0), (0.0, MOON_R * math.radians(60.0)), "moon", 1.0),
    "mars-eqc-0": (_eqc(MARS_R, 0.0), (1000.0, 2000.0), "mars", 1.0),
}  # fmt: skip


def _plane(tmp_path, name: str, n: int = 256, gsd: float = 0.1):  # type: ignore[no-untyped-def]
    crs, (x0, y0), _, _ = PRODUCTS[name]
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    z = A * (xx * gsd) - B * (yy * gsd)  # rows run south: y = y0 - row * gsd
    return write_dem(tmp_path / f"{name}.tif", z, gsd, crs, Affine(gsd, 0, x0, 0, -gsd, y0))


def _slope_deg(a: float, b: float) -> float:
    return math.degrees(math.atan(math.hypot(a, b)))


@pytest.mark.parametrize("name", list(PRODUCTS))
def test_truth_on_a_tilted_plane_in_every_crs(tmp_path, name):
    dem = _plane(tmp_path, name)
    crs, _, body, _ = PRODUCTS[name]
    assert body_of_crs(crs) == body
    out = tmp_path / "t.tif"
    s = truth_file(dem, out, get_lander("nova-c"), "plane")
    assert s.n_valid > 0
    with rasterio.open(out) as t:
        slope, valid = t.read(1), t.read(4) == 1
    # the map's own scale (UTM: 0.9996 .. 1.0004) changes the slope by < 0.005 deg
    np.testing.assert_allclose(slope[valid], _slope_deg(A, B), atol=5e-3)


def test_a_body_mismatch_is_refused_and_an_equirectangular_map_off_its_parallel_too(tmp_path):
    dem = _plane(tmp_path, "utm-north")
    msg = r"--body moon, but the product's CRS is on the earth \(EPSG:32633\)"
    with pytest.raises(InputError, match=msg):
        truth_file(dem, tmp_path / "t.tif", get_lander("nova-c"), "plane", body="moon")
    truth_file(dem, tmp_path / "t.tif", get_lander("nova-c"), "plane", body="earth")
    # a lunar equirectangular map true at the equator, used at 60 deg N: a map metre east is 0.5 m
    crs = _eqc(MOON_R, 0.0)
    off = write_dem(
        tmp_path / "off.tif", np.zeros((128, 128)), 0.1, crs, Affine(0.1, 0, 0, 0, -0.1, MOON_R * math.pi / 3)
    )
    with pytest.raises(InputError, match=r"scale is off by 50\.0%"):
        truth_file(off, tmp_path / "o.tif", get_lander("nova-c"), "plane")


@pytest.mark.parametrize(
    "name, lat_ts",
    [("utm-north", None), ("utm-south", None), ("moon-polar-stereographic", None), ("moon-eqc-0", None),
     ("mars-eqc-0", None), ("moon-eqc-60", 0.0)],
)  # fmt: skip
def test_ingest_on_a_tilted_plane_in_every_crs(tmp_path, name, lat_ts):
    """Ingest makes scenes of the right body whose truth slope is the plane's; at 60 deg on a
    map true at the equator, the tiles are warped to true scale, where one map metre east is
    cos(60) = 0.5 ground metres, so the slope east doubles."""
    crs, (x0, y0), body, _ = PRODUCTS[name]
    east = 1.0
    if lat_ts is not None:
        radius = MARS_R if body == "mars" else MOON_R
        crs = _eqc(radius, lat_ts)
        east = math.cos(math.radians(60.0)) / math.cos(math.radians(lat_ts))
    n, gsd = 256, 0.1
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float64)
    dem = write_dem(
        tmp_path / "p.tif", A * xx * gsd - B * yy * gsd, gsd, crs, Affine(gsd, 0, x0, 0, -gsd, y0)
    )
    logs: list[str] = []
    rep = ingest([dem], tmp_path / "S", tile=128, sun_elevation_deg=30, log=logs.append, lander="nova-c",
                 definition="plane")  # fmt: skip
    assert rep.scenes
    law = "lambert" if body == "earth" else "lunar-lambert"
    assert any(f"on the {body} with {law} photometry" in m for m in logs)
    scene = read_scene(tmp_path / "S" / "scenes" / rep.scenes[0])
    assert scene.body == body
    assert scene.provenance.params["photometry"] == law
    valid = scene.truth.valid
    assert valid.sum() > 100
    np.testing.assert_allclose(scene.truth.slope_deg[valid], _slope_deg(A / east, B), atol=0.02)


def test_ingest_refuses_a_body_its_product_is_not_on(tmp_path):
    dem = _plane(tmp_path, "mars-eqc-0")
    with pytest.raises(InputError, match=r"--body moon, but the product's CRS is on the mars"):
        ingest([dem], tmp_path / "S", tile=128, log=lambda m: None, body="moon")
    assert not (tmp_path / "S").exists()
    with pytest.raises(InputError, match="no terrain class is for the earth"):
        ingest([_plane(tmp_path, "utm-north")], tmp_path / "E", tile=128, target_gsd_m=0.05,
               augment="rocky-mare", log=lambda m: None)  # fmt: skip


def test_info_names_a_crs_whose_wkt_names_are_unknown(tmp_path, capsys):
    """A Mercator on the Mars sphere written from a PROJ string: its WKT says "unknown"."""
    from hdabench.cli import main

    crs = CRS.from_proj4(f"+proj=merc +lon_0=0 +k=1 +x_0=0 +y_0=0 +R={MARS_R} +units=m +no_defs")
    dem = write_dem(tmp_path / "merc.tif", np.zeros((64, 64)), 10.0, crs, Affine(10.0, 0, 0, 0, -10.0, 0))
    assert main(["info", str(dem)]) == 0
    out = capsys.readouterr().out
    assert "body mars, CRS Mercator (variant A) on a sphere of radius 3396190 m" in out
    assert main(["info", str(_plane(tmp_path, "utm-north"))]) == 0
    assert "body earth, CRS WGS 84 / UTM zone 33N (EPSG:32633)" in capsys.readouterr().out
