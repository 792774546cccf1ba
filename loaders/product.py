"""Opening real planetary products and describing them (``hdabench info``).

rasterio/GDAL reads the pixels (PDS3 with attached or detached labels, PDS4, ISIS3,
GeoTIFF, JP2); :mod:`.labels` parses what GDAL does not expose; :mod:`.quirks` fixes
what missions do differently. Values are returned in physical units: metres of height
for a DEM (after the band scale and the quirk table), the stored radiometric quantity
for an image; no-data (including ISIS special pixels, which GDAL reports as no-data)
becomes NaN.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import rasterio
from numpy.typing import NDArray
from rasterio.crs import CRS
from rasterio.errors import CRSError, NotGeoreferencedWarning, RasterioIOError
from rasterio.warp import transform
from rasterio.windows import Window

from hdabench.loaders import labels, pds3_layout, pds4
from hdabench.loaders.label_meta import LabelMeta
from hdabench.loaders.quirks import Physical, RasterFacts, RawLayout, apply_quirks, raw_vrt
from hdabench.model.crs import BODIES, body_of_crs, describe_crs, geographic_crs
from hdabench.util.errors import InputError

MAX_PIXELS = 4_000_000_000  # refuse absurd label sizes before any allocation
MAX_RELIEF_M = 50_000.0  # |height| above any body's reference: far beyond real relief
_DEM_WORDS = ("DTM", "DEM", "LDEM", "GDR", "DTEEC", "GLD100", "ULCN", "MOLA", "ELEVATION", "TOPO")


@dataclass(frozen=True)
class ProductInfo:
    """What the loaders make of a product (the ``hdabench info`` fields)."""

    path: str
    format: str
    driver: str
    kind: str
    shape: tuple[int, int]
    bands: int
    dtype: str
    body: str | None
    crs: str | None
    gsd_m: float | None
    min: float | None
    max: float | None
    nodata_fraction: float
    product_id: str | None
    mission: str | None
    instrument: str | None
    target: str | None
    projection: str | None
    incidence_deg: float | None
    emission_deg: float | None
    phase_deg: float | None
    subsolar_azimuth_deg: float | None
    scale: float
    offset: float
    reference_m: float
    quirks: tuple[str, ...]
    center_lat_deg: float | None = None
    center_lon_deg: float | None = None
    sun_azimuth_deg: float | None = None  # clockwise from north on the ground

    def to_json(self) -> str:
        """Strict JSON: a value that is not a finite number is ``null``."""
        d = asdict(self)
        d["shape"] = list(self.shape)
        d["quirks"] = list(self.quirks)
        d = {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in d.items()}
        return json.dumps(d, indent=1, allow_nan=False)


def _open_path(path: Path, fmt: str) -> Path:
    """The file GDAL must open: the label for detached PDS3 products (a data ``.IMG`` or a
    HiRISE-style ``.JP2`` with a ``.LBL`` of the same name beside it)."""
    if fmt == "raster" and path.suffix.lower() in (".img", ".dat", ".jp2"):
        for ext in (".lbl", ".LBL"):
            label = path.with_suffix(ext)
            if label.exists():
                return label
    return path


def _kind(meta: LabelMeta, phys: Physical, dtype: str, path: Path) -> str:
    """DEM or image: radius-referenced values, DEM words in ids or names, or a float
    map-projected ISIS cube with no instrument (the ISIS form of a DTM)."""
    if phys.reference_m:
        return "dem"
    words = " ".join(str(meta.get(k) or "") for k in ("product_id", "data_set_id")) + " " + path.name
    if any(w in words.upper() for w in _DEM_WORDS):
        return "dem"
    groups = meta.get("groups") or []
    if (
        meta.get("format") == "ISIS3"
        and dtype.startswith("float")
        and "Mapping" in groups
        and ("Instrument" not in groups and "BandBin" not in groups)
    ):
        return "dem"
    return "image"


def _meta(path: Path) -> LabelMeta:
    fmt = labels.sniff(path)
    if fmt == "PDS3":
        return labels.parse_pds3(path)
    if fmt == "ISIS3":
        return labels.parse_isis3(path)
    if fmt == "PDS4":
        return pds4.parse_pds4(path)
    return {"format": "raster"}


def _gsd(src: rasterio.DatasetReader, crs: CRS | None, meta: LabelMeta) -> float | None:
    t = src.transform
    if crs is not None and crs.is_projected and t.b == 0 and t.d == 0:
        factor = crs.linear_units_factor[1] if crs.linear_units_factor else 1.0
        return abs(t.a) * float(factor)
    scale = meta.get("map_scale_m")
    return float(scale) if scale else None


def open_product(path: str | Path) -> tuple[rasterio.DatasetReader, ProductInfo, Physical]:
    """Open a product; return the dataset (caller closes it), its info and value mapping."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    meta = _meta(p)
    gdal_path = _open_path(p, meta["format"])
    if gdal_path != p and meta["format"] == "raster":
        meta = _meta(gdal_path)
    if meta["format"] == "PDS3":
        pds3_layout.check_pds3_layout(meta, gdal_path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            src = rasterio.open(gdal_path)
    except CRSError as err:
        raise InputError(f"{gdal_path}: GDAL cannot make a CRS of the label's projection ({err})") from None
    except RasterioIOError as err:
        hint = " (a detached PDS3 product is opened through its .LBL)" if p.suffix.lower() == ".img" else ""
        raise InputError(f"{gdal_path}: GDAL cannot read it{hint}: {err}") from None
    try:
        return _describe(p, gdal_path, src, meta)
    except CRSError as err:
        src.close()
        raise InputError(
            f"{gdal_path}: GDAL cannot make a CRS of the label's map projection ({err})"
        ) from None
    except BaseException:
        src.close()
        raise


def _describe(
    p: Path, gdal_path: Path, src: rasterio.DatasetReader, meta: LabelMeta
) -> tuple[rasterio.DatasetReader, ProductInfo, Physical]:
    if src.width * src.height > MAX_PIXELS:
        raise InputError(
            f"{gdal_path}: {src.height} x {src.width} pixels is beyond {MAX_PIXELS:.0e}; refused"
        )
    facts = RasterFacts(
        driver=src.driver,
        scale=float(src.scales[0] or 1.0) if src.scales else 1.0,
        offset=float(src.offsets[0] or 0.0) if src.offsets else 0.0,
        nodata=src.nodata,
        size_bytes=p.stat().st_size,
        crs_wkt=src.crs.to_wkt() if src.crs else None,
        path=gdal_path,
    )
    phys, applied = apply_quirks(meta, facts)
    crs = CRS.from_wkt(phys.crs_wkt) if phys.crs_wkt else src.crs
    if phys.raw is not None:
        src = _reopen_raw(src, phys.raw, crs)
    body = body_of_crs(crs) or _body_from_target(meta.get("target"))
    lat, lon = _center_lat_lon(src, crs, body)
    info = ProductInfo(
        path=str(p), format=meta["format"], driver=src.driver,
        kind=_kind(meta, phys, src.dtypes[0], p), shape=(src.height, src.width), bands=src.count,
        dtype=src.dtypes[0], body=body, crs=crs.to_wkt() if crs else None, gsd_m=_gsd(src, crs, meta),
        min=None, max=None, nodata_fraction=0.0, product_id=meta.get("product_id"),
        mission=meta.get("mission"), instrument=meta.get("instrument"), target=meta.get("target"),
        projection=meta.get("projection"), incidence_deg=meta.get("incidence_deg"),
        emission_deg=meta.get("emission_deg"), phase_deg=meta.get("phase_deg"),
        subsolar_azimuth_deg=meta.get("subsolar_azimuth_deg"), scale=phys.scale, offset=phys.offset,
        reference_m=phys.reference_m, quirks=tuple(applied), center_lat_deg=lat, center_lon_deg=lon,
        sun_azimuth_deg=sun_azimuth_from_north(
            meta.get("subsolar_azimuth_deg"), meta.get("north_azimuth_deg"), _north_up(src, crs)
        ),
    )  # fmt: skip
    return src, info, phys


def _north_up(src: rasterio.DatasetReader, crs: CRS | None) -> bool:
    """A map-projected product with an unrotated grid (rows run north to south at its centre)."""
    t = src.transform
    return crs is not None and t.b == 0 and t.d == 0 and t.e < 0


def sun_azimuth_from_north(
    subsolar_azimuth_deg: float | None, north_azimuth_deg: float | None, north_up: bool
) -> float | None:
    """The sun's azimuth (deg, clockwise from north) from a label's SUB_SOLAR_AZIMUTH.

    The PDS3 data dictionary defines SUB_SOLAR_AZIMUTH and NORTH_AZIMUTH as angles in the
    image plane measured clockwise from the reference line running from the image centre
    to the middle of the right edge (3 o'clock); ISIS camera azimuths use the same
    reference. The sun's azimuth from north is therefore SUB_SOLAR_AZIMUTH - NORTH_AZIMUTH;
    for a north-up map-projected product, north is at 12 o'clock, i.e. NORTH_AZIMUTH = 270.
    None when the label has no sub-solar azimuth, or when north is unknown (a raw image
    without NORTH_AZIMUTH).
    """
    if subsolar_azimuth_deg is None:
        return None
    if north_azimuth_deg is None:
        if not north_up:
            return None
        north_azimuth_deg = 270.0
    return (subsolar_azimuth_deg - north_azimuth_deg) % 360.0


def _reopen_raw(src: rasterio.DatasetReader, raw: RawLayout, crs: CRS | None) -> rasterio.DatasetReader:
    """Reopen ``src`` through the explicit raw layout a quirk asked for (a VRT in memory)."""
    georef = src.crs is not None or not src.transform.is_identity
    xml = raw_vrt(
        raw, src.width, src.height, crs.to_wkt() if crs else None,
        tuple(src.transform.to_gdal()) if georef else None, src.nodata,
    )  # fmt: skip
    name = src.name
    src.close()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            return rasterio.open(xml)
    except RasterioIOError as err:
        raise InputError(f"{name}: cannot read the raw image layout the label describes: {err}") from None


def _center_lat_lon(
    src: rasterio.DatasetReader, crs: CRS | None, body: str | None
) -> tuple[float | None, float | None]:
    """Latitude and longitude (deg) of the raster centre, see :func:`lat_lon`."""
    x, y = src.transform @ (src.width / 2.0, src.height / 2.0)
    return lat_lon(crs, body, x, y)


def lat_lon(crs: CRS | None, body: str | None, x: float, y: float) -> tuple[float | None, float | None]:
    """Planetocentric latitude and east longitude in (-180, 180] (deg) of map point (x, y)."""
    if crs is None or body is None or body not in BODIES:
        return None, None
    try:
        lons, lats = transform(crs, geographic_crs(body), [x], [y])
    except Exception:  # PROJ cannot relate the CRSs: report no position
        return None, None
    lat, lon = float(lats[0]), float(lons[0])
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return None, None
    return lat, lon - 360.0 * math.ceil((lon - 180.0) / 360.0)


def _body_from_target(target: str | None) -> str | None:
    if not target:
        return None
    t = target.strip().lower()
    return t if t in BODIES else None


def read_physical(
    src: rasterio.DatasetReader, phys: Physical, window: Window | None = None, band: int = 1
) -> NDArray[np.float64]:
    """Band ``band`` (1-based; default 1) in physical units (NaN at no-data), optionally a window."""
    try:
        data = src.read(band, window=window, masked=True)
    except RasterioIOError as err:
        raise InputError(f"{src.name}: data cannot be read (truncated or corrupt file?): {err}") from None
    # in place, one float64 array: the same values as np.where(mask, nan, raw * scale + offset - ref)
    out = np.array(data.data, dtype=np.float64)
    mask = np.ma.getmaskarray(data)
    del data
    if phys.nodata is not None:
        mask |= out == phys.nodata
    out *= phys.scale
    out += phys.offset
    out -= phys.reference_m
    out[mask] = np.nan
    out[~np.isfinite(out)] = np.nan
    return out


def inspect(path: str | Path, block: int = 2048) -> ProductInfo:
    """Product info with min, max and no-data fraction computed in windows (never read whole)."""
    src, info, phys = open_product(path)
    with src:
        lo, hi, n_nan = math.inf, -math.inf, 0
        for r in range(0, src.height, block):
            for c in range(0, src.width, block):
                win = Window(c, r, min(block, src.width - c), min(block, src.height - r))
                v = read_physical(src, phys, win)
                fin = np.isfinite(v)
                n_nan += int((~fin).sum())
                if fin.any():
                    lo, hi = min(lo, float(v[fin].min())), max(hi, float(v[fin].max()))
    total = src.width * src.height
    if info.kind == "dem" and math.isfinite(lo) and max(abs(lo), abs(hi)) > MAX_RELIEF_M:
        raise InputError(
            f"{path}: heights {lo:.3g} .. {hi:.3g} m are beyond any {info.body or 'planetary'} relief "
            f"(> {MAX_RELIEF_M:.0f} m): wrong SAMPLE_TYPE / byte order or scaling in the label?"
        )
    return ProductInfo(**{
        **asdict(info),
        "min": lo if math.isfinite(lo) else None,
        "max": hi if math.isfinite(hi) else None,
        "nodata_fraction": n_nan / total,
        "shape": info.shape,
        "quirks": info.quirks,
    })  # fmt: skip


def format_info(info: ProductInfo) -> str:
    """Human-readable lines, like gdalinfo for planetary products."""
    unit = " m (height)" if info.kind == "dem" else ""
    crs = describe_crs(info.crs) if info.crs else "none (not map-projected)"
    gsd = (
        f"gsd {info.gsd_m:g} m"
        if info.gsd_m is not None
        else "gsd unknown (no metric CRS or map scale: pass --gsd METRES to truth, ingest or show)"
    )
    if info.scale == 1.0 and info.offset == 0.0 and info.reference_m == 0.0:
        mapping = "  value = stored DN (the product gives no scale or offset)"
    else:
        mapping = f"  value = DN x {info.scale:g} + {info.offset:g}" + (
            f" - {info.reference_m:g} (reference radius)" if info.reference_m else ""
        )
    known = [f"{k} {v}" for k, v in (("product", info.product_id), ("mission", info.mission),
             ("instrument", info.instrument), ("target", info.target)) if v]  # fmt: skip
    lines = [
        f"{info.path}",
        f"  format {info.format} (GDAL {info.driver}), {info.kind}, {info.shape[0]} rows x "
        f"{info.shape[1]} columns, {info.bands} band(s), {info.dtype}",
        f"  body {info.body or 'unknown'}, CRS {crs}, {gsd}"
        + (
            f", centre {info.center_lat_deg:.4f} N {info.center_lon_deg:.4f} E"
            if info.center_lat_deg is not None and info.center_lon_deg is not None
            else ""
        ),
        f"  values {info.min} .. {info.max}{unit}, no-data {info.nodata_fraction:.1%}",
        mapping,
        "  " + (", ".join(known) if known else "no product id, mission, instrument or target in the label"),
    ]
    if any(v is not None for v in (info.incidence_deg, info.emission_deg, info.phase_deg)):
        lines.append(
            f"  sun/view: incidence {info.incidence_deg}, emission {info.emission_deg}, "
            f"phase {info.phase_deg}, sub-solar azimuth {info.subsolar_azimuth_deg} (label, from 3 o'clock)"
            f" = sun azimuth {info.sun_azimuth_deg} from north (deg)"
        )
    lines += [f"  quirk {q}" for q in info.quirks]
    return "\n".join(lines)
