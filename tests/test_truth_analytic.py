"""Truth on analytic surfaces with known answers, and its invariants."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import custom_lander

from hdabench.datasets.demo import example_dem
from hdabench.model.landers import get_lander
from hdabench.truth import compute_truth
from hdabench.truth.footprint import pad_layout

GSD = 0.1


def tilted_plane(shape, slope_deg, azimuth_deg, gsd=GSD):
    """z = tan(slope) * distance along the downhill azimuth (clockwise from north)."""
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
    x, y = cols * gsd, -rows * gsd  # east, north
    az = np.radians(azimuth_deg)
    return (np.tan(np.radians(slope_deg)) * (x * np.sin(az) + y * np.cos(az)) + 1234.5).astype(np.float64)


@pytest.mark.parametrize("definition", ["plane", "pads"])
@pytest.mark.parametrize(("slope", "azimuth"), [(2.0, 0.0), (7.0, 30.0), (15.0, 117.0), (9.5, 245.0)])
def test_tilted_plane_slope_and_zero_roughness(definition, slope, azimuth, alhat):
    z = tilted_plane((60, 64), slope, azimuth).astype(np.float32)
    t = compute_truth(z, GSD, alhat, definition)
    v = t.valid
    assert v.sum() == (60 - 30) * (64 - 30)
    assert np.nanmax(np.abs(t.slope_deg[v] - slope)) < 0.05
    assert np.nanmax(t.roughness_m[v]) < 1e-3
    assert t.safe[v].all() == (slope <= alhat.max_slope_deg)


def _flat_with_rock(shape, centre, radius_px, height, kind):
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]]
    d = np.hypot(rows - centre[0], cols - centre[1])
    z = np.zeros(shape)
    if kind == "cylinder":
        z[d <= radius_px] = height
    else:  # hemisphere of radius `height` (m)
        rr = d * GSD
        z = np.sqrt(np.clip(height**2 - rr**2, 0, None))
    return z.astype(np.float32)


@pytest.mark.parametrize("kind", ["cylinder", "hemisphere"])
def test_rock_roughness_pads_equals_height(kind):
    lander = get_lander("nova-c")  # r = 20 px
    shape, c = (101, 101), (50, 50)
    h = 0.25
    z = _flat_with_rock(shape, c, 1.2, h, kind)
    t = compute_truth(z, GSD, lander, "pads")
    rows, cols = np.mgrid[0:101, 0:101]
    dist = np.hypot(rows - c[0], cols - c[1])
    # centres whose footprint misses the rock entirely: flat ground, roughness 0
    far = t.valid & (dist > 20 + 3)
    assert far.any() and np.abs(t.roughness_m[far]).max() < 1e-6
    assert np.abs(t.slope_deg[far]).max() < 1e-6
    # centres with the rock inside the footprint and well away from every pad ring: height h
    near = t.valid & (dist < 8)
    assert near.any()
    assert np.abs(t.roughness_m[near] - h).max() < 0.01
    assert np.abs(t.slope_deg[near]).max() < 1e-6


@pytest.mark.parametrize("kind", ["cylinder", "hemisphere"])
def test_rock_roughness_plane(kind):
    lander = get_lander("nova-c")
    shape, c = (101, 101), (50, 50)
    h = 0.25
    z = _flat_with_rock(shape, c, 1.0, h, kind)
    t = compute_truth(z, GSD, lander, "plane")
    rows, cols = np.mgrid[0:101, 0:101]
    dist = np.hypot(rows - c[0], cols - c[1])
    far = t.valid & (dist > 20 + 4)
    assert far.any() and np.abs(t.roughness_m[far]).max() < 1e-6
    near = t.valid & (dist < 10)
    assert near.any()
    # the least-squares plane is pulled up by the rock's few pixels: within 1 cm of h
    assert np.abs(t.roughness_m[near] - h).max() < 0.01


def test_pads_tilt_from_pad_on_rock():
    """A 3-pad lander with one pad on a flat-topped rock tilts by atan(h / triangle height)."""
    lander = custom_lander("alhat", n_pads=3, footprint_diameter_m=3.0, pad_diameter_m=0.3)
    h = 0.2
    shape = (61, 61)
    lay = pad_layout(15.0, 1.5, 3, 10.0)
    centre = (30, 30)
    # rock under pad 0 of orientation 0 (north)
    rock = (centre[0] + lay.offsets[0, 0, 0], centre[1] + lay.offsets[0, 0, 1])
    z = _flat_with_rock(shape, rock, 0.9, h, "cylinder")
    t = compute_truth(z, GSD, lander, "pads")
    got = t.slope_deg[centre]
    # independent geometry: for each orientation whose pad disk touches the rock, the tilt is
    # atan(h / distance from that pad to the line through the other two)
    rock_pix = np.argwhere(z > 0)
    expected = 0.0
    for k in range(lay.offsets.shape[0]):
        for m in range(3):
            p = np.array(centre) + lay.offsets[k, m]
            if (np.hypot(*(rock_pix - p).T) <= 1.5).any():
                a, b = (np.array(centre) + lay.offsets[k, n] for n in range(3) if n != m)
                u, v = b - a, p - a
                dist_px = abs(u[0] * v[1] - u[1] * v[0]) / np.linalg.norm(u)
                expected = max(expected, np.degrees(np.arctan(h / (dist_px * GSD))))
    assert expected > 0
    assert abs(got - expected) < 1e-3
    # and close to the continuous value atan(h / (1.5 * ring radius))
    # (pad centres are truncated to the pixel grid, which shortens the triangle a little)
    assert abs(got - np.degrees(np.arctan(h / (1.5 * 1.35)))) < 0.5


def test_four_pads_rest_on_three():
    """A 4-pad lander with one pad raised rests on the raised pad and the two beside it."""
    lander = get_lander("alhat")  # 4 pads, ring radius 13.5 px
    lay = pad_layout(15.0, 1.5, 4, 10.0)
    h = 0.1
    centre = (30, 30)
    rock = (centre[0] + lay.offsets[0, 0, 0], centre[1] + lay.offsets[0, 0, 1])
    z = _flat_with_rock((61, 61), rock, 0.5, h, "cylinder")
    t = compute_truth(z, GSD, lander, "pads", step_deg=90.0)
    ring_m = np.hypot(*lay.offsets[0, 0]) * GSD
    assert abs(t.slope_deg[centre] - np.degrees(np.arctan(h / (np.sqrt(2) * ring_m)))) < 0.05


@pytest.mark.parametrize("definition", ["plane", "pads"])
def test_invariants(definition):
    lander = get_lander("nova-c")
    z = example_dem(128, GSD, seed=3)[:90, :100].astype(np.float64)
    base = compute_truth(z, GSD, lander, definition)
    # a datum shift changes nothing
    shifted = compute_truth(z + 500.0, GSD, lander, definition)
    np.testing.assert_allclose(shifted.slope_deg, base.slope_deg, atol=1e-3, equal_nan=True)
    np.testing.assert_allclose(shifted.roughness_m, base.roughness_m, atol=2e-4, equal_nan=True)
    # rotating the DEM by 90 degrees rotates the maps
    rot = compute_truth(np.rot90(z).copy(), GSD, lander, definition)
    np.testing.assert_allclose(rot.slope_deg, np.rot90(base.slope_deg), atol=1e-3, equal_nan=True)
    np.testing.assert_allclose(rot.roughness_m, np.rot90(base.roughness_m), atol=2e-4, equal_nan=True)
    np.testing.assert_array_equal(rot.valid, np.rot90(base.valid))
    # scaling GSD, heights and the lander together keeps slope and scales roughness
    big = custom_lander("nova-c", footprint_diameter_m=8.0, pad_diameter_m=0.6)
    scaled = compute_truth(z * 2, GSD * 2, big, definition)
    np.testing.assert_allclose(scaled.slope_deg, base.slope_deg, atol=1e-3, equal_nan=True)
    np.testing.assert_allclose(scaled.roughness_m, 2 * base.roughness_m, atol=4e-4, equal_nan=True)


@pytest.mark.parametrize("definition", ["plane", "pads"])
def test_nodata_holes_and_edges(definition, alhat):
    z = example_dem(128, GSD, seed=5)[:80, :90].copy()
    hole = (slice(40, 44), slice(50, 53))
    z_hole = z.copy()
    z_hole[hole] = np.nan
    t = compute_truth(z_hole, GSD, alhat, definition)
    rows, cols = np.mgrid[0:80, 0:90]
    # expected validity: footprint (r = 15 px) on the grid and clear of the hole
    hole_pix = np.argwhere(np.isnan(z_hole))
    near_hole = np.zeros_like(t.valid)
    for r, c in hole_pix:
        near_hole |= (rows - r) ** 2 + (cols - c) ** 2 <= 15**2
    on_grid = (rows >= 15) & (rows < 65) & (cols >= 15) & (cols < 75)
    np.testing.assert_array_equal(t.valid, on_grid & ~near_hole)
    assert not t.safe[~t.valid].any()
    assert np.isnan(t.slope_deg[~t.valid]).all() and np.isfinite(t.slope_deg[t.valid]).all()
    # valid centres do not depend on what the hole holds: no NaN poisoning
    z_fill = z.copy()
    z_fill[hole] = 1e4
    f = compute_truth(z_fill, GSD, alhat, definition)
    np.testing.assert_allclose(f.slope_deg[t.valid], t.slope_deg[t.valid], atol=1e-4)
    np.testing.assert_allclose(f.roughness_m[t.valid], t.roughness_m[t.valid], atol=1e-5)


def test_shadow_mask_makes_footprint_unsafe():
    lander = custom_lander("nova-c", max_shadow_fraction=0.0)  # any shadow in the footprint
    z = np.zeros((61, 61), np.float32)
    shadow = np.zeros_like(z, dtype=bool)
    shadow[30, 30] = True
    t = compute_truth(z, GSD, lander, "plane", shadow=shadow)
    rows, cols = np.mgrid[0:61, 0:61]
    inside = (rows - 30) ** 2 + (cols - 30) ** 2 <= 20**2
    assert not t.safe[inside & t.valid].any()
    assert t.safe[~inside & t.valid].all()
    # a profile that ignores shadow stays safe
    t2 = compute_truth(z, GSD, custom_lander("nova-c", shadow_is_hazard=False), "plane", shadow=shadow)
    assert t2.safe[t2.valid].all()


def test_shadow_fraction_threshold():
    """nova-c tolerates up to 5 % of its footprint (1257 px at 0.1 m/px) in shadow."""
    lander = get_lander("nova-c")
    assert lander.max_shadow_fraction == 0.05
    z = np.zeros((81, 81), np.float32)
    shadow = np.zeros_like(z, dtype=bool)
    shadow[36:43, 36:43] = True  # 49 px < 5 % of 1257 px: still safe at the centre
    assert compute_truth(z, GSD, lander, "plane", shadow=shadow).safe[40, 40]
    shadow[30:40, 30:49] = True  # now ~ 20 % of the footprint
    assert not compute_truth(z, GSD, lander, "plane", shadow=shadow).safe[40, 40]
