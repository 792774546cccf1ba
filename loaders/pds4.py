"""PDS4 labels (XML): the metadata hdabench uses, as :func:`hdabench.loaders.labels.parse_pds3`
returns it for PDS3."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from hdabench.loaders.label_meta import LabelMeta
from hdabench.loaders.label_values import number, text
from hdabench.util.errors import InputError

PDS4_NS = "http://pds.nasa.gov/pds4/pds/v1"


def parse_pds4(path: Path) -> LabelMeta:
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
        "projection": text(disc.get(("cart", "map_projection_name"), (None, None))[0]),
        "map_scale_m": _pds4_metres(*disc.get(("cart", "pixel_resolution_x"), (None, None))),
        "incidence_deg": number(disc.get(("geom", "incidence_angle"), (None, None))[0]),
        "emission_deg": number(disc.get(("geom", "emission_angle"), (None, None))[0]),
        "phase_deg": number(disc.get(("geom", "phase_angle"), (None, None))[0]),
        "subsolar_azimuth_deg": number(disc.get(("geom", "subsolar_azimuth"), (None, None))[0]),
        "north_azimuth_deg": number(disc.get(("geom", "north_azimuth"), (None, None))[0]),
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
    x = number(value)
    if x is None:
        return None
    return x * 1000.0 if (unit or "").lower().startswith("km") else x
