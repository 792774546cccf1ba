"""Rendering: photometry formulas, cast-shadow geometry, sensor model."""

from __future__ import annotations

import numpy as np
import pytest

from hdabench.render.photometry import mcewen_l, reflectance
from hdabench.render.sensor import Sensor, expose
from hdabench.render.shadows import cast_shadows
from hdabench.util.errors import InputError


def test_flat_plane_radiance_equals_formula():
    z = np.zeros((20, 20))
    for inc in (30.0, 60.0, 80.0):
        mu0 = np.cos(np.radians(inc))
        lam = reflectance(z, 0.1, inc, 123.0, "lambert", 0.12)
        assert lam == pytest.approx(0.12 * mu0, rel=1e-6)
        ll = reflectance(z, 0.1, inc, 123.0, "lunar-lambert", 0.12)
        w = 1 - 0.019 * inc + 0.242e-3 * inc**2 - 1.46e-6 * inc**3
        assert ll == pytest.approx(0.12 * (2 * w * mu0 / (mu0 + 1) + (1 - w) * mu0), rel=1e-6)
    assert mcewen_l(0.0) == 1.0


@pytest.mark.parametrize("az", [0.0, 90.0, 200.0])
def test_tilted_facet_towards_and_away_from_sun(az):
    tilt, inc = 10.0, 70.0
    rows, cols = np.mgrid[0:30, 0:30]
    x, y = cols * 0.1, -rows * 0.1
    a = np.radians(az)
    # facet rising away from the sun: its normal leans towards the sun
    z = -np.tan(np.radians(tilt)) * (x * np.sin(a) + y * np.cos(a))
    r = reflectance(z, 0.1, inc, az, "lambert", 1.0)[10:20, 10:20]
    assert r == pytest.approx(np.cos(np.radians(inc - tilt)), rel=1e-4)
    r2 = reflectance(-z, 0.1, inc, az, "lambert", 1.0)[10:20, 10:20]
    assert r2 == pytest.approx(np.cos(np.radians(inc + tilt)), rel=1e-4)
    ll = reflectance(z, 0.1, inc, az, "lunar-lambert", 1.0)[15, 15]
    mu0, mu, w = np.cos(np.radians(inc - tilt)), np.cos(np.radians(tilt)), mcewen_l(inc)
    assert ll == pytest.approx(2 * w * mu0 / (mu0 + mu) + (1 - w) * mu0, rel=1e-4)


@pytest.mark.parametrize("elev", [5.0, 10.0, 20.0])
@pytest.mark.parametrize("az", [90.0, 270.0, 0.0, 180.0])
def test_step_shadow_length(elev, az):
    """A wall of height h casts a shadow of h / tan(elevation) behind it."""
    n, h, gsd = 400, 0.5, 0.1
    z = np.zeros((n, n))
    # plateau on the sun's side of the grid centre
    if az == 90.0:
        z[:, n // 2 :] = h
    elif az == 270.0:
        z[:, : n // 2] = h
    elif az == 0.0:
        z[: n // 2, :] = h
    else:
        z[n // 2 :, :] = h
    s = cast_shadows(z, gsd, 90.0 - elev, az)
    line = s[n // 2 + 7, :] if az in (90.0, 270.0) else s[:, n // 2 + 7]
    expected_px = h / np.tan(np.radians(elev)) / gsd
    assert abs(line.sum() - expected_px) <= 1.0
    assert not s[z == h].any()  # the plateau itself is lit


@pytest.mark.parametrize("az", [45.0, 90.0, 250.0])
def test_boulder_shadow_points_away_from_sun(az):
    n = 120
    rows, cols = np.mgrid[0:n, 0:n]
    z = 0.3 * np.sqrt(np.clip(1 - ((rows - 60) ** 2 + (cols - 60) ** 2) / 25.0, 0, None))
    s = cast_shadows(z, 0.1, 80.0, az)
    ys, xs = np.nonzero(s)
    assert len(xs) > 10
    # mean shadow offset in (east, north) points opposite to the sun azimuth
    east, north = xs.mean() - 60, -(ys.mean() - 60)
    sun = np.array([np.sin(np.radians(az)), np.cos(np.radians(az))])
    assert np.dot([east, north], sun) < -0.8 * np.hypot(east, north)


def test_sensor_is_seeded_and_noisy():
    flat = np.full((200, 200), 0.1)
    sensor = Sensor(blur_px=0.0)
    a = expose(flat, sensor, np.random.default_rng(1))
    b = expose(flat, sensor, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    e = 0.1 / sensor.exposure_if * sensor.full_well_e
    assert a.mean() == pytest.approx(e / sensor.full_well_e, rel=0.01)
    sigma_dn = np.sqrt(e + sensor.read_noise_e**2) / sensor.full_well_e
    assert a.std() == pytest.approx(sigma_dn, rel=0.05)
    levels = np.unique(np.rint(a * (2**sensor.bits - 1)))
    assert np.allclose(levels, np.round(levels))
    with pytest.raises(InputError):
        Sensor(bits=20)
