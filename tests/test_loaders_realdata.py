"""Every real product in ../shared/realdata through the loaders (read-only)."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import REALDATA

from hdabench.cli import main
from hdabench.loaders.product import inspect
from hdabench.util.errors import InputError

needs_realdata = pytest.mark.skipif(
    not REALDATA.is_dir(), reason="../shared/realdata is not present in this clone"
)
SUB = "isis3/"

# file: kind, shape, dtype, body, projected CRS?, physical range (lo, hi) with tolerance, nodata fraction
EXPECTED = {
    "isis2pds/ldem_4_reduced.cub": ("dem", (240, 480), "int16", "moon", True, (-7811.0, 9141.0), 0.0),
    "lrowacphomap/WAC_GLD100_V1.0_GLOBAL_with_LOLA_30M_POLE.16bit.reduced.cub":
        ("dem", (426, 853), "int16", "moon", True, (-8421.5, 9845.0), 0.0),
    "demprep/ulcn2005_lpo_downsampled.cub":
        ("dem", (219, 437), "int16", "moon", True, (-8595.0, 7913.0), 0.005),
    "hidtmgen/dtm/Ares4_Marth_Crater_3557E_126N_ngate_03_lowres.cub":
        ("dem", (23, 8), "float32", "mars", True, (-1884.17, -1324.12), 0.413),
    "CSMCamera/mola_compressed_prep.cub": ("dem", (11, 21), "int16", "mars", True, (-22342.0, 9728.0), 0.091),
    "lronac/nacl.img": ("image", (10, 5064), "uint8", "moon", False, (10.0, 78.0), 0.0),
    "lrowac2isis/wac0000a1c4_cropped.img":
        ("image", (100, 704), "uint8", "moon", False, (10.0, 255.0), 0.131),
    "lronacpho/M143947267L.cal.echo.crop.cub":
        ("image", (400, 400), "float32", "moon", False, (0.017, 0.260), 0.0),
    "kaguyatc2isis/TC1S2B0_01_00811N526E0443_mini.lbl":
        ("image", (3, 1744), "int16", "moon", False, (118 * 0.013, 1305 * 0.013), 0.0),
    "hidtmgen/ortho/PSP_002118_1510_1m_o_forPDS_cropped.cub":
        ("image", (50, 50), "uint8", "mars", True, (83.0, 149.0), 0.11),
    "tgoCassis/tgocassis2isis/MY36_015782_024_0_PAN_cropped.xml":
        ("image", (3, 500), "float32", "mars", True, (0.275, 0.288), 0.231),
}  # fmt: skip


@needs_realdata
@pytest.mark.parametrize("rel", list(EXPECTED))
def test_real_product(rel):
    kind, shape, dtype, body, projected, (lo, hi), nodata = EXPECTED[rel]
    info = inspect(REALDATA / SUB / rel)
    assert (info.kind, info.shape, info.dtype, info.body) == (kind, shape, dtype, body)
    assert (info.crs is not None) == projected
    assert info.min == pytest.approx(lo, abs=0.01 * max(1.0, abs(lo)))
    assert info.max == pytest.approx(hi, abs=0.01 * max(1.0, abs(hi)))
    assert info.nodata_fraction == pytest.approx(nodata, abs=0.002)
    if kind == "dem":  # heights, not radii: within the body's plausible relief
        assert -30_000 < info.min < info.max < 30_000


@needs_realdata
def test_metadata_from_labels():
    nac = inspect(REALDATA / SUB / "lronac/nacl.img")
    assert nac.product_id == "M114145549LE" and nac.instrument == "LROC" and nac.target == "MOON"
    assert any("truncated-file-records" in q for q in nac.quirks)
    tc = inspect(
        REALDATA / SUB / "kaguyatc2isis/TC1S2B0_01_00811N526E0443_mini.img"
    )  # data file: via its .lbl
    assert tc.incidence_deg == pytest.approx(78.595) and tc.phase_deg == pytest.approx(83.644)
    lola = inspect(REALDATA / SUB / "isis2pds/ldem_4_reduced.cub")
    assert lola.reference_m == 1737400.0 and any("radius-offset" in q for q in lola.quirks)
    assert lola.gsd_m == pytest.approx(22742.52)
    # global 0-360 map centred on 180 E: the centre is reported in (-180, 180]
    assert any(q.startswith("longitude-domain-360") for q in lola.quirks)
    assert lola.center_lon_deg == pytest.approx(180.0) and lola.center_lat_deg == pytest.approx(0.0, abs=1e-9)
    ulcn = inspect(REALDATA / SUB / "demprep/ulcn2005_lpo_downsampled.cub")
    assert -180 < ulcn.center_lon_deg <= 180 and -90 <= ulcn.center_lat_deg <= 90
    cas = inspect(REALDATA / SUB / "tgoCassis/tgocassis2isis/MY36_015782_024_0_PAN_cropped.xml")
    assert cas.instrument == "CaSSIS" and cas.gsd_m == pytest.approx(4.0)
    # PDS4 geom/cart dictionaries: angles, map scale, azimuths from 3 o'clock (north at 270)
    assert (cas.incidence_deg, cas.emission_deg) == (pytest.approx(25.4284257), pytest.approx(8.0711133))
    assert cas.projection == "Equirectangular" and cas.phase_deg == pytest.approx(25.3758687)
    # 10:11 local true solar time: the morning sun stands in the east
    assert cas.sun_azimuth_deg == pytest.approx(359.379344 - 270.0)


@needs_realdata
def test_malformed_cassis_label_names_the_namespace(capsys):
    bad = REALDATA / SUB / "tgoCassis/CAS-MCO-2016-11-26T22.50.27.381-BLU-03005-B1.xml"
    with pytest.raises(InputError, match="namespace"):
        inspect(bad)
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "http://pds.nasa.gov/pds4/pds/v1" in err and len(err.strip().splitlines()) == 1


@needs_realdata
def test_info_json(capsys):
    assert main(["info", str(REALDATA / SUB / "isis2pds/ldem_4_reduced.cub"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("kind", "shape", "bands", "body", "gsd_m", "min", "max", "nodata_fraction", "product_id"):
        assert key in d
    assert d["kind"] == "dem" and d["shape"] == [240, 480]


@needs_realdata
def test_truncated_cube_and_garbage_label(tmp_path):
    src = REALDATA / SUB / "lronacpho/M143947267L.cal.echo.crop.cub"
    cut = tmp_path / "cut.cub"
    shutil.copyfile(src, cut)
    with open(cut, "r+b") as f:
        f.truncate(src.stat().st_size // 2)
    with pytest.raises(InputError, match=r"cut\.cub"):
        inspect(cut)
    junk = tmp_path / "junk.lbl"
    junk.write_bytes(b"PDS_VERSION_ID = PDS3\n\x00\xff garbage = = =\n")
    with pytest.raises(InputError, match=r"junk\.lbl"):
        inspect(junk)


def _pds3(tmp_path, name, lines=64, samples=64, stype="PC_REAL", ptr=1, data="x.img"):
    (tmp_path / name).write_text(
        "PDS_VERSION_ID = PDS3\nRECORD_TYPE = UNDEFINED\n"
        f'^IMAGE = ("{data}", {ptr} <BYTES>)\nPRODUCT_ID = "TEST_DTM_1"\nTARGET_NAME = MOON\n'
        f"OBJECT = IMAGE\n  LINES = {lines}\n  LINE_SAMPLES = {samples}\n  SAMPLE_TYPE = {stype}\n"
        "  SAMPLE_BITS = 32\n  MISSING_CONSTANT = -3.4028227E+38\nEND_OBJECT = IMAGE\nEND\n"
    )
    return tmp_path / name


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({}, None),
        ({"stype": "IEEE_REAL"}, "byte order"),  # label says big-endian, data are little-endian
        ({"lines": 1_000_000, "samples": 1_000_000}, "needs 4000000000000 bytes"),
        ({"ptr": 10_000_000}, "pointer past the end"),
        ({"stype": "WEIRD_REAL"}, "SAMPLE_TYPE"),
        ({"data": "nothere.img"}, "missing"),
    ],
)
def test_generated_pds3_detached_bad_input(tmp_path, kwargs, needle):
    import numpy as np

    (np.arange(64 * 64, dtype="<f4").reshape(64, 64) * 0.01).tofile(tmp_path / "x.img")
    label = _pds3(tmp_path, "p.lbl", **kwargs)
    if needle is None:
        info = inspect(label)
        assert info.kind == "dem" and info.max == pytest.approx(40.95, abs=1e-3)
        shutil.copyfile(label, tmp_path / "x.lbl")
        assert inspect(tmp_path / "x.img").shape == (64, 64)  # the data file opens through its .lbl
    else:
        with pytest.raises(InputError, match=needle) as err:
            inspect(label)
        assert "p.lbl" in str(err.value)
