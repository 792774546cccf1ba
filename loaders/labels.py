"""Label parsing for what GDAL does not expose: PDS3 and ISIS3 (pvl) and PDS4 (XML).

Each parser returns a flat dict of the metadata hdabench uses, with ``None`` where the
label does not say: product_id, mission, instrument, target, map_scale_m, projection,
incidence_deg, emission_deg, phase_deg, subsolar_azimuth_deg and north_azimuth_deg (both as
the label gives them: PDS3 and ISIS measure these clockwise from the image's 3 o'clock
direction, see :func:`hdabench.loaders.product.sun_azimuth_from_north`), and for ISIS3 cubes the
pixel ``base``/``multiplier`` and the groups present.
"""

from __future__ import annotations

import re
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pvl
import pvl.decoder

from hdabench.loaders.label_meta import LabelMeta
from hdabench.loaders.label_values import finite, group, metres, number, pair, text
from hdabench.loaders.pds3_layout import PDS3_SAMPLE_TYPES as PDS3_SAMPLE_TYPES  # 0.1's home of these names
from hdabench.loaders.pds3_layout import check_pds3_layout as check_pds3_layout
from hdabench.loaders.pds3_layout import pds3_image_location as pds3_image_location
from hdabench.loaders.pds4 import PDS4_NS as PDS4_NS  # 0.1's home of these names
from hdabench.loaders.pds4 import parse_pds4 as parse_pds4
from hdabench.util.errors import InputError


def sniff(path: Path) -> str:
    """The label family of a file from its first bytes: PDS3, ISIS3, PDS4 or raster."""
    try:
        with path.open("rb") as f:  # the first bytes only: never the whole product
            head = f.read(2048)
    except OSError as err:
        raise InputError(f"{path}: cannot read ({err.strerror})") from None
    text = head.decode("latin-1", errors="replace").lstrip()
    if text.startswith("PDS_VERSION_ID") or "PDS_VERSION_ID" in text[:200]:
        return "PDS3"
    if text.startswith("Object = IsisCube") or text.startswith("Object = Label"):
        return "ISIS3"
    if text.startswith("<?xml") or text.startswith("<Product"):
        return "PDS4"
    return "raster"


MAX_LABEL_BYTES = 4 << 20  # an attached label longer than this is not a label
_END = re.compile(rb"^[ \t]*END[ \t]*\r?$", re.IGNORECASE | re.MULTILINE)


def label_text(path: Path, limit: int = MAX_LABEL_BYTES) -> str:
    """The PVL label of a file: its text up to and including the first ``END`` line.

    Only the label is read (at most ``limit`` bytes), never the image data after it:
    pvl's own file reader decodes a whole attached-label product character by
    character (0.1 s for a 300 KB cube, minutes for a large one).
    """
    try:
        with path.open("rb") as f:
            head = f.read(limit + 1)
    except OSError as err:
        raise InputError(f"{path}: cannot read ({err.strerror})") from None
    m = _END.search(head, 0, limit)
    if m is not None:
        return head[: m.end()].decode("latin-1")
    if len(head) <= limit:  # a short detached label may end without an END line
        return head.decode("latin-1")
    raise InputError(f"{path}: no END line in the first {limit} bytes: not a PVL label (or a truncated one)")


_DATEISH = re.compile(r"\d[-:]\d")


class _Decoder(pvl.decoder.OmniDecoder):
    """pvl's permissive decoder, but date/time parsing (strptime with a dozen formats,
    then dateutil) is only tried on values that can be one: digits around ``-`` or ``:``.
    Every other value of a label went through it (half of a cube's parse time)."""

    def decode_datetime(self, value: str) -> Any:
        if not _DATEISH.search(value):
            raise ValueError(f"{value!r} is not a date or time")
        return super().decode_datetime(value)


PARSE_LIMIT_S = 5  # a label that pvl cannot parse in this time is refused


class _ParseTimeout(BaseException):  # not an Exception: pvl's own handlers must not catch it
    pass


