"""Where a PDS3 label says its image is (an attached or a detached data file, the byte
offset), and the refusal of a layout GDAL would misread."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hdabench.loaders.label_meta import LabelMeta
from hdabench.loaders.label_values import number, short
from hdabench.util.errors import InputError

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


def pds3_image_location(meta: LabelMeta, label_path: Path) -> tuple[Path, int] | None:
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
        raise InputError(f"{label_path}: label keyword ^IMAGE = {short(ptr)}: not a PDS3 pointer")
    units = str(getattr(start, "units", "")).upper()
    if units not in ("", "BYTES", "RECORDS"):
        raise InputError(f"{label_path}: label keyword ^IMAGE has unit <{units}>: use <BYTES> or records")
    n = number(start)
    if n is None or not math.isfinite(n) or n != int(n) or not 1 <= n <= 2**53:
        raise InputError(
            f"{label_path}: label keyword ^IMAGE starts at {short(start)}: the start must be a whole "
            "number >= 1 (records or bytes, counted from 1)"
        )
    record = meta.get("record_bytes") or 0.0
    offset = (n - 1) if units == "BYTES" or not record else (n - 1) * record
    if not math.isfinite(offset) or offset > 2**53:
        raise InputError(f"{label_path}: label keyword ^IMAGE points {offset:g} bytes in: beyond any file")
    return data_file, int(offset)


def check_pds3_layout(meta: LabelMeta, label_path: Path) -> None:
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
