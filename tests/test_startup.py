"""`hdabench --help` and `hdabench info` start small: no heavy library is imported for them."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import REALDATA

HEAVY = ("open3d", "pycolmap", "matplotlib", "scipy.spatial", "pandas", "numba", "cv2", "skimage", "torch")

_PROBE = """
import io, json, sys, contextlib
from hdabench.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        rc = main(sys.argv[2:])
    except SystemExit as e:
        rc = e.code
heavy_names = json.loads(sys.argv[1])
heavy = sorted(m for m in sys.modules if any(m == h or m.startswith(h + '.') for h in heavy_names))
print(json.dumps({"rc": rc, "heavy": heavy}))
"""


def _probe(*argv: str) -> dict:
    cmd = [sys.executable, "-c", _PROBE, json.dumps(HEAVY), *argv]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_help_imports_nothing_heavy() -> None:
    got = _probe("--help")
    assert got["rc"] == 0 and got["heavy"] == []


def test_info_imports_nothing_heavy(tmp_path) -> None:
    import numpy as np
    from conftest import write_dem

    dem = write_dem(tmp_path / "dem.tif", np.zeros((64, 64), np.float32))
    got = _probe("info", str(dem))
    assert got["rc"] == 0 and got["heavy"] == []


@pytest.mark.skipif(not REALDATA.is_dir(), reason="../shared/realdata is absent (a user's clone)")
def test_info_on_a_real_cube_imports_nothing_heavy() -> None:
    got = _probe("info", str(REALDATA / "isis3" / "isis2pds" / "ldem_4_reduced.cub"))
    assert got["rc"] == 0 and got["heavy"] == []