@contextmanager
def _time_limit(seconds: int) -> Iterator[None]:
    """Raise :class:`_ParseTimeout` after ``seconds`` (SIGALRM; in the main thread only,
    elsewhere no limit)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "SIGALRM"):
        yield
        return

    def ring(signum: int, frame: object) -> None:
        raise _ParseTimeout()

    old = signal.signal(signal.SIGALRM, ring)
    left = signal.alarm(seconds)  # an outer alarm (a caller's own limit) is restored after
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        if left:
            signal.alarm(left)


_STATEMENT_START = re.compile(r"^[ \t]*=", re.MULTILINE)


def _pvl_load(path: Path) -> pvl.PVLModule:
    text = label_text(path)
    m = _STATEMENT_START.search(text)
    if m is not None and text.count('"', 0, m.start()) % 2 == 0:
        line = text.count("\n", 0, m.start()) + 1
        raise InputError(f"{path}: label line {line} starts with '=' (no keyword): not valid PVL")
    try:
        with _time_limit(PARSE_LIMIT_S):
            return pvl.loads(text, decoder=_Decoder())
    except _ParseTimeout:
        raise InputError(
            f"{path}: the label could not be parsed in {PARSE_LIMIT_S} s: not valid PVL"
        ) from None
    except Exception as err:  # pvl raises many types on garbage; its message may quote the whole label
        msg = " ".join(str(err).split())
        raise InputError(f"{path}: label is not valid PVL ({type(err).__name__}: {msg[:160]})") from None


def parse_pds3(path: Path) -> LabelMeta:
    """PDS3 label (attached, or a detached .LBL)."""
    lab = _pvl_load(path)
    compressed = group(lab, "COMPRESSED_FILE", path)
    uncompressed = group(lab, "UNCOMPRESSED_FILE", path)
    # a COMPRESSED_FILE product (HiRISE RDR JP2) describes its image inside UNCOMPRESSED_FILE
    image = group(lab, "IMAGE", path) or group(uncompressed, "IMAGE", path)
    proj = group(lab, "IMAGE_MAP_PROJECTION", path)
    meta: LabelMeta = {
        "format": "PDS3",
        "product_id": text(lab.get("PRODUCT_ID")),
        "data_set_id": text(lab.get("DATA_SET_ID")),
        "mission": text(lab.get("MISSION_NAME")) or text(lab.get("INSTRUMENT_HOST_NAME")),
        "instrument": text(lab.get("INSTRUMENT_ID")) or text(lab.get("INSTRUMENT_NAME")),
        "target": text(lab.get("TARGET_NAME")),
        "projection": text(proj.get("MAP_PROJECTION_TYPE")),
        "map_scale_m": metres(proj.get("MAP_SCALE")),
        "incidence_deg": number(lab.get("INCIDENCE_ANGLE")),
        "emission_deg": number(lab.get("EMISSION_ANGLE")),
        "phase_deg": number(lab.get("PHASE_ANGLE")),
        "subsolar_azimuth_deg": number(lab.get("SUB_SOLAR_AZIMUTH")) or number(lab.get("SOLAR_AZIMUTH")),
        "north_azimuth_deg": number(lab.get("NORTH_AZIMUTH")),
        "scaling_factor": number(image.get("SCALING_FACTOR")),
        "offset": number(image.get("OFFSET")),
        "missing_constant": number(image.get("MISSING_CONSTANT")),
        "file_records": number(lab.get("FILE_RECORDS")),
        "record_bytes": number(lab.get("RECORD_BYTES")),
        "lines": number(image.get("LINES")),
        "line_samples": number(image.get("LINE_SAMPLES")),
        "bands_label": number(image.get("BANDS")) or 1.0,
        "sample_type": text(image.get("SAMPLE_TYPE")),
        "sample_bits": number(image.get("SAMPLE_BITS")),
        "line_prefix_bytes": number(image.get("LINE_PREFIX_BYTES")) or 0.0,
        "line_suffix_bytes": number(image.get("LINE_SUFFIX_BYTES")) or 0.0,
        "image_pointer": lab.get("^IMAGE"),
        "core_null": number(image.get("CORE_NULL")),
        "compressed_file": text(compressed.get("FILE_NAME")),
        "compressed_encoding": text(compressed.get("ENCODING_TYPE")),
        "lon_direction": _lon_direction(text(proj.get("POSITIVE_LONGITUDE_DIRECTION"))),
        "center_lon_deg": number(proj.get("CENTER_LONGITUDE")),
        "lon_range_deg": pair(proj.get("WESTERNMOST_LONGITUDE"), proj.get("EASTERNMOST_LONGITUDE")),
    }
    return finite(meta, path, _PDS3_KEYWORDS)


_PDS3_KEYWORDS = {
    "map_scale_m": "MAP_SCALE", "incidence_deg": "INCIDENCE_ANGLE", "emission_deg": "EMISSION_ANGLE",
    "phase_deg": "PHASE_ANGLE", "subsolar_azimuth_deg": "SUB_SOLAR_AZIMUTH",
    "north_azimuth_deg": "NORTH_AZIMUTH", "scaling_factor": "SCALING_FACTOR", "offset": "OFFSET",
    "missing_constant": "MISSING_CONSTANT",
    "file_records": "FILE_RECORDS", "record_bytes": "RECORD_BYTES", "lines": "LINES",
    "line_samples": "LINE_SAMPLES", "bands_label": "BANDS", "sample_bits": "SAMPLE_BITS",
    "line_prefix_bytes": "LINE_PREFIX_BYTES", "line_suffix_bytes": "LINE_SUFFIX_BYTES",
    "core_null": "CORE_NULL",
    "center_lon_deg": "CENTER_LONGITUDE", "lon_range_deg": "WESTERNMOST/EASTERNMOST_LONGITUDE",
}  # fmt: skip
_ISIS3_KEYWORDS = {
    "map_scale_m": "PixelResolution", "incidence_deg": "IncidenceAngle", "emission_deg": "EmissionAngle",
    "phase_deg": "PhaseAngle", "subsolar_azimuth_deg": "SubSolarAzimuth", "north_azimuth_deg": "NorthAzimuth",
    "base": "Base", "multiplier": "Multiplier", "center_lon_deg": "CenterLongitude",
    "lon_range_deg": "MinimumLongitude/MaximumLongitude",
}  # fmt: skip


def _lon_direction(v: str | None) -> str | None:
    """'east' or 'west' from PDS3 POSITIVE_LONGITUDE_DIRECTION or ISIS LongitudeDirection."""
    if v is None:
        return None
    u = v.strip().upper()
    return "west" if "WEST" in u else "east" if "EAST" in u else None


def parse_isis3(path: Path) -> LabelMeta:
    """ISIS3 cube label."""
    lab = _pvl_load(path)
    cube = group(lab, "IsisCube", path)
    if not cube:
        raise InputError(f"{path}: ISIS label without an IsisCube object")
    pixels = group(group(cube, "Core", path), "Pixels", path)
    inst = group(cube, "Instrument", path)
    mapping = group(cube, "Mapping", path)
    meta: LabelMeta = {
        "format": "ISIS3",
        "product_id": text(group(cube, "Archive", path).get("ProductId")),
        "mission": text(inst.get("SpacecraftName")),
        "instrument": text(inst.get("InstrumentId")),
        "target": text(inst.get("TargetName")) or text(mapping.get("TargetName")),
        "projection": text(mapping.get("ProjectionName")),
        "map_scale_m": number(mapping.get("PixelResolution")),
        "incidence_deg": number(inst.get("IncidenceAngle")),
        "emission_deg": number(inst.get("EmissionAngle")),
        "phase_deg": number(inst.get("PhaseAngle")),
        "subsolar_azimuth_deg": number(inst.get("SubSolarAzimuth")),
        "north_azimuth_deg": number(inst.get("NorthAzimuth")),
        "pixel_type": text(pixels.get("Type")),
        "base": number(pixels.get("Base"), 0.0),
        "multiplier": number(pixels.get("Multiplier"), 1.0),
        "groups": [str(k) for k, _ in cube.items()],
        "lon_direction": _lon_direction(text(mapping.get("LongitudeDirection"))),
        "lon_domain": text(mapping.get("LongitudeDomain")),
        "center_lon_deg": number(mapping.get("CenterLongitude")),
        "lon_range_deg": pair(mapping.get("MinimumLongitude"), mapping.get("MaximumLongitude")),
    }
    return finite(meta, path, _ISIS3_KEYWORDS)
