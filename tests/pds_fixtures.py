"""Faithful generated fixtures of products ../shared/realdata lacks, written at test time.

Each writer follows the label layout of the real product family (keywords, objects,
units, pointer styles) with a small array, and returns the path a user would pass to
hdabench plus the array it stored, so tests compare what the loaders read against it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from affine import Affine

MARS_R_M = 3396190.0
MOON_R_M = 1737400.0
# the float32 HiRISE/ISIS "null" written as MISSING_CONSTANT = 16#FF7FFFFB#
HIRISE_NULL = float(np.frombuffer(bytes.fromhex("fbff7fff"), "<f4")[0])


_ATTACHED_HEAD = """PDS_VERSION_ID = PDS3
RECORD_TYPE = FIXED_LENGTH
RECORD_BYTES = {rb}
FILE_RECORDS = @FILE_RECORDS@
LABEL_RECORDS = @LABEL_RECORDS@
^IMAGE = @IMAGE_RECORD@
"""


def _attached(label: str, record_bytes: int, data: bytes) -> bytes:
    """An attached PDS3 label (the keywords after the record layout) padded to whole
    records, behind the layout keywords with their record counts filled in."""
    label = _ATTACHED_HEAD.format(rb=record_bytes) + label
    n_label = (len(label.encode()) + 40) // record_bytes + 1  # room for the numbers filled in
    n_data = len(data) // record_bytes
    for key, value in (("LABEL_RECORDS", n_label), ("IMAGE_RECORD", n_label + 1),
                       ("FILE_RECORDS", n_label + n_data)):  # fmt: skip
        label = label.replace(f"@{key}@", str(value))
    body = label.encode().ljust(n_label * record_bytes, b" ")
    return body + data


def hirise_dteec(
    folder: Path,
    lines: int = 40,
    samples: int = 32,
    west: bool = False,
    center_lon: float = 326.85,
    center_lat: float = -28.8,
) -> tuple[Path, np.ndarray]:
    """HiRISE DTEEC-style DTM: attached PDS3 label, PC_REAL heights (m) about the Mars
    areoid, MISSING_CONSTANT = 16#FF7FFFFB# on the no-data border, equirectangular, 1 m,
    at 28.8 S. ``center_lat`` is the projection's standard parallel (true scale there;
    real DTEECs put it at or near the site)."""
    rng = np.random.default_rng(3)
    z = (-1500.0 + np.cumsum(rng.normal(0, 0.2, (lines, samples)), axis=1)).astype("<f4")
    z[:, :3] = HIRISE_NULL  # the ragged no-data edge of a stereo DTM
    rb = samples * 4
    label = f"""DATA_SET_ID = "MRO-M-HIRISE-5-DTM-V1.0"
PRODUCT_ID = "DTEEC_002118_1510_003442_1510_A01"
INSTRUMENT_HOST_NAME = "MARS RECONNAISSANCE ORBITER"
INSTRUMENT_ID = "HIRISE"
TARGET_NAME = MARS
OBJECT = IMAGE_MAP_PROJECTION
  MAP_PROJECTION_TYPE = "EQUIRECTANGULAR"
  PROJECTION_LATITUDE_TYPE = PLANETOCENTRIC
  A_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  B_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  C_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  COORDINATE_SYSTEM_NAME = PLANETOCENTRIC
  POSITIVE_LONGITUDE_DIRECTION = {"WEST" if west else "EAST"}
  CENTER_LATITUDE = {center_lat} <DEG>
  CENTER_LONGITUDE = {center_lon} <DEG>
  LINE_FIRST_PIXEL = 1
  LINE_LAST_PIXEL = {lines}
  SAMPLE_FIRST_PIXEL = 1
  SAMPLE_LAST_PIXEL = {samples}
  MAP_PROJECTION_ROTATION = 0.0 <DEG>
  MAP_SCALE = 1.0 <METERS/PIXEL>
  LINE_PROJECTION_OFFSET = -1708000.0 <PIXEL>
  SAMPLE_PROJECTION_OFFSET = -2000.0 <PIXEL>
  EASTERNMOST_LONGITUDE = {center_lon + 0.05} <DEG>
  WESTERNMOST_LONGITUDE = {center_lon + 0.03} <DEG>
END_OBJECT = IMAGE_MAP_PROJECTION
OBJECT = IMAGE
  LINES = {lines}
  LINE_SAMPLES = {samples}
  BANDS = 1
  OFFSET = 0.0
  SCALING_FACTOR = 1.0
  SAMPLE_BITS = 32
  SAMPLE_TYPE = PC_REAL
  MISSING_CONSTANT = 16#FF7FFFFB#
