"""Label parsing for what GDAL does not expose: PDS3 and ISIS3 (pvl) and PDS4 (XML).

Each parser returns a flat dict of the metadata hdabench uses, with ``None`` where the
label does not say: product_id, mission, instrument, target, map_scale_m, projection,
incidence_deg, emission_deg, phase_deg, subsolar_azimuth_deg and north_azimuth_deg (both as
the label gives them: PDS3 and ISIS measure these clockwise from the image's 3 o'clock
direction, see :func:`hdabench.loaders.product.sun_azimuth_from_north`), and for ISIS3 cubes the
pixel ``base``/``multiplier`` and the groups present.
"""

from __future__ import annotations

import math
import re
import signal
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pvl
import pvl.decoder

from hdabench.util.errors import InputError

PDS4_NS = "http://pds.nasa.gov/pds4/pds/v1"


def _num(v: Any, default: float | None = None) -> float | None:
    """A label number as float; ``default`` where absent or not a number (NaN and inf pass,
    for :func:`_finite` to refuse with the keyword's name)."""
    if v is None:
        return default
    value = getattr(v, "value", v)
    if isinstance(value, bool):
        return default
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return default


def _metres(v: Any) -> float | None:
    """A PDS3 length (Quantity with units such as <METERS/PIXEL> or <KM/PIXEL>) in metres."""
    x = _num(v)
    if x is None:
        return None
    units = str(getattr(v, "units", "")).upper()
    return x * 1000.0 if units.startswith("KM") else x


def _group(parent: Any, key: str, path: Path) -> Mapping[str, Any]:
    """A group or object of a label (empty where absent); a scalar in its place is refused."""
    v = parent.get(key) if isinstance(parent, Mapping) else None
    if v is None:
        return {}
    if not isinstance(v, Mapping):
        raise InputError(f"{path}: label keyword {key} is {_short(v)}, where a group or object is expected")
    return v


def _short(v: Any, n: int = 60) -> str:
    text = repr(getattr(v, "value", v))
    return text if len(text) <= n else text[:n] + "..."


def _finite(meta: dict[str, Any], path: Path, keywords: dict[str, str]) -> dict[str, Any]:
    """Refuse a label whose numbers hdabench uses are NaN or infinite, naming the keyword."""
    for key, value in meta.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"{path}: label keyword {keywords.get(key, key)} = {value}: not a finite number")
        numbers = value if isinstance(value, tuple) and not hasattr(value, "units") else ()
        if any(isinstance(x, float) and not math.isfinite(x) for x in numbers):
            raise InputError(f"{path}: label keyword {keywords.get(key, key)} = {value}: not finite numbers")
    return meta


def _text(v: Any) -> str | None:
    if v is None:
        return None
    return str(getattr(v, "value", v)).strip() or None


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

    def decode_datetime(self, value: str):  # type: ignore[no-untyped-def]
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


