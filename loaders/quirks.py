"""Mission quirks: small documented functions, each naming the products it affects.

Every quirk takes the label metadata and the rasterio dataset facts (:class:`RasterFacts`)
and returns a corrected :class:`Physical` description, or None when it does not apply.
They run in table order; each one that applies is recorded in the product's info.
A :class:`Physical` says how stored values become physical ones, which extra value is
no-data, whether the CRS GDAL reports must be replaced, and whether the pixels must be
read through an explicit raw layout (:class:`RawLayout`) because GDAL misreads them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hdabench.loaders.label_meta import LabelMeta
from hdabench.loaders.pds3_layout import pds3_image_location
from hdabench.model.crs import BODIES


@dataclass(frozen=True)
class RasterFacts:
    """What GDAL reports about the product (band 1)."""

    driver: str
    scale: float
    offset: float
    nodata: float | None
    size_bytes: int
    crs_wkt: str | None = None
    path: Path | None = None  # the file GDAL opened (the label for detached products)


@dataclass(frozen=True)
class RawLayout:
    """Explicit byte layout of a one-band raw image (for a GDAL VRTRawRasterBand)."""

    data_file: Path
    image_offset: int
    pixel_offset: int
    line_offset: int
    gdal_type: str
    byte_order: str  # "LSB" or "MSB"


@dataclass(frozen=True)
class Physical:
    """value = DN x scale + offset - reference; ``nodata`` is an extra no-data DN."""

    scale: float
    offset: float
    reference_m: float = 0.0
    note: str = ""
    nodata: float | None = None
    crs_wkt: str | None = None
    raw: RawLayout | None = None


Quirk = Callable[[dict[str, Any], RasterFacts, Physical], Physical | None]


def radius_offset_is_reference(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """LOLA LDEM/GDR, LROC WAC GLD100, ULCN2005, MOLA radius cubes (ISIS3 and PDS3, as
    ``.IMG`` with an attached or detached label, or as ``.JP2`` with a detached label).

    These store DN x scale + radius; GDAL reports the radius (e.g. 1737400 m) as the band
    offset (for a ``COMPRESSED_FILE`` product it is the label's OFFSET, which
    :func:`compressed_file_scaling` brings in first), so applying it naively gives
    planetary radii, not heights. When the offset is within 50 km of a body radius it is
    the reference: height = DN x scale.
    """
    for body in BODIES.values():
        if phys.offset and abs(phys.offset - body.radius_m) < 50_000:
            return replace(
                phys, reference_m=phys.offset, note=f"offset {phys.offset:g} m is the {body.name} radius"
            )
    return None


def truncated_file_records(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """LROC NAC/WAC EDR crops (e.g. M114145549LE cut to 10 lines): FILE_RECORDS no longer
    matches the file. The data are read by LINES x LINE_SAMPLES (GDAL), so nothing
    changes; the mismatch is recorded rather than rejected. (A COMPRESSED_FILE label's
    FILE_RECORDS describes the uncompressed file, so it is not compared.)"""
    fr, rb = meta.get("file_records"), meta.get("record_bytes")
    if meta.get("format") != "PDS3" or not (fr and rb) or meta.get("compressed_file"):
        return None
    loc = pds3_image_location(meta, facts.path) if facts.path is not None else None
    data_file = loc[0] if loc is not None else facts.path
    size = data_file.stat().st_size if data_file is not None and data_file.exists() else facts.size_bytes
    if fr * rb > size:
        return replace(phys, note=f"label FILE_RECORDS x RECORD_BYTES = {fr * rb:.0f} B > file {size} B")
    return None


def compressed_file_scaling(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """HiRISE RDR JP2 products (``*_RED.JP2``/``*_COLOR.JP2`` with a detached ``.LBL``) and
    other PDS3 ``COMPRESSED_FILE`` products.

    The label's ``UNCOMPRESSED_FILE``/``IMAGE`` object gives SCALING_FACTOR and OFFSET
    (DN -> I/F for HiRISE) and CORE_NULL; GDAL (3.10) opens the JP2 through the label but
    reports scale 1, offset 0 and no no-data, so the values would be raw DN. The label's
    numbers are applied when GDAL reports none of its own.
    """
    if not meta.get("compressed_file") or (facts.scale != 1.0 or facts.offset != 0.0):
        return None
    scale, offset = meta.get("scaling_factor"), meta.get("offset")
    null = meta.get("core_null")
    if scale is None and offset is None and null is None:
        return None
    return replace(
        phys,
        scale=scale if scale is not None else phys.scale,
        offset=offset if offset is not None else phys.offset,
        nodata=null if facts.nodata is None else phys.nodata,
        note=f"label SCALING_FACTOR {scale}, OFFSET {offset}, CORE_NULL {null} (GDAL dropped them)",
    )


_GDAL_TYPES = {
    ("INTEGER", 8): "Byte", ("UNSIGNED_INTEGER", 8): "Byte", ("INTEGER", 16): "Int16",
    ("UNSIGNED_INTEGER", 16): "UInt16", ("INTEGER", 32): "Int32", ("UNSIGNED_INTEGER", 32): "UInt32",
    ("REAL", 32): "Float32", ("REAL", 64): "Float64",
}  # fmt: skip


def line_suffix_bytes(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """PDS3 images with LINE_SUFFIX_BYTES (HiRISE EDRs, whose lines end in buffer and dark
    reference pixels; Viking/Mariner-era EDRs with line trailers).

    GDAL's PDS driver (3.10) skips LINE_PREFIX_BYTES but ignores LINE_SUFFIX_BYTES, so
    every line after the first is read from the wrong place (a silent wrong array). The
    pixels are read instead through an explicit raw layout: image offset from ^IMAGE,
    line stride = prefix + samples x bytes + suffix.
    """
    suffix = meta.get("line_suffix_bytes") or 0
    if meta.get("format") != "PDS3" or suffix <= 0 or facts.path is None:
        return None
    stype = (meta.get("sample_type") or "").upper()
    bits = int(meta.get("sample_bits") or 0)
    kind = next((k for k in ("UNSIGNED_INTEGER", "INTEGER", "REAL") if stype.endswith(k)), None)
    gtype = _GDAL_TYPES.get((kind or "", bits))
    if gtype is None or (meta.get("bands_label") or 1) != 1:
        return None  # check_pds3_layout refuses unknown types; multi-band suffix layouts are rare
    loc = pds3_image_location(meta, facts.path)
    if loc is None:
        return None
    data_file, start = loc
    if stype.startswith("VAX") and kind == "REAL":
        return None  # VAX floats are not IEEE; no raw layout reads them
    msb = stype.startswith(("MSB", "SUN", "MAC", "IEEE")) or stype in ("INTEGER", "UNSIGNED_INTEGER", "REAL")
    size = bits // 8
    prefix = int(meta.get("line_prefix_bytes") or 0)
    stride = prefix + int(meta["line_samples"]) * size + int(suffix)
    raw = RawLayout(data_file, start + prefix, size, stride, gtype, "MSB" if msb else "LSB")
    note = f"line stride {stride} B = {prefix} prefix + data + {suffix:.0f} suffix"
    return replace(phys, raw=raw, note=note)


_MERIDIAN = re.compile(r'(PARAMETER\["(?:central_meridian|longitude_of_center)",)([-+\d.eE]+)')


def west_positive_longitude(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """PDS3 products with POSITIVE_LONGITUDE_DIRECTION = WEST (Viking MDIM 2.x, older USGS
    Mars mosaics and MOLA products, Clementine) and ISIS3 cubes with LongitudeDirection =
    PositiveWest.

    Their CENTER_LONGITUDE is a west longitude; GDAL (3.10, PDS and ISIS3 drivers) writes
    it into the CRS as an east one, so the map is placed at the mirror-image meridian.
    Map x still grows eastward in these products (ISIS Equirectangular::SetGround negates
    the longitude difference for PositiveWest), so only the meridian is corrected:
    east = -west.
    """
    if meta.get("lon_direction") != "west" or not facts.crs_wkt or phys.crs_wkt:
        return None
    m = _MERIDIAN.search(facts.crs_wkt)
    if m is None:
        return None
    west = float(m.group(2))
    east = ((-west + 180.0) % 360.0) - 180.0
    wkt = _MERIDIAN.sub(lambda k: f"{k.group(1)}{east!r}", facts.crs_wkt)
    return replace(phys, crs_wkt=wkt, note=f"central meridian {west:g} W = {east:g} E")


def longitude_domain_360(meta: LabelMeta, facts: RasterFacts, phys: Physical) -> Physical | None:
    """Products whose labels count longitude 0-360 (LOLA LDEM/GDR, LROC WAC GLD100, ISIS
    LongitudeDomain = 360 cubes, HiRISE and CTX labels with EASTERNMOST_LONGITUDE > 180).

    The map geometry is unaffected (PROJ treats 330 E and -30 E alike), but longitudes
    from the label and from other products in the -180-180 domain differ by 360. hdabench
    reports every longitude (``center_lon_deg`` in info and scene provenance) east-positive
    in (-180, 180]; this records that the label's numbers are in the other domain.
    """
    lons = [meta.get("center_lon_deg"), *(meta.get("lon_range_deg") or ())]
    if meta.get("lon_domain") == "360" or any(v is not None and v > 180.0 for v in lons):
        return replace(phys, note="label longitudes are 0-360; reported in (-180, 180]")
    return None


# order matters: compressed-file-scaling brings in the label's OFFSET, which radius-offset
# must then see (a LOLA LDEM .JP2 + .LBL stores the lunar radius there, exactly as the .IMG)
QUIRKS: tuple[tuple[str, Quirk], ...] = (
    ("compressed-file-scaling", compressed_file_scaling),
    ("radius-offset", radius_offset_is_reference),
    ("truncated-file-records", truncated_file_records),
    ("line-suffix-bytes", line_suffix_bytes),
    ("west-positive-longitude", west_positive_longitude),
    ("longitude-domain-360", longitude_domain_360),
)


def apply_quirks(meta: LabelMeta, facts: RasterFacts) -> tuple[Physical, list[str]]:
    """Run the quirk table; return the physical mapping and the quirks that applied."""
    phys = Physical(scale=facts.scale, offset=facts.offset)
    applied = []
    for name, fn in QUIRKS:
        out = fn(meta, facts, phys)
        if out is not None:
            phys = out
            applied.append(f"{name}: {out.note}" if out.note else name)
    return phys, applied


def raw_vrt(raw: RawLayout, width: int, height: int, crs_wkt: str | None, transform: tuple[float, ...] | None,
            nodata: float | None) -> str:  # fmt: skip
    """A GDAL VRT (XML text) reading one band through ``raw``; rasterio opens it directly."""
    from xml.sax.saxutils import escape

    srs = f"<SRS>{escape(crs_wkt)}</SRS>" if crs_wkt else ""
    gt = f"<GeoTransform>{', '.join(repr(float(v)) for v in transform)}</GeoTransform>" if transform else ""
    nd = f"<NoDataValue>{nodata!r}</NoDataValue>" if nodata is not None else ""
    return (
        f'<VRTDataset rasterXSize="{width}" rasterYSize="{height}">{srs}{gt}'
        f'<VRTRasterBand dataType="{raw.gdal_type}" band="1" subClass="VRTRawRasterBand">{nd}'
        f'<SourceFilename relativeToVRT="0">{escape(str(raw.data_file.resolve()))}</SourceFilename>'
        f"<ImageOffset>{raw.image_offset}</ImageOffset><PixelOffset>{raw.pixel_offset}</PixelOffset>"
        f"<LineOffset>{raw.line_offset}</LineOffset><ByteOrder>{raw.byte_order}</ByteOrder>"
        "</VRTRasterBand></VRTDataset>"
    )