END_OBJECT = IMAGE
END
"""
    path = folder / ("DTEEC_WEST.IMG" if west else "DTEEC_002118_1510_003442_1510_A01.IMG")
    path.write_bytes(_attached(label, rb, z.tobytes()))
    return path, np.where(z == HIRISE_NULL, np.nan, z).astype(np.float64)


_JP2INFO = '  ^DESCRIPTION = "JP2INFO.TXT"\n'  # HiRISE's pointer to the JP2 description


def _compressed_file(name: str, lines: int, samples: int, extra: str = "") -> str:
    """The COMPRESSED_FILE object of a PDS3 JPEG 2000 product's detached label, and the head
    of its UNCOMPRESSED_FILE object (up to ^IMAGE), for 16-bit samples (HiRISE RDR, LOLA)."""
    return f"""OBJECT = COMPRESSED_FILE
  FILE_NAME = "{name}.JP2"
  RECORD_TYPE = UNDEFINED
  ENCODING_TYPE = "JP2"
  ENCODING_TYPE_VERSION_NAME = "ISO/IEC15444-1:2004"
  INTERCHANGE_FORMAT = BINARY
  UNCOMPRESSED_FILE_NAME = "{name}.IMG"
  REQUIRED_STORAGE_BYTES = {lines * samples * 2} <BYTES>
{extra}END_OBJECT = COMPRESSED_FILE
OBJECT = UNCOMPRESSED_FILE
  FILE_NAME = "{name}.IMG"
  RECORD_TYPE = FIXED_LENGTH
  RECORD_BYTES = {samples * 2}
  FILE_RECORDS = {lines}
  ^IMAGE = "{name}.IMG"
"""


def hirise_rdr_jp2(folder: Path, lines: int = 64, samples: int = 48) -> tuple[Path, Path, np.ndarray]:
    """HiRISE RDR: a JPEG 2000 image plus a detached PDS3 label whose COMPRESSED_FILE /
    UNCOMPRESSED_FILE objects hold SCALING_FACTOR and OFFSET (DN -> I/F) and CORE_NULL = 0.

    Returns (label, jp2, I/F array with NaN at CORE_NULL)."""
    yy, xx = np.mgrid[0:lines, 0:samples]
    dn = (3 + (2 * yy + 5 * xx + 40 * np.sin(xx / 5.0) * np.cos(yy / 7.0)) % 1000).astype(np.uint16)
    dn[-2:, :] = 0  # null lines
    crs = (
        'PROJCS["EQUIRECTANGULAR MARS",GEOGCS["GCS_MARS",DATUM["D_MARS",SPHEROID["MARS",'
        f'{MARS_R_M},0]],PRIMEM["Reference_Meridian",0],UNIT["degree",0.0174532925199433]],'
        'PROJECTION["Equirectangular"],PARAMETER["standard_parallel_1",0],'
        'PARAMETER["central_meridian",180],PARAMETER["false_easting",0],'
        'PARAMETER["false_northing",0],UNIT["metre",1]]'
    )
    jp2 = folder / "ESP_011491_1760_RED.JP2"
    with rasterio.open(
        jp2, "w", driver="JP2OpenJPEG", width=samples, height=lines, count=1, dtype="uint16",
        crs=crs, transform=Affine(0.25, 0, 1000.0, 0, -0.25, 2000.0), QUALITY=100, REVERSIBLE="YES",
    ) as dst:  # fmt: skip
        dst.write(dn, 1)
    label = f"""PDS_VERSION_ID = PDS3
