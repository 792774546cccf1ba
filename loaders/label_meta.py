"""``LabelMeta``: what hdabench reads from a product's label, the one typed record the PDS3,
ISIS3 and PDS4 parsers return (a key is absent where that format has no such keyword, and
None where the label does not say) and the mission quirks (:mod:`.quirks`) are typed against.

Angles are degrees as the label gives them (``subsolar_azimuth_deg`` and
``north_azimuth_deg`` clockwise from the image's 3 o'clock direction, see
:func:`hdabench.loaders.product.sun_azimuth_from_north`); ``map_scale_m`` is metres per pixel.
"""

from __future__ import annotations

from typing import Any, Literal, TypedDict


class LabelMeta(TypedDict, total=False):
    """A parsed label (module docstring)."""

    format: Literal["PDS3", "ISIS3", "PDS4", "raster"]
    # identity
    product_id: str | None
    data_set_id: str | None
    mission: str | None
    instrument: str | None
    target: str | None
    # map and geometry
    projection: str | None
    map_scale_m: float | None
    incidence_deg: float | None
    emission_deg: float | None
    phase_deg: float | None
    subsolar_azimuth_deg: float | None
    north_azimuth_deg: float | None
    lon_direction: str | None  # "east" | "west"
    lon_domain: str | None  # ISIS3 LongitudeDomain: "180" | "360"
    center_lon_deg: float | None
    lon_range_deg: tuple[float, float] | None
    # PDS3 image layout and value mapping
    scaling_factor: float | None
    offset: float | None
    missing_constant: float | None
    file_records: float | None
    record_bytes: float | None
    lines: float | None
    line_samples: float | None
    bands_label: float
    sample_type: str | None
    sample_bits: float | None
    line_prefix_bytes: float
    line_suffix_bytes: float
    image_pointer: Any  # ^IMAGE as pvl gives it: a file name, a record or byte offset, or (file, offset)
    core_null: float | None
    compressed_file: str | None
    compressed_encoding: str | None
    # ISIS3 pixels and groups
    pixel_type: str | None
    base: float | None
    multiplier: float | None
    groups: list[str]
