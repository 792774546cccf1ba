"""``hdabench ingest --target-gsd --augment``: resampling real DEMs to a finer grid and adding
the sub-resolution craters and rocks, recorded as labels; real-product fixtures ingested."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from affine import Affine
from conftest import write_dem
from pds_fixtures import hirise_dteec, hirise_rdr_jp2

from hdabench.cli import main
from hdabench.io.scene_io import read_scene
from hdabench.loaders.ingest import ingest
from hdabench.loaders.ingest_plan import terrain_class
from hdabench.loaders.product import inspect
from hdabench.synth.augment import augment_dem, augment_ranges
from hdabench.synth.craters import CraterPopulation
from hdabench.synth.rocks import cumulative_number
from hdabench.synth.terrain import TerrainClass
from hdabench.util.errors import InputError

SLOPE_DEG = 4.0


def _plane_dem(tmp_path, n=64, gsd=1.0):
    yy, xx = np.mgrid[0:n, 0:n] * gsd
    z = (np.tan(np.radians(SLOPE_DEG)) * (0.6 * xx + 0.8 * yy)).astype(np.float32)  # downhill azimuth fixed
    # an origin away from (0, 0): GDAL drops a geotransform equal to the (flipped) identity
    return write_dem(tmp_path / "plane.tif", z, gsd=gsd, transform=Affine(gsd, 0, 500.0, 0, -gsd, 800.0))


def _scenes(folder):
    meta = json.loads((folder / "suite.json").read_text())
    return meta, [read_scene(folder / "scenes" / e["id"]) for e in meta["scenes"]]


def test_augment_ranges_follow_the_source_resolution():
    tc = terrain_class("rocky-mare")
    r = augment_ranges(tc, 1.0, 0.1)  # 1 m posts resolve ~5 m features
    assert r.crater_d_m == (0.5, 5.0) and r.rock_d_m == pytest.approx((0.15, 2.0))
    assert augment_ranges(tc, 0.2, 0.1).crater_d_m == (0.5, 1.0)
    assert augment_ranges(tc, 10.0, 1.0).rock_d_m == (1.5, 2.0)
    with pytest.raises(InputError, match="finer"):
        augment_ranges(tc, 1.0, 2.0)
    with pytest.raises(InputError, match="did you mean 'rocky-mare'"):
        terrain_class("rocky-mar")


def test_augmented_rock_count_matches_golombek_rapp_and_rocks_are_in_the_dem():
    no_craters = CraterPopulation(0.0, 0.0, 0.5, 40.0)
    tc = TerrainClass("rocks-only", 0.0, 0.8, no_craters, rock_k=0.05)
    flat = np.zeros((600, 600), np.float32)
    flat[:20, :20] = np.nan
    ter, rng_ = augment_dem(flat, 0.1, 1.0, tc, np.random.default_rng(11))
    lo, hi = rng_.rock_d_m
    expected = 60.0 * 60.0 * float(cumulative_number(lo, 0.05) - cumulative_number(hi, 0.05))
    n = len(ter.rocks.x)
    assert abs(n - expected) < 5 * math.sqrt(expected)  # Poisson count of the published SFD
    assert len(ter.craters.x) == 0 and np.isnan(ter.dem_m[:20, :20]).all()
    assert np.all((ter.rocks.diameter_m >= lo) & (ter.rocks.diameter_m < hi))
    big = ter.rocks.diameter_m > 0.6
    r, c = ter.rocks.y[big].astype(int), ter.rocks.x[big].astype(int)
    inside = (r >= 20) | (c >= 20)
    z = ter.dem_m[r[inside], c[inside]]
    assert np.all(z >= 0.8 * ter.rocks.size_m[big][inside])  # each big rock stands at its label


def test_target_gsd_resamples_and_augment_adds_labelled_hazards(tmp_path):
    dem = _plane_dem(tmp_path)
    base = tmp_path / "plain"
    rep = ingest([dem], base, tile=128, target_gsd_m=0.25, log=lambda m: None)
    meta, scenes = _scenes(base)
    assert len(rep.scenes) == 2 * 2 and meta["target_gsd_m"] == 0.25  # 64 m at 0.25 m = 256 px
    s = scenes[-1]
    assert s.gsd_m == 0.25 and s.truth.dem_m.shape == (128, 128)
    assert s.provenance.params["window"] == [32, 32, 32, 32]  # in source posts
    valid = s.truth.valid
    np.testing.assert_allclose(s.truth.slope_deg[valid], SLOPE_DEG, atol=0.05)  # a plane stays a plane
    assert s.truth.safe[valid].all() and len(s.rocks.x) == 0

    aug = tmp_path / "aug"
    ingest([dem], aug, tile=128, target_gsd_m=0.25, augment="rocky-mare", seed=3, log=lambda m: None)
    meta, scenes = _scenes(aug)
    assert meta["augment"] == "rocky-mare" and meta["seed"] == 3
    n_rocks = sum(len(x.rocks.x) for x in scenes)
    n_craters = sum(len(x.craters.x) for x in scenes)
    assert n_rocks > 0 and n_craters > 0
    for x in scenes:
        p = x.provenance.params["augment"]
        assert p["n_rocks"] == len(x.rocks.x) and p["crater_d_m"] == [0.5, 5.0]
    safe_plain = np.mean([x.truth.safe.mean() for x in _scenes(base)[1]])
    safe_aug = np.mean([x.truth.safe.mean() for x in scenes])
    assert safe_aug < safe_plain  # the added hazards show in the truth
    # the same seed gives the same suite; another seed another one
    again = tmp_path / "again"
    ingest([dem], again, tile=128, target_gsd_m=0.25, augment="rocky-mare", seed=3, log=lambda m: None)
    other = tmp_path / "other"
    ingest([dem], other, tile=128, target_gsd_m=0.25, augment="rocky-mare", seed=4, log=lambda m: None)
    sha = [json.loads((f / "suite.json").read_text())["sha256"] for f in (aug, again, other)]
    assert sha[0] == sha[1] != sha[2]


def test_augment_cli_and_bad_input(tmp_path, capsys):
    dem = _plane_dem(tmp_path)
    out = tmp_path / "s"
    args = ["ingest", str(dem), "--tile", "128", "--target-gsd", "0.5", "--augment", "rocky-mare"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    assert json.loads((out / "suite.json").read_text())["augment"] == "rocky-mare"
    coarse = ["--target-gsd", "2", "--augment", "rocky-mare", "--out", str(tmp_path / "t")]
    assert main(["ingest", str(dem), "--tile", "32", *coarse]) == 2
    assert "finer" in capsys.readouterr().err
    assert main(["ingest", str(dem), "--target-gsd", "0.5", "--augment", "lava", "--out", str(out)]) == 2
    assert "unknown terrain class 'lava'" in capsys.readouterr().err


def test_hirise_dteec_ingested_with_position_and_sources(tmp_path):
    path, z = hirise_dteec(tmp_path, lines=64, samples=48)
    rep = ingest([path], tmp_path / "s", tile=32, log=lambda m: None)
    s = read_scene(tmp_path / "s" / "scenes" / rep.scenes[0])
    info = inspect(path)
    assert s.body == "mars" and s.gsd_m == 1.0
    assert set(s.provenance.params["source_sha256"]) == {path.name}
    assert s.provenance.sources[0] == "DTEEC_002118_1510_003442_1510_A01"
    lat, lon = s.provenance.params["center_lat_deg"], s.provenance.params["center_lon_deg"]
    assert abs(lat - info.center_lat_deg) < 0.01 and abs(lon - info.center_lon_deg) < 0.01
    np.testing.assert_allclose(s.truth.dem_m, z[:32, :32], equal_nan=True)


def test_hirise_jp2_as_ortho_image(tmp_path):
    lbl, jp2, iof = hirise_rdr_jp2(tmp_path, lines=128, samples=96)
    info = inspect(lbl)
    import rasterio
    from rasterio.crs import CRS

    with rasterio.open(lbl) as src:
        t = src.transform
    # a DEM on the same ground at 2x the image pixel, in the image's CRS
    dem = write_dem(tmp_path / "dem.tif", np.zeros((64, 48), np.float32), crs=CRS.from_wkt(info.crs),
                    transform=t @ Affine.scale(2.0))  # fmt: skip
    rep = ingest([dem], tmp_path / "s", image=jp2, tile=64, sun_elevation_deg=30, log=lambda m: None)
    s = read_scene(tmp_path / "s" / "scenes" / rep.scenes[0])
    assert s.image.shape == (64, 48)
    ref = iof[:-2].reshape(63, 2, 48, 2).mean(axis=(1, 3))  # block means of the valid lines
    got = s.image[:63]
    assert np.corrcoef(got[1:-1, 1:-1].ravel(), ref[1:-1, 1:-1].ravel())[0, 1] > 0.99
    assert np.all(s.image[63] <= 0.05)  # the CORE_NULL lines are no data, not dark ground
    # the image's illumination is the truth's: azimuth from its label, elevation as asked
    assert s.sun.azimuth_deg == pytest.approx(291.25) and s.sun.incidence_deg == pytest.approx(60.0)
    assert s.provenance.params["sun_source"] == {"elevation": "option", "azimuth": "image label"}
    rep = ingest([dem], tmp_path / "t", image=jp2, tile=64, log=lambda m: None)
    s = read_scene(tmp_path / "t" / "scenes" / rep.scenes[0])
    assert s.sun.incidence_deg == pytest.approx(62.5)  # INCIDENCE_ANGLE of the image label


EQC_MOON = (
    'PROJCS["EQUIRECTANGULAR MOON",GEOGCS["GCS_MOON",DATUM["D_MOON",SPHEROID["MOON",1737400,0]],'
    'PRIMEM["Reference_Meridian",0],UNIT["degree",0.0174532925199433]],PROJECTION["Equirectangular"],'
    'PARAMETER["standard_parallel_1",0],PARAMETER["central_meridian",0],PARAMETER["false_easting",0],'
    'PARAMETER["false_northing",0],UNIT["metre",1]]'
)


def test_distorted_projection_is_warped_to_true_scale(tmp_path):
    """An equirectangular map true at the equator, used at 60 N: one pixel spans 0.5 m east-west
    on the ground for 1 m nominal. A plane of 4 deg in true metres must come out at 4 deg."""
    from rasterio.crs import CRS
    from rasterio.warp import transform

    from hdabench.model.crs import local_metric_crs

    crs = CRS.from_wkt(EQC_MOON)
    n, y0 = 160, 1737400.0 * math.radians(60.0)
    t = rasterio_affine(1.0, y0)
    cols, rows = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    xs, ys = t @ (cols.ravel(), rows.ravel())
    lon0, lat0 = transform(crs, CRS.from_user_input("IAU_2015:30100"), [n / 2.0], [y0 - n / 2.0])
    e, nn = transform(crs, local_metric_crs("moon", lat0[0], lon0[0]), xs, ys)  # true ground metres
    z = (np.tan(np.radians(SLOPE_DEG)) * (0.6 * np.asarray(e) + 0.8 * np.asarray(nn))).reshape(n, n)
    dem = write_dem(tmp_path / "eqc60.tif", z.astype(np.float32), crs=crs, transform=t)
    out = tmp_path / "s"
    rep = ingest([dem], out, tile=64, definition="plane", log=lambda m: None)
    _, scenes = _scenes(out)
    s = scenes[0]
    assert s.provenance.params["tiling"] == "warp" and s.gsd_m == pytest.approx(0.5, rel=1e-3)
    assert len(rep.scenes) == 2 * 4  # 160 m north-south but 80 m east-west on the ground
    for x in scenes:
        v = x.truth.valid
        assert v.mean() > 0.5
        np.testing.assert_allclose(x.truth.slope_deg[v], SLOPE_DEG, atol=0.05)
        assert abs(x.provenance.params["center_lat_deg"] - 60.0) < 0.01
    # the nominal grid would have got the slope wrong: east-west gradients halved (3.4 deg)
    naive = np.degrees(np.arctan(np.tan(np.radians(SLOPE_DEG)) * math.hypot(0.6 * 0.5, 0.8)))
    assert abs(naive - SLOPE_DEG) > 0.5


def rasterio_affine(gsd, top):
    from affine import Affine

    return Affine(gsd, 0, 0, 0, -gsd, top)


def _eqc60_dem(tmp_path, n=160):
    from rasterio.crs import CRS

    z = np.zeros((n, n), np.float32)
    return write_dem(tmp_path / "eqc60.tif", z, crs=CRS.from_wkt(EQC_MOON),
                     transform=rasterio_affine(1.0, 1737400.0 * math.radians(60.0)))  # fmt: skip


def test_bbox_limits_the_ingest_to_a_lat_lon_box(tmp_path):
    dem = _eqc60_dem(tmp_path)
    info = inspect(dem)
    lat, lon = info.center_lat_deg, info.center_lon_deg
    half = math.degrees(20.0 / 1737400.0)  # ~20 m north-south
    box = (lon - 2 * half, lat - half, lon + 2 * half, lat + half)  # 40 x 40 m on the ground
    rep = ingest([dem], tmp_path / "s", tile=32, definition="plane", bbox=box, log=lambda m: None)
    _, scenes = _scenes(tmp_path / "s")
    assert 0 < len(rep.scenes) < 8
    for s in scenes:
        p = s.provenance.params
        assert box[1] <= p["center_lat_deg"] <= box[3] and box[0] <= p["center_lon_deg"] <= box[2]
    with pytest.raises(InputError, match="does not overlap"):
        ingest([dem], tmp_path / "t", tile=32, bbox=(lon + 10, lat, lon + 11, lat + 1), log=lambda m: None)
    with pytest.raises(InputError, match="W < E"):
        ingest([dem], tmp_path / "t", tile=32, bbox=(lon, lat, lon - 1, lat + 1), log=lambda m: None)


def test_too_many_tiles_and_same_named_products(tmp_path):
    dem = _plane_dem(tmp_path)
    with pytest.raises(InputError, match=r"more than 10000; choose a region with --bbox"):
        ingest([dem], tmp_path / "s", tile=32, target_gsd_m=0.005, log=lambda m: None)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a, b = _plane_dem(tmp_path / "a"), _plane_dem(tmp_path / "b")
    rep = ingest([a, b], tmp_path / "two", tile=64, definition="plane", log=lambda m: None)
    assert len(rep.scenes) == len(set(rep.scenes)) == 2


def test_mars_dtm_is_augmented_with_mars_classes_only(tmp_path):
    path, _ = hirise_dteec(tmp_path, lines=64, samples=64)
    out = tmp_path / "s"
    rep = ingest([path], out, tile=128, target_gsd_m=0.25, augment="mars-rocky", seed=1, log=lambda m: None)
    _, scenes = _scenes(out)
    assert scenes and sum(len(s.rocks.x) for s in scenes) > 0 and rep.scenes
    assert all(
        s.body == "mars" and s.provenance.params["augment"]["terrain_class"] == "mars-rocky" for s in scenes
    )
    with pytest.raises(
        InputError, match="is for the moon, the product is on mars; choose one of mars-plains"
    ):
        ingest([path], tmp_path / "t", tile=128, target_gsd_m=0.25, augment="rocky-mare", log=lambda m: None)