FILE_NAME = "ESP_011491_1760_RED.IMG"
RECORD_TYPE = FIXED_LENGTH
RECORD_BYTES = {samples * 2}
FILE_RECORDS = {lines}
DATA_SET_ID = "MRO-M-HIRISE-3-RDR-V1.1"
PRODUCT_ID = "ESP_011491_1760_RED"
INSTRUMENT_HOST_NAME = "MARS RECONNAISSANCE ORBITER"
INSTRUMENT_ID = "HIRISE"
TARGET_NAME = MARS
INCIDENCE_ANGLE = 62.5 <DEG>
EMISSION_ANGLE = 1.5 <DEG>
PHASE_ANGLE = 61.8 <DEG>
SUB_SOLAR_AZIMUTH = 201.25 <DEG>
{_compressed_file("ESP_011491_1760_RED", lines, samples, _JP2INFO)}  OBJECT = IMAGE
    LINES = {lines}
    LINE_SAMPLES = {samples}
    BANDS = 1
    SAMPLE_TYPE = MSB_UNSIGNED_INTEGER
    SAMPLE_BITS = 16
    SAMPLE_BIT_MASK = 2#0000001111111111#
    SCALING_FACTOR = 2.0e-4
    OFFSET = 0.01
    CORE_NULL = 0
    CORE_LOW_REPR_SATURATION = 1
    CORE_LOW_INSTR_SATURATION = 2
    CORE_HIGH_REPR_SATURATION = 1023
    CORE_HIGH_INSTR_SATURATION = 1022
  END_OBJECT = IMAGE
END_OBJECT = UNCOMPRESSED_FILE
OBJECT = IMAGE_MAP_PROJECTION
  MAP_PROJECTION_TYPE = "EQUIRECTANGULAR"
  A_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  B_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  C_AXIS_RADIUS = {MARS_R_M / 1000} <KM>
  POSITIVE_LONGITUDE_DIRECTION = EAST
  CENTER_LATITUDE = 0.0 <DEG>
  CENTER_LONGITUDE = 180.0 <DEG>
  MAP_SCALE = 0.25 <METERS/PIXEL>
  LINE_PROJECTION_OFFSET = 8000.0 <PIXEL>
  SAMPLE_PROJECTION_OFFSET = -4000.0 <PIXEL>
END_OBJECT = IMAGE_MAP_PROJECTION
END
"""
    lbl = folder / "ESP_011491_1760_RED.LBL"
    lbl.write_text(label)
    iof = np.where(dn == 0, np.nan, dn * 2.0e-4 + 0.01)
    return lbl, jp2, iof


def hirise_edr_suffix(folder: Path, lines: int = 12, samples: int = 40) -> tuple[Path, np.ndarray]:
    """HiRISE-EDR-style image lines: LINE_PREFIX_BYTES of line header and buffer pixels and
    LINE_SUFFIX_BYTES of dark reference pixels around MSB 16-bit image samples; attached
    label with ^IMAGE in records."""
    pre, suf = 6, 8
    dn = ((np.arange(lines * samples).reshape(lines, samples) * 13) % 4000 + 100).astype(">u2")
    rb = pre + samples * 2 + suf
    rows = b"".join(b"\xaa" * pre + dn[i].tobytes() + b"\x55" * suf for i in range(lines))
    label = f"""DATA_SET_ID = "MRO-M-HIRISE-2-EDR-V1.0"
PRODUCT_ID = "PSP_001330_2015_RED5_0"
INSTRUMENT_ID = "HIRISE"
TARGET_NAME = MARS
OBJECT = IMAGE
  LINES = {lines}
  LINE_SAMPLES = {samples}
  LINE_PREFIX_BYTES = {pre}
  LINE_SUFFIX_BYTES = {suf}
  SAMPLE_TYPE = MSB_UNSIGNED_INTEGER
  SAMPLE_BITS = 16
END_OBJECT = IMAGE
END
"""
    path = folder / "PSP_001330_2015_RED5_0.IMG"
    path.write_bytes(_attached(label, rb, rows))
    return path, dn.astype(np.float64)


def lroc_nac_dtm_geotiff(folder: Path, size: int = 48) -> tuple[Path, np.ndarray]:
    """LROC NAC DTM as released (``NAC_DTM_*.TIF``): GeoTIFF float32 heights (m) above the
    1737.4 km sphere, equirectangular Moon CRS, 2 m posts, no-data -3.4028226550889045e38."""
    rng = np.random.default_rng(5)
    z = (-2300.0 + np.cumsum(np.cumsum(rng.normal(0, 0.01, (size, size)), 0), 1)).astype(np.float32)
    z[-5:, -5:] = HIRISE_NULL
    crs = (
        'PROJCS["EQUIRECTANGULAR MOON",GEOGCS["GCS_MOON",DATUM["D_MOON",SPHEROID["MOON_localRadius",'
        f'{MOON_R_M},0]],PRIMEM["Reference_Meridian",0],UNIT["degree",0.0174532925199433]],'
        'PROJECTION["Equirectangular"],PARAMETER["standard_parallel_1",0.67],'
        'PARAMETER["central_meridian",23.47],PARAMETER["false_easting",0],'
        'PARAMETER["false_northing",0],UNIT["metre",1]]'
    )
    path = folder / "NAC_DTM_APOLLO11.TIF"
    with rasterio.open(
        path, "w", driver="GTiff", width=size, height=size, count=1, dtype="float32", crs=crs,
        transform=Affine(2.0, 0, -48.0, 0, -2.0, 20350.0), nodata=HIRISE_NULL,
    ) as dst:  # fmt: skip
        dst.write(z, 1)
    return path, np.where(z == HIRISE_NULL, np.nan, z).astype(np.float64)


def _lola_dn(ppd: int) -> np.ndarray:
    """LDEM_<ppd> DNs on the 0-360 E grid: a smooth global height field (DN x 0.5 m)."""
    yy, xx = np.mgrid[0 : 180 * ppd, 0 : 360 * ppd]
    return (8000 * np.sin(np.radians(xx / ppd)) * np.cos(np.radians(yy / ppd - 90)) ** 2).astype("<i2")


def _lola_ids(name: str) -> str:
    """The identification keywords of a LOLA LDEM label."""
    return f"""DATA_SET_ID = "LRO-L-LOLA-4-GDR-V1.0"
