"""Bring-your-own descent sequences: frames plus a COLMAP text model of their poses.

``hdabench ingest DEM --frames DIR --poses DIR`` attaches a descent sequence (rendered by
PANGU or SurRender, or flown over a test field) to the scenes of a DEM. ``--poses`` holds
``cameras.txt`` (one PINHOLE or SIMPLE_PINHOLE camera, undistorted frames) and ``images.txt``
(world-to-camera poses, x_cam = R X + t) in the DEM's CRS: x east, y north in the CRS's
metres, z the DEM's heights. The frames are listed in ``images.txt`` in flight order and
named as there; they are single-band 8- or 16-bit images (PNG or TIFF) of the camera's
size. The poses are what a method receives (its navigation estimate); the true poses of a
flown sequence are not known, so they are not stored as truth. An optional ``times.txt`` beside
them gives each frame's time (``NAME SECONDS`` per line, ``#`` comments; increasing in flight
order), which the ``landing`` track needs; the scenes record them relative to the first frame.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath

import cv2
import numpy as np
from numpy.typing import NDArray

from hdabench.io.colmap_text import read_cameras, read_images
from hdabench.model.scene import DescentFrame
from hdabench.util import fixedla
from hdabench.util.errors import InputError
from hdabench.util.hashing import sha256_file


@dataclass(frozen=True)
class Sequence:
    """A checked descent sequence: frames with their poses, and the sha256 of every file."""

    frames: tuple[DescentFrame, ...]
    names: tuple[str, ...]
    sha256: dict[str, str]

    def key(self) -> str:
        """One hash of every file of the sequence (part of an ingest's key)."""
        return hashlib.sha256(repr(sorted(self.sha256.items())).encode()).hexdigest()


def read_sequence(frames_dir: str | Path, poses_dir: str | Path) -> Sequence:
    """Read and check a sequence; every bad input raises one error naming the file (and line)."""
    fdir, pdir = Path(frames_dir), Path(poses_dir)
    if not fdir.is_dir():
        raise InputError(f"--frames {fdir}: not a folder")
    if not pdir.is_dir():
        raise InputError(f"--poses {pdir}: not a folder (it holds cameras.txt and images.txt)")
    cams = read_cameras(pdir / "cameras.txt")
    ims = read_images(pdir / "images.txt")
    where_images = pdir / "images.txt"
    if len(ims) < 2:
        raise InputError(f"{where_images}: a descent sequence needs at least 2 frames, got {len(ims)}")
    used = {im.camera_id for im in ims}
    for im in ims:
        if im.camera_id not in cams:
            raise InputError(
                f"{where_images}:{im.line}: image {im.name!r} uses camera {im.camera_id}, "
                f"which {pdir / 'cameras.txt'} does not define"
            )
    first = cams[ims[0].camera_id]
    if any(cams[c] != first for c in used):
        raise InputError(f"{pdir / 'cameras.txt'}: the frames must share one camera (intrinsics and size)")
    names = [im.name for im in ims]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError(f"{where_images}: image {dup!r} is listed twice")
    frames: list[DescentFrame] = []
    hashes = {"cameras.txt": sha256_file(pdir / "cameras.txt"), "images.txt": sha256_file(where_images)}
    bits_seen: set[int] = set()
    for im in ims:
        pure = PurePosixPath(im.name)
        if pure.is_absolute() or len(pure.parts) != 1 or pure.name in ("", ".", "..") or "\\" in im.name:
            raise InputError(
                f"{where_images}:{im.line}: image name {im.name!r} must be a file name in --frames "
                "(no folders, no absolute path)"
            )
        path = fdir / im.name
        if not path.is_file():
            raise InputError(f"{where_images}:{im.line}: names {im.name!r}, which is not in {fdir}")
        dn = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if dn is None:
            raise InputError(f"{path}: not a readable image (PNG or TIFF, 8 or 16 bit)")
        if dn.ndim != 2:
            raise InputError(f"{path}: {dn.shape[2]} bands; a descent frame is single-band (grey)")
        if dn.shape != (first.height, first.width):
            raise InputError(
                f"{path}: {dn.shape[1]}x{dn.shape[0]} px, but its camera in cameras.txt is "
                f"{first.width}x{first.height}"
            )
        if dn.dtype == np.uint8:
            bits = 8
        elif dn.dtype == np.uint16:
            bits = 16
        else:
            raise InputError(f"{path}: {dn.dtype} pixels; use 8- or 16-bit unsigned integers")
        bits_seen.add(bits)
        if len(bits_seen) > 1:
            raise InputError(f"{path}: {bits}-bit, but earlier frames are not: one bit depth per sequence")
        image: NDArray[np.float32] = (dn.astype(np.float64) / (2**bits - 1)).astype(np.float32)
        frames.append(DescentFrame(image=image, K=first.K, R=im.R, t=im.t, bits=bits))
        hashes[im.name] = sha256_file(path)
    if (pdir / TIMES).is_file():
        times = read_times(pdir / TIMES, names)
        frames = [replace(f, time_s=t) for f, t in zip(frames, times, strict=True)]
        hashes[TIMES] = sha256_file(pdir / TIMES)
    return Sequence(tuple(frames), tuple(names), hashes)


TIMES = "times.txt"


def read_times(path: Path, names: list[str]) -> list[float]:
    """Each frame's time from ``times.txt`` (module docstring), relative to the first frame (s)."""
    got: dict[str, float] = {}
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        text = line.split("#", 1)[0].split()
        if not text:
            continue
        try:
            name, value = text
            t = float(value)
        except ValueError:
            raise InputError(f"{path}:{n}: expected 'NAME SECONDS', got {line.strip()!r}") from None
        if not math.isfinite(t) or name in got or name not in names:
            why = "is listed twice" if name in got else "is not in images.txt" if name not in names else ""
            why = why or f"has no finite time ({value})"
            raise InputError(f"{path}:{n}: frame {name!r} {why}")
        got[name] = t
    missing = [m for m in names if m not in got]
    if missing:
        raise InputError(f"{path}: no time for {len(missing)} frame(s), the first {missing[0]!r}")
    times = [got[m] for m in names]
    if any(b <= a for a, b in zip(times, times[1:], strict=False)):  # noqa: RUF007
        raise InputError(f"{path}: the times must increase in the flight order of images.txt")
    return [t - times[0] for t in times]


def frames_seeing(seq: Sequence, x: float, y: float, z: float) -> int:
    """How many frames see the map point (x, y, z) in front of the camera and inside the frame."""
    n = 0
    for f in seq.frames:
        pc = fixedla.matvec(f.R, (x, y, z)) + f.t  # fixedla: no BLAS, the same answer on every CPU
        if pc[2] <= 0:
            continue
        u = f.K[0, 0] * pc[0] / pc[2] + f.K[0, 2]
        v = f.K[1, 1] * pc[1] / pc[2] + f.K[1, 2]
        h, w = f.image.shape
        n += int(0 <= u <= w and 0 <= v <= h)
    return n
