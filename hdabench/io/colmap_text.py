"""COLMAP's text model format (``cameras.txt``, ``images.txt``, ``points3D.txt``) for poses.

Format as documented by COLMAP (Schoenberger & Frahm 2016; colmap.github.io/format.html):
``cameras.txt`` has one line ``CAMERA_ID MODEL WIDTH HEIGHT PARAMS...`` per camera (here
``PINHOLE``: fx fy cx cy); ``images.txt`` has two lines per image,
``IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME`` and the 2D points (left empty here), where
the unit quaternion (QW, QX, QY, QZ) and T give ``x_cam = R @ X + T``. Lines starting with
``#`` are comments. Readers raise one clear error naming the file and line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hdabench.render.camera import PinholeCamera, check_rotation
from hdabench.util import fixedla
from hdabench.util.errors import InputError


@dataclass(frozen=True, eq=False)
class ImagePose:
    """One line pair of ``images.txt``."""

    image_id: int
    R: NDArray[np.float64]
    t: NDArray[np.float64]
    camera_id: int
    name: str
    line: int = 0  # where in images.txt (1-based), for error messages


def rotation_to_quaternion(R: NDArray[np.floating]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    m = np.asarray(R, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    qa = np.array(q)
    qa /= fixedla.norm(qa)  # fixedla: no BLAS, the same bits on every CPU
    return -qa if qa[0] < 0 else qa


def quaternion_to_rotation(q: NDArray[np.floating]) -> NDArray[np.float64]:
    """Rotation matrix of a quaternion (w, x, y, z); it must have unit norm (to 1e-6)."""
    w, x, y, z = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _data_lines(path: Path) -> list[tuple[int, str]]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(
            f"{path}: not found (a COLMAP text model needs cameras.txt and images.txt)"
        ) from None
    except UnicodeDecodeError as err:
        raise InputError(f"{path}: not a text file ({err})") from None
    return [(n, line.strip()) for n, line in enumerate(text.splitlines(), 1) if not line.startswith("#")]


def read_cameras(path: str | Path) -> dict[int, PinholeCamera]:
    """Cameras of ``cameras.txt`` by id; only the PINHOLE and SIMPLE_PINHOLE models."""
    p = Path(path)
    out: dict[int, PinholeCamera] = {}
    for n, line in _data_lines(p):
        if not line:
            continue
        f = line.split()
        where = f"{p}:{n}"
        try:
            cid, model, w, h = int(f[0]), f[1], int(f[2]), int(f[3])
            params = [float(v) for v in f[4:]]
        except (IndexError, ValueError):
            raise InputError(
                f"{where}: expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...', got {line!r}"
            ) from None
        if model == "PINHOLE" and len(params) == 4:
            fx, fy, cx, cy = params
        elif model == "SIMPLE_PINHOLE" and len(params) == 3:
            fx, cx, cy = params
            fy = fx
        else:
            raise InputError(
                f"{where}: camera model {model} with {len(params)} parameters is not supported "
                "(use PINHOLE fx fy cx cy, on undistorted images)"
            )
        if not all(math.isfinite(v) for v in (fx, fy, cx, cy)) or fx <= 0 or fy <= 0 or w < 1 or h < 1:
            raise InputError(f"{where}: singular camera (focal lengths and size must be positive): {line!r}")
        if cid in out:
            raise InputError(f"{where}: camera id {cid} given twice")
        out[cid] = PinholeCamera(w, h, fx, fy, cx, cy)
    if not out:
        raise InputError(f"{p}: no cameras")
    return out


def read_images(path: str | Path) -> list[ImagePose]:
    """Poses of ``images.txt`` in file order (rotation checked, quaternion normalised)."""
    p = Path(path)
    lines = _data_lines(p)
    out: list[ImagePose] = []
    k = 0
    while k < len(lines):
        n, line = lines[k]
        if not line:
            k += 1
            continue
        f = line.split()
        where = f"{p}:{n}"
        try:
            iid = int(f[0])
            q = np.array([float(v) for v in f[1:5]])
            t = np.array([float(v) for v in f[5:8]])
            cid = int(f[8])
            name = " ".join(f[9:])
        except (IndexError, ValueError):
            raise InputError(
                f"{where}: expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', got {line!r}"
            ) from None
        if (
            not name
            or not np.isfinite(q).all()
            or not np.isfinite(t).all()
            or q.shape != (4,)
            or t.shape != (3,)
        ):
            raise InputError(f"{where}: bad image line {line!r}")
        norm = fixedla.norm(q)
        if abs(norm - 1.0) > 1e-3:
            raise InputError(f"{where}: quaternion norm {norm:.6g} is not 1: not a rotation")
        R = check_rotation(quaternion_to_rotation(q / norm), where)
        out.append(ImagePose(iid, R, t, cid, name, n))
        k += 2  # the POINTS2D line follows each image line
    if not out:
        raise InputError(f"{p}: no images")
    ids = [im.image_id for im in out]
    if len(set(ids)) != len(ids):
        raise InputError(f"{p}: an image id is given twice")
    return out


def write_model(
    folder: Path,
    cam: PinholeCamera,
    poses: list[tuple[NDArray[np.floating], NDArray[np.floating]]],
    names: list[str],
) -> None:
    """Write ``cameras.txt`` (one PINHOLE camera), ``images.txt`` and an empty ``points3D.txt``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cameras.txt").write_text(
        "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
        f"1 PINHOLE {cam.width} {cam.height} {cam.fx!r} {cam.fy!r} {cam.cx!r} {cam.cy!r}\n",
        encoding="utf-8",
    )
    rows = [
        "# Image list with two lines of data per image:",
        "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME",
        "#   POINTS2D[] as (X, Y, POINT3D_ID)",
    ]
    for k, ((R, t), name) in enumerate(zip(poses, names, strict=False), 1):
        q = rotation_to_quaternion(R)
        tt = np.asarray(t, dtype=np.float64)
        rows.append(
            " ".join([str(k), *(repr(float(v)) for v in q), *(repr(float(v)) for v in tt), "1", name])
        )
        rows.append("")
    (folder / "images.txt").write_text("\n".join(rows) + "\n", encoding="utf-8")
    (folder / "points3D.txt").write_text("# 3D point list (empty: poses only)\n", encoding="utf-8")