PRODUCT_ID = "{name}"
INSTRUMENT_HOST_NAME = "LUNAR RECONNAISSANCE ORBITER"
INSTRUMENT_NAME = "LUNAR ORBITER LASER ALTIMETER"
INSTRUMENT_ID = "LOLA"
TARGET_NAME = MOON
"""


def _lola_image(lines: int, samples: int, indent: str) -> str:
    """The IMAGE object of a LOLA LDEM label (heights as DN x 0.5 above the radius OFFSET)."""
    body = f"""OBJECT = IMAGE
  NAME = HEIGHT
  LINES = {lines}
  LINE_SAMPLES = {samples}
  SAMPLE_TYPE = LSB_INTEGER
  SAMPLE_BITS = 16
  UNIT = METER
  SCALING_FACTOR = 0.5
  OFFSET = 1737400.
  DESCRIPTION = "Each sample represents height relative to a reference radius (OFFSET) and is
    generated using preliminary LOLA data."
END_OBJECT = IMAGE"""
    return "".join(f"{indent}{line}\n" for line in body.splitlines())


def lola_ldem(folder: Path, ppd: int = 1) -> tuple[Path, np.ndarray]:
    """LOLA LDEM_<ppd> (LRO-L-LOLA-4-GDR-V1.0): detached PDS3 label, LSB_INTEGER DN with
    SCALING_FACTOR 0.5 and OFFSET 1737400 (the lunar radius), simple cylindrical 0-360 E.

    Returns (label, heights in metres = DN x 0.5)."""
    lines, samples = 180 * ppd, 360 * ppd
    dn = _lola_dn(ppd)
    name = f"LDEM_{ppd}"
    dn.tofile(folder / f"{name}.IMG")
    km_per_px = 2 * np.pi * MOON_R_M / 1000 / 360 / ppd
    label = f"""PDS_VERSION_ID = "PDS3"
RECORD_TYPE = FIXED_LENGTH
RECORD_BYTES = {samples * 2}
FILE_RECORDS = {lines}
^IMAGE = "{name}.IMG"
{_lola_ids(name)}{_lola_image(lines, samples, "")}OBJECT = IMAGE_MAP_PROJECTION
  MAP_PROJECTION_TYPE = "SIMPLE CYLINDRICAL"
  A_AXIS_RADIUS = 1737.4 <KM>
  B_AXIS_RADIUS = 1737.4 <KM>
  C_AXIS_RADIUS = 1737.4 <KM>
  FIRST_STANDARD_PARALLEL = 'N/A'
  SECOND_STANDARD_PARALLEL = 'N/A'
  POSITIVE_LONGITUDE_DIRECTION = "EAST"
  CENTER_LATITUDE = 0.0 <DEG>
  CENTER_LONGITUDE = 180.0 <DEG>
  REFERENCE_LATITUDE = 'N/A'
  REFERENCE_LONGITUDE = 'N/A'
  LINE_FIRST_PIXEL = 1
  LINE_LAST_PIXEL = {lines}
  SAMPLE_FIRST_PIXEL = 1
  SAMPLE_LAST_PIXEL = {samples}
  MAP_PROJECTION_ROTATION = 0.0
  MAP_RESOLUTION = {ppd} <PIX/DEG>
  MAP_SCALE = {km_per_px:.8f} <KM/PIXEL>
  MAXIMUM_LATITUDE = 90 <DEG>
  MINIMUM_LATITUDE = -90 <DEG>
  LINE_PROJECTION_OFFSET = {lines / 2 - 0.5} <PIXEL>
  SAMPLE_PROJECTION_OFFSET = {samples / 2 - 0.5} <PIXEL>
  EASTERNMOST_LONGITUDE = 360 <DEG>
  WESTERNMOST_LONGITUDE = 0 <DEG>
