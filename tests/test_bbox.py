"""``--bbox`` on global maps (issue 13): both longitude domains name the same region, a box
across a map's seam is split by ingest and refused with the split by window commands."""

from __future__ import annotations

import pytest
from conftest import REALDATA
from hdabench.loaders.dem import open_dem

from hdabench.cli import main
from hdabench.errors import InputError
from hdabench.scene_io import read_scene

LOLA = REALDATA / "isis3" / "isis2pds" / "ldem_4_reduced.cub"  # 0-360 E, 480 columns
GLD100 = REALDATA / "isis3" / "lrowacphomap" / "WAC_GLD100_V1.0_GLOBAL_with_LOLA_30M_POLE.16bit.reduced.cub"

pytestmark = pytest.mark.skipif(
    not REALDATA.is_dir(), reason="../shared/realdata is not present in this clone"
)

BIG = (
    "[big]\nfootprint_diameter_m = 80000\npad_diameter_m = 12000\nn_pads = 4\nmax_slope_deg = 2\n"
    "max_roughness_m = 300\ndispersion_sigma_m = 10000\nshadow_is_hazard = false\n"
)


def _cols(path, box):  # type: ignore[no-untyped-def]
    with open_dem(path, None, box, split_at_seam=True) as d:
        return [(round(r.col, 6), round(r.col + r.width, 6)) for r in d.regions], d.src.width


@pytest.mark.parametrize("path", [LOLA, GLD100])
def test_both_longitude_domains_give_one_region(path) -> None:  # type: ignore[no-untyped-def]
    assert _cols(path, (-70, -20, -10, 20)) == _cols(path, (290, -20, 350, 20))
    assert _cols(path, (170, -20, 190, 20)) == _cols(path, (-190, -20, -170, 20))
    ((c0, c1),) = _cols(path, (170, -20, 190, 20))[0]
    width = _cols(path, (170, -20, 190, 20))[1]
    assert (c1 - c0) / width * 360 == pytest.approx(20, abs=0.5)


def test_a_box_across_the_seam_is_split_in_two() -> None:
    regions, width = _cols(LOLA, (-30, -20, 30, 20))
    assert len(regions) == 2
    (a0, a1), (b0, b1) = regions
    assert a1 == pytest.approx(width) and b0 == pytest.approx(0)
    assert (a1 - a0 + b1 - b0) / width * 360 == pytest.approx(60, abs=0.5)
    with pytest.raises(InputError, match=r"crosses the product's seam at 0 deg E; .*--bbox -30 -20 0 20"):
        open_dem(LOLA, None, (-30, -20, 30, 20))


def test_ingest_splits_a_box_across_the_seam_and_truth_says_how(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    lander = tmp_path / "big.toml"
    lander.write_text(BIG)
    opts = ["--lander", str(lander), "--definition", "plane", "--quiet"]
    suite = tmp_path / "s"
    assert (
        main(["ingest", str(GLD100), *opts, "--bbox=-40,-8,40,8", "--tile", "32", "--out", str(suite)]) == 0
    )
    lons = []
    for d in sorted((suite / "scenes").iterdir()):
        s = read_scene(d)
        lons.append(float(s.provenance.params["center_lon_deg"]))
    assert min(lons) < 0 < max(lons) and all(-40 <= v <= 40 for v in lons), lons
    assert (
        main(
            ["truth", str(GLD100), *opts, "--bbox", "-40", "-8", "40", "8", "--out", str(tmp_path / "t.tif")]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "crosses the product's seam" in err and len(err.strip().splitlines()) == 1
