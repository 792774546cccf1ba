"""Planetary coordinate reference systems, written as real CRS definitions GDAL reads.

Bodies use the IAU 2015 spheres of the PROJ database (IAU_2015 authority; Archinal
et al. 2018, "Report of the IAU Working Group on Cartographic Coordinates and
Rotational Elements: 2015"). Synthetic scenes use a *local metric frame*: a
stereographic projection on the body sphere tangent at a nominal site, so that map
units are metres and distortion is negligible over a scene.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from rasterio.crs import CRS

from hdabench.errors import InputError, did_you_mean


@dataclass(frozen=True)
class Body:
    """A target body: its name, IAU 2015 sphere radius (m) and geographic CRS code."""

    name: str
    radius_m: float
    geographic_code: str
    equirectangular_code: str


BODIES = {
    "moon": Body("moon", 1737400.0, "IAU_2015:30100", "IAU_2015:30110"),
    "mars": Body("mars", 3396190.0, "IAU_2015:49900", "IAU_2015:49910"),
}


def get_body(name: str) -> Body:
    """Look up a body by name (``moon`` or ``mars``)."""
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
    """Stereographic CRS in metres on the body sphere, tangent at (lat, lon) in degrees
    (cached per site: a tile asks for its frame several times)."""
    b = get_body(body)
    if not (-90.0 <= lat_deg <= 90.0 and -360.0 <= lon_deg <= 360.0):
        raise InputError(f"site latitude/longitude out of range: {lat_deg}, {lon_deg}")
    title = b.name.capitalize()
    wkt = (
        f'PROJCS["{title} 2015 sphere / hdabench local stereographic",'
        f'GEOGCS["{title} (2015) - Sphere / Ocentric",'
        f'DATUM["{title} (2015) - Sphere",SPHEROID["{title} (2015) - Sphere",{b.radius_m!r},0]],'
        'PRIMEM["Reference Meridian",0],UNIT["degree",0.0174532925199433]],'
        'PROJECTION["Stereographic"],'
        f'PARAMETER["latitude_of_origin",{lat_deg!r}],PARAMETER["central_meridian",{lon_deg!r}],'
        'PARAMETER["scale_factor",1],PARAMETER["false_easting",0],PARAMETER["false_northing",0],'
        'UNIT["metre",1],AXIS["Easting",EAST],AXIS["Northing",NORTH]]'
    )
    return CRS.from_wkt(wkt)


def body_of_crs(crs: CRS | None) -> str | None:
    """Guess the body from a CRS's ellipsoid radius (within 1 km), or None."""
    if crs is None:
        return None
    text = crs.to_wkt()
    for b in BODIES.values():
        if b.name.capitalize() in text:
            return b.name
    params = crs.to_dict()
    radius = params.get("R") or params.get("a")
    if radius is not None:
        for b in BODIES.values():
            if abs(float(radius) - b.radius_m) < 1000.0:
                return b.name
    return None