END_OBJECT = IMAGE_MAP_PROJECTION
END
"""
    lbl = folder / f"{name}.LBL"
    lbl.write_text(label)
    return lbl, dn.astype(np.float64) * 0.5


def lola_ldem_jp2(folder: Path, ppd: int = 1) -> tuple[Path, np.ndarray]:
    """LOLA LDEM_<ppd> distributed as JPEG 2000 with a detached PDS3 label (``^COMPRESSED_FILE``
    pointing at the ``.JP2``, the ``UNCOMPRESSED_FILE`` / ``IMAGE`` object carrying
    SCALING_FACTOR = 0.5 and OFFSET = 1737400, the lunar radius), in the -180..180 E
    longitude domain (centre longitude 0) where the ``.IMG`` form of :func:`lola_ldem` is
    0..360 E: its columns are those of the ``.IMG`` rolled by 180 deg.

    Returns (label, heights in metres = DN x 0.5, on this product's columns)."""
    lines, samples = 180 * ppd, 360 * ppd
    dn = np.roll(_lola_dn(ppd), -180 * ppd, axis=1)  # column 0 is 180 W instead of 0 E
    name = f"LDEM_{ppd}_JP2"
    r = MOON_R_M
    crs = (
        'PROJCS["SIMPLE CYLINDRICAL MOON",GEOGCS["GCS_MOON",DATUM["D_MOON",SPHEROID["MOON",'
        f'{r},0]],PRIMEM["Reference_Meridian",0],UNIT["degree",0.0174532925199433]],'
        'PROJECTION["Equirectangular"],PARAMETER["standard_parallel_1",0],'
        'PARAMETER["central_meridian",0],PARAMETER["false_easting",0],'
        'PARAMETER["false_northing",0],UNIT["metre",1]]'
    )
    px = 2 * np.pi * r / 360 / ppd
    with rasterio.open(
        folder / f"{name}.JP2", "w", driver="JP2OpenJPEG", width=samples, height=lines, count=1,
        dtype="int16", crs=crs, transform=Affine(px, 0, -np.pi * r, 0, -px, np.pi * r / 2),
        QUALITY=100, REVERSIBLE="YES",
    ) as dst:  # fmt: skip
        dst.write(dn, 1)
    image = _lola_image(lines, samples, "  ")
    label = f"""PDS_VERSION_ID = "PDS3"
RECORD_TYPE = UNDEFINED
{_lola_ids(name)}{_compressed_file(name, lines, samples)}{image}END_OBJECT = UNCOMPRESSED_FILE
OBJECT = IMAGE_MAP_PROJECTION
  MAP_PROJECTION_TYPE = "SIMPLE CYLINDRICAL"
  A_AXIS_RADIUS = 1737.4 <KM>
  B_AXIS_RADIUS = 1737.4 <KM>
  C_AXIS_RADIUS = 1737.4 <KM>
  POSITIVE_LONGITUDE_DIRECTION = "EAST"
  CENTER_LATITUDE = 0.0 <DEG>
  CENTER_LONGITUDE = 0.0 <DEG>
  MAP_RESOLUTION = {ppd} <PIX/DEG>
  MAP_SCALE = {px / 1000:.8f} <KM/PIXEL>
  MAXIMUM_LATITUDE = 90 <DEG>
  MINIMUM_LATITUDE = -90 <DEG>
  LINE_PROJECTION_OFFSET = {lines / 2 - 0.5} <PIXEL>
  SAMPLE_PROJECTION_OFFSET = {samples / 2 - 0.5} <PIXEL>
  EASTERNMOST_LONGITUDE = 180 <DEG>
  WESTERNMOST_LONGITUDE = -180 <DEG>
END_OBJECT = IMAGE_MAP_PROJECTION
END
"""
    lbl = folder / f"{name}.LBL"
    lbl.write_text(label)
    return lbl, dn.astype(np.float64) * 0.5
