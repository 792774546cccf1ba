"""Planetary coordinate reference systems, written as real CRS definitions GDAL reads.

Bodies use the IAU 2015 spheres of the PROJ database (IAU_2015 authority; Archinal
et al. 2018, "Report of the IAU Working Group on Cartographic Coordinates and
Rotational Elements: 2015"); the Earth uses WGS 84 (EPSG:4326, NIMA TR8350.2), for
terrestrial analogue sites (the KSC hazard field, drone and lidar scans in UTM). Synthetic
scenes use a *local metric frame*: a stereographic projection on the body's sphere (the
Earth's ellipsoid) tangent at a nominal site, so that map units are metres and distortion
is negligible over a scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import pyproj
from rasterio.crs import CRS

from hdabench.util.errors import InputError, did_you_mean


@dataclass(frozen=True)
class Body:
    """A target body: its name, mean radius (m; the IAU 2015 sphere, or the Earth's mean
    radius), geographic CRS code, and the semi-major axis range (m) by which a CRS's
    ellipsoid is recognised as this body's."""

    name: str
    radius_m: float
    geographic_code: str
    equirectangular_code: str
    axis_range_m: tuple[float, float]


BODIES = {
    "moon": Body("moon", 1737400.0, "IAU_2015:30100", "IAU_2015:30110", (1_730_000.0, 1_745_000.0)),
    "mars": Body("mars", 3396190.0, "IAU_2015:49900", "IAU_2015:49910", (3_370_000.0, 3_400_000.0)),
    # every terrestrial ellipsoid (WGS 84, GRS 80, Clarke 1866, Bessel, ...) and sphere
    "earth": Body("earth", 6371008.8, "EPSG:4326", "EPSG:4087", (6_350_000.0, 6_400_000.0)),
}
WGS84_WKT = (
    'GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]],'
    'PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]]'
)


def get_body(name: str) -> Body:
    """Look up a body by name (``moon``, ``mars`` or ``earth``)."""
    key = name.lower()
    if key not in BODIES:
        raise InputError(f"unknown body {name!r}{did_you_mean(key, list(BODIES))}")
    return BODIES[key]


@lru_cache(maxsize=8)
def geographic_crs(body: str) -> CRS:
    """The body's IAU 2015 planetocentric geographic CRS (cached: a lookup takes ~4 ms)."""
    return CRS.from_user_input(get_body(body).geographic_code)


@lru_cache(maxsize=64)
def local_metric_crs(body: str, lat_deg: float, lon_deg: float) -> CRS:
    """Stereographic CRS in metres on the body sphere (the WGS 84 ellipsoid for the Earth),
    tangent at (lat, lon) in degrees (cached per site: a tile asks for its frame several
    times)."""
    b = get_body(body)
    if not (-90.0 <= lat_deg <= 90.0 and -360.0 <= lon_deg <= 360.0):
        raise InputError(f"site latitude/longitude out of range: {lat_deg}, {lon_deg}")
    title = b.name.capitalize()
    geog = (
        WGS84_WKT
        if b.name == "earth"
        else f'GEOGCS["{title} (2015) - Sphere / Ocentric",'
        f'DATUM["{title} (2015) - Sphere",SPHEROID["{title} (2015) - Sphere",{b.radius_m!r},0]],'
        'PRIMEM["Reference Meridian",0],UNIT["degree",0.0174532925199433]]'
    )
    name = "WGS 84" if b.name == "earth" else f"{title} 2015 sphere"
    wkt = (
        f'PROJCS["{name} / hdabench local stereographic",{geog},'
        'PROJECTION["Stereographic"],'
        f'PARAMETER["latitude_of_origin",{lat_deg!r}],PARAMETER["central_meridian",{lon_deg!r}],'
        'PARAMETER["scale_factor",1],PARAMETER["false_easting",0],PARAMETER["false_northing",0],'
        'UNIT["metre",1],AXIS["Easting",EAST],AXIS["Northing",NORTH]]'
    )
    return CRS.from_wkt(wkt)


def semi_major_m(crs: CRS) -> float | None:
    """The semi-major axis (m) of the ellipsoid (or sphere) a CRS is defined on, or None."""
    try:
        ellipsoid = pyproj.CRS.from_wkt(crs.to_wkt()).ellipsoid
    except Exception:  # a CRS pyproj cannot read: no ellipsoid known
        return None
    return float(ellipsoid.semi_major_metre) if ellipsoid is not None else None


def body_of_crs(crs: CRS | None) -> str | None:
    """The body a CRS is defined on, from its names (an IAU code names Moon or Mars) or the
    semi-major axis of its ellipsoid (any terrestrial ellipsoid is the Earth's), or None."""
    if crs is None:
        return None
    text = crs.to_wkt()
    for b in BODIES.values():
        if b.name != "earth" and b.name.capitalize() in text:
            return b.name
    radius = semi_major_m(crs)
    if radius is not None:
        for b in BODIES.values():
            if b.axis_range_m[0] <= radius <= b.axis_range_m[1]:
                return b.name
    return None


def describe_crs(wkt: str) -> str:
    """A CRS in words: its name (with its EPSG code), or, where its WKT names are "unknown"
    (a PROJ string turned into WKT), its projection and the sphere's radius or the
    ellipsoid's axes, e.g. ``Mercator (1SP) on a sphere of radius 3396190 m``."""
    crs = pyproj.CRS.from_wkt(wkt)
    code = crs.to_epsg()
    if crs.name and crs.name.lower() not in ("unknown", "unnamed", ""):
        return f"{crs.name} (EPSG:{code})" if code else crs.name
    op = crs.coordinate_operation
    what = op.method_name if op is not None else ("geographic" if crs.is_geographic else "unnamed CRS")
    e = crs.ellipsoid
    if e is None:
        return what
    if e.inverse_flattening == 0 or e.semi_major_metre == e.semi_minor_metre:
        return f"{what} on a sphere of radius {e.semi_major_metre:.0f} m"
    return f"{what} on an ellipsoid of {e.semi_major_metre:g} m, 1/f {e.inverse_flattening:g}"