def parse_pds3(path: Path) -> dict[str, Any]:
    """PDS3 label (attached, or a detached .LBL)."""
    lab = _pvl_load(path)
    compressed = _group(lab, "COMPRESSED_FILE", path)
    uncompressed = _group(lab, "UNCOMPRESSED_FILE", path)
    # a COMPRESSED_FILE product (HiRISE RDR JP2) describes its image inside UNCOMPRESSED_FILE
    image = _group(lab, "IMAGE", path) or _group(uncompressed, "IMAGE", path)
    proj = _group(lab, "IMAGE_MAP_PROJECTION", path)
    meta = {
        "format": "PDS3",
        "product_id": _text(lab.get("PRODUCT_ID")),
        "data_set_id": _text(lab.get("DATA_SET_ID")),
        "mission": _text(lab.get("MISSION_NAME")) or _text(lab.get("INSTRUMENT_HOST_NAME")),
        "instrument": _text(lab.get("INSTRUMENT_ID")) or _text(lab.get("INSTRUMENT_NAME")),
        "target": _text(lab.get("TARGET_NAME")),
        "projection": _text(proj.get("MAP_PROJECTION_TYPE")),
        "map_scale_m": _metres(proj.get("MAP_SCALE")),
        "incidence_deg": _num(lab.get("INCIDENCE_ANGLE")),
        "emission_deg": _num(lab.get("EMISSION_ANGLE")),
        "phase_deg": _num(lab.get("PHASE_ANGLE")),
        "subsolar_azimuth_deg": _num(lab.get("SUB_SOLAR_AZIMUTH")) or _num(lab.get("SOLAR_AZIMUTH")),
        "north_azimuth_deg": _num(lab.get("NORTH_AZIMUTH")),
        "scaling_factor": _num(image.get("SCALING_FACTOR")),
        "offset": _num(image.get("OFFSET")),
        "missing_constant": _num(image.get("MISSING_CONSTANT")),
        "file_records": _num(lab.get("FILE_RECORDS")),
        "record_bytes": _num(lab.get("RECORD_BYTES")),
        "lines": _num(image.get("LINES")),
        "line_samples": _num(image.get("LINE_SAMPLES")),
        "bands_label": _num(image.get("BANDS")) or 1.0,
        "sample_type": _text(image.get("SAMPLE_TYPE")),
        "sample_bits": _num(image.get("SAMPLE_BITS")),
        "line_prefix_bytes": _num(image.get("LINE_PREFIX_BYTES")) or 0.0,
        "line_suffix_bytes": _num(image.get("LINE_SUFFIX_BYTES")) or 0.0,
        "image_pointer": lab.get("^IMAGE"),
        "core_null": _num(image.get("CORE_NULL")),
        "compressed_file": _text(compressed.get("FILE_NAME")),
        "compressed_encoding": _text(compressed.get("ENCODING_TYPE")),
        "lon_direction": _lon_direction(_text(proj.get("POSITIVE_LONGITUDE_DIRECTION"))),
        "center_lon_deg": _num(proj.get("CENTER_LONGITUDE")),
        "lon_range_deg": _pair(proj.get("WESTERNMOST_LONGITUDE"), proj.get("EASTERNMOST_LONGITUDE")),
    }
    return _finite(meta, path, _PDS3_KEYWORDS)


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


def _pair(a: Any, b: Any) -> tuple[float, float] | None:
    x, y = _num(a), _num(b)
    return (x, y) if x is not None and y is not None else None


def parse_isis3(path: Path) -> dict[str, Any]:
    """ISIS3 cube label."""
    lab = _pvl_load(path)
    cube = _group(lab, "IsisCube", path)
    if not cube:
        raise InputError(f"{path}: ISIS label without an IsisCube object")
    pixels = _group(_group(cube, "Core", path), "Pixels", path)
    inst = _group(cube, "Instrument", path)
    mapping = _group(cube, "Mapping", path)
    meta = {
        "format": "ISIS3",
        "product_id": _text(_group(cube, "Archive", path).get("ProductId")),
        "mission": _text(inst.get("SpacecraftName")),
        "instrument": _text(inst.get("InstrumentId")),
        "target": _text(inst.get("TargetName")) or _text(mapping.get("TargetName")),
        "projection": _text(mapping.get("ProjectionName")),
        "map_scale_m": _num(mapping.get("PixelResolution")),
        "incidence_deg": _num(inst.get("IncidenceAngle")),
        "emission_deg": _num(inst.get("EmissionAngle")),
        "phase_deg": _num(inst.get("PhaseAngle")),
        "subsolar_azimuth_deg": _num(inst.get("SubSolarAzimuth")),
        "north_azimuth_deg": _num(inst.get("NorthAzimuth")),
        "pixel_type": _text(pixels.get("Type")),
        "base": _num(pixels.get("Base"), 0.0),
        "multiplier": _num(pixels.get("Multiplier"), 1.0),
        "groups": [str(k) for k, _ in cube.items()],
        "lon_direction": _lon_direction(_text(mapping.get("LongitudeDirection"))),
        "lon_domain": _text(mapping.get("LongitudeDomain")),
        "center_lon_deg": _num(mapping.get("CenterLongitude")),
        "lon_range_deg": _pair(mapping.get("MinimumLongitude"), mapping.get("MaximumLongitude")),
    }
    return _finite(meta, path, _ISIS3_KEYWORDS)


