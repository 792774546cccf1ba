"""Truth on real mission DEMs from ../shared/realdata (read-only; skipped where absent)."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from conftest import REALDATA

from hdabench.cli import main

LOLA = REALDATA / "isis3" / "isis2pds" / "ldem_4_reduced.cub"
HIRISE_DTM = REALDATA / "isis3" / "hidtmgen" / "dtm" / "Ares4_Marth_Crater_3557E_126N_ngate_03_lowres.cub"

pytestmark = pytest.mark.skipif(
    not REALDATA.is_dir(), reason="../shared/realdata is not present in this clone"
)


def test_lola_cube_at_its_own_scale_is_refused_clearly(tmp_path, capsys):
    """22.7 km/px LOLA LDEM: a lander footprint is far below one pixel."""
    out = tmp_path / "t.tif"
    assert main(["truth", str(LOLA), "--lander", "nova-c", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "ldem_4_reduced.cub" in err and "m/px" in err
    assert not out.exists()


def test_lola_cube_heights_use_scale_not_radius(tmp_path):
    """Read as a 100 m/px grid: heights are DN x 0.5 m (not radius), so slopes stay plausible."""
    out = tmp_path / "t.tif"
    big = tmp_path / "big.toml"
    big.write_text(
        "[big]\nfootprint_diameter_m = 1000\npad_diameter_m = 100\nn_pads = 4\nmax_slope_deg = 10\n"
        "max_roughness_m = 50\ndispersion_sigma_m = 100\nshadow_is_hazard = false\n"
    )
    assert (
        main(
            [
                "truth",
                str(LOLA),
                "--lander",
                str(big),
                "--definition",
                "plane",
                "--gsd",
                "100",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    with rasterio.open(LOLA) as src, rasterio.open(out) as t:
        assert t.shape == src.shape and t.crs == src.crs
        slope = t.read(1)
        valid = t.read(4) == 1
        dn = src.read(1, masked=True)
    assert valid.mean() > 0.9
    # relief of DN x 0.5 m over 100 m pixels: slopes are large but finite and below 90 deg
    assert np.isfinite(slope[valid]).all() and slope[valid].max() < 90.0
    assert (float(dn.max()) - float(dn.min())) * 0.5 < 40000  # metres of relief, not planetary radii


def test_hirise_dtm_cube_nodata_is_invalid(tmp_path, capsys):
    """Marth crater HiRISE DTM cube (ISIS NULL no-data): centres near no-data are invalid."""
    out = tmp_path / "t.tif"
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(
        "[tiny]\nfootprint_diameter_m = 4000\npad_diameter_m = 500\nn_pads = 3\nmax_slope_deg = 15\n"
        "max_roughness_m = 100\ndispersion_sigma_m = 100\nshadow_is_hazard = false\n"
    )
    # 1000 m/px cube; a 4 km "lander" spans 2 px radius, so the 23x8 grid has centres.
    # Its equirectangular grid is true at the equator (CenterLatitude = 0), not at 12.6 N where
    # a post spans 976 m east-west: truth on that grid is refused unless --gsd says the spacing
    argv = ["truth", str(HIRISE_DTM), "--lander", str(tiny), "--definition", "plane", "--out", str(out)]
    assert main(argv) == 2
    assert "scale is off by 2.5%" in capsys.readouterr().err and not out.exists()
    assert main([*argv, "--gsd", "1000", "--quiet"]) == 0
    with rasterio.open(HIRISE_DTM) as src, rasterio.open(out) as t:
        nodata = src.read_masks(1) == 0
        valid = t.read(4) == 1
        slope = t.read(1)
    assert nodata.any() and valid.any()
    rows, cols = np.mgrid[0 : nodata.shape[0], 0 : nodata.shape[1]]
    for r, c in np.argwhere(valid):
        near = (rows - r) ** 2 + (cols - c) ** 2 <= 4
        assert not nodata[near].any()
    assert np.isfinite(slope[valid]).all() and np.isnan(slope[~valid]).all()


GLD100 = REALDATA / "isis3" / "lrowacphomap" / "WAC_GLD100_V1.0_GLOBAL_with_LOLA_30M_POLE.16bit.reduced.cub"
BIG = (
    "[big]\nfootprint_diameter_m = 80000\npad_diameter_m = 12000\nn_pads = 4\nmax_slope_deg = 2\n"
    "max_roughness_m = 300\ndispersion_sigma_m = 10000\nshadow_is_hazard = false\n"
)


@pytest.mark.parametrize("definition", ["plane", "pads-v2", "pads"])
def test_truth_and_ingest_agree_on_a_window_of_a_real_dem(tmp_path, definition):
    """One read path: the GLD100 cube (ISIS3, radius offset, 0-360 E global equirectangular)
    through `truth --bbox` and through `ingest --bbox` gives the same slope and roughness on
    the same posts (an 80 km 'lander' spans 6 posts of 12.8 km)."""
    from hdabench.io.scene_io import read_scene

    lander = tmp_path / "big.toml"
    lander.write_text(BIG)
    opts = ["--lander", str(lander), "--definition", definition, "--bbox", "20", "-8", "80", "8", "--quiet"]
    out = tmp_path / "t.tif"
    assert main(["truth", str(GLD100), *opts, "--out", str(out)]) == 0
    suite = tmp_path / "s"
    assert main(["ingest", str(GLD100), *opts, "--tile", "32", "--out", str(suite)]) == 0
    with rasterio.open(out) as t:
        slope, rough, valid = t.read(1), t.read(2), t.read(4) == 1
        inv = ~t.transform
    scenes = sorted((suite / "scenes").iterdir())
    assert len(scenes) == 4  # 39 x 143 posts near the equator (within 1 % of true scale): native tiles
    got, want = [], []
    for d in scenes:
        s = read_scene(d)
        assert s.provenance.params["tiling"] == "native"
        col, row = inv @ (s.transform[2], s.transform[5])  # the tile's corner on the truth grid
        win = np.s_[round(row) : round(row) + s.shape[0], round(col) : round(col) + s.shape[1]]
        both = s.truth.valid & valid[win]
        assert both.sum() > 100
        got.append(np.stack([s.truth.slope_deg[both], s.truth.roughness_m[both]]))
        want.append(np.stack([slope[win][both], rough[win][both]]))
    g, w = np.concatenate(got, axis=1), np.concatenate(want, axis=1)
    assert g.shape[1] > 1000
    np.testing.assert_allclose(g[0], w[0], atol=1e-4)  # slope (deg)
    close = np.isclose(g[1], w[1], atol=0.01)  # roughness (m)
    if definition != "pads":
        assert close.all()
    else:
        # pads-v1: tiles and truth windows subtract different local datums before the float32
        # kernel; on these 0.5 m-quantised heights a few centres have two resting facets tied
        # within rounding, and v1 takes the roughness of whichever wins (fixed in pads-v2;
        # docs/truth.md)
        assert close.mean() > 0.995, close.mean()