def parse_pds4(path: Path) -> dict[str, Any]:
    """PDS4 XML label; refuses labels without the PDS4 namespace (GDAL cannot read them)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise InputError(f"{path}: not well-formed XML ({err})") from None
    except (LookupError, ValueError, UnicodeError) as err:  # e.g. an unknown encoding declared
        raise InputError(f"{path}: XML label cannot be decoded ({type(err).__name__}: {err})") from None
    if not root.tag.startswith("{" + PDS4_NS + "}"):
        raise InputError(
            f"{path}: PDS4-like label without the PDS4 namespace ({PDS4_NS}); root element "
            f"<{root.tag}> has none, so it is not a valid PDS4 product (GDAL's PDS4 driver refuses it)"
        )
    ns = {"pds": PDS4_NS}

    def find(xpath: str) -> str | None:
        el = root.find(xpath, ns)
        return el.text.strip() if el is not None and el.text else None

    disc = _pds4_discipline(root)
    return {
        "format": "PDS4",
        "product_id": find(".//pds:Identification_Area/pds:logical_identifier"),
        "mission": find(".//pds:Investigation_Area/pds:name"),
        "instrument": find(".//pds:Observing_System_Component[pds:type='Instrument']/pds:name"),
        "target": find(".//pds:Target_Identification/pds:name"),
        "projection": _text(disc.get(("cart", "map_projection_name"), (None, None))[0]),
        "map_scale_m": _pds4_metres(*disc.get(("cart", "pixel_resolution_x"), (None, None))),
        "incidence_deg": _num(disc.get(("geom", "incidence_angle"), (None, None))[0]),
        "emission_deg": _num(disc.get(("geom", "emission_angle"), (None, None))[0]),
        "phase_deg": _num(disc.get(("geom", "phase_angle"), (None, None))[0]),
        "subsolar_azimuth_deg": _num(disc.get(("geom", "subsolar_azimuth"), (None, None))[0]),
        "north_azimuth_deg": _num(disc.get(("geom", "north_azimuth"), (None, None))[0]),
    }


def _pds4_discipline(root: ET.Element) -> dict[tuple[str, str], tuple[str | None, str | None]]:
    """First value (text, unit attribute) of each element of the PDS4 geometry (geom) and
    cartography (cart) discipline dictionaries, keyed by (dictionary, local name)."""
    out: dict[tuple[str, str], tuple[str | None, str | None]] = {}
    for el in root.iter():
        if not isinstance(el.tag, str) or not el.tag.startswith("{"):
            continue
        ns, local = el.tag[1:].split("}", 1)
        for dic in ("geom", "cart"):
            if ns.rstrip("/").split("/")[-2:-1] == [dic] and (dic, local) not in out and el.text:
                out[(dic, local)] = (el.text.strip(), el.get("unit"))
    return out


def _pds4_metres(value: str | None, unit: str | None) -> float | None:
    """A PDS4 pixel resolution (unit m/pixel or km/pixel) in metres."""
    x = _num(value)
    if x is None:
        return None
    return x * 1000.0 if (unit or "").lower().startswith("km") else x


PDS3_SAMPLE_TYPES = frozenset(
    f"{p}{t}"
    for p in ("", "MSB_", "LSB_", "PC_", "VAX_", "SUN_", "MAC_", "IEEE_")
    for t in ("INTEGER", "UNSIGNED_INTEGER", "REAL")
) | {"FLOAT", "CHARACTER"}


def _data_name(name: Any, label_path: Path) -> Path:
    """The data file a pointer names: a plain file name beside the label, never elsewhere."""
    text = str(getattr(name, "value", name))
    if not text or text in (".", "..") or "/" in text or "\\" in text or "\x00" in text:
        raise InputError(
            f"{label_path}: label keyword ^IMAGE names {text!r}: a data file must be a plain file "
            "name beside the label (no folder, not empty)"
        )
    return label_path.with_name(text)


def pds3_image_location(meta: dict[str, Any], label_path: Path) -> tuple[Path, int] | None:
    """The data file and byte offset of the IMAGE object from the ^IMAGE pointer
    (attached: records or <BYTES> into the label file; detached: ("FILE", n) or "FILE")."""
    ptr = meta.get("image_pointer")
    if ptr is None:
        return None
    data_file, start = label_path, ptr
    if hasattr(ptr, "units"):  # a pvl Quantity (a namedtuple): attached, offset in those units
        pass
    elif isinstance(ptr, list | tuple) and len(ptr) == 2:
        data_file = _data_name(ptr[0], label_path)
        start = ptr[1]
    elif isinstance(ptr, str):
        data_file, start = _data_name(ptr, label_path), 1
    elif isinstance(ptr, list | tuple | Mapping):
        raise InputError(f"{label_path}: label keyword ^IMAGE = {_short(ptr)}: not a PDS3 pointer")
    units = str(getattr(start, "units", "")).upper()
    if units not in ("", "BYTES", "RECORDS"):
        raise InputError(f"{label_path}: label keyword ^IMAGE has unit <{units}>: use <BYTES> or records")
    n = _num(start)
    if n is None or not math.isfinite(n) or n != int(n) or not 1 <= n <= 2**53:
        raise InputError(
            f"{label_path}: label keyword ^IMAGE starts at {_short(start)}: the start must be a whole "
            "number >= 1 (records or bytes, counted from 1)"
        )
    record = meta.get("record_bytes") or 0.0
    offset = (n - 1) if units == "BYTES" or not record else (n - 1) * record
    if not math.isfinite(offset) or offset > 2**53:
        raise InputError(f"{label_path}: label keyword ^IMAGE points {offset:g} bytes in: beyond any file")
    return data_file, int(offset)


def check_pds3_layout(meta: dict[str, Any], label_path: Path) -> None:
    """Refuse PDS3 products whose label cannot describe the data file (GDAL would read
    garbage or zeros silently): an unknown SAMPLE_TYPE, a missing data or COMPRESSED_FILE,
    or an ^IMAGE pointer plus IMAGE size that reaches past the end of the data file
    (truncated file or bad pointer)."""
    stype = meta.get("sample_type")
    if stype is not None and stype.upper() not in PDS3_SAMPLE_TYPES:
        raise InputError(f"{label_path}: IMAGE SAMPLE_TYPE {stype!r} is not a PDS3 sample type")
    packed = meta.get("compressed_file")
    if packed and not label_path.with_name(packed).exists():
        raise InputError(f"{label_path}: COMPRESSED_FILE names {packed}, which is missing")
    loc = pds3_image_location(meta, label_path)
    lines, samples, bits = meta.get("lines"), meta.get("line_samples"), meta.get("sample_bits")
    if loc is None or not (lines and samples and bits):
        return
    data_file, offset = loc
    line_bytes = (
        meta["line_prefix_bytes"] + samples * bits / 8 * meta["bands_label"] + meta["line_suffix_bytes"]
    )
    need = offset + lines * line_bytes
    if not data_file.exists():
        raise InputError(f"{label_path}: ^IMAGE names data file {data_file.name}, which is missing")
    have = data_file.stat().st_size
    if need > have:
        raise InputError(
            f"{label_path}: ^IMAGE at byte {offset:.0f} plus {lines:.0f} x {line_bytes:.0f}-byte lines needs "
            f"{need:.0f} bytes, but {data_file.name} has {have} (truncated file or pointer past the end)"
        )
