"""Synthetic terrain against its published models: counts per bin within Poisson tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from hdabench.synth.craters import (
    CraterPopulation,
    cumulative,
    equilibrium_cumulative,
    neukum_n1km,
    npf_cumulative,
    pike_depth_m,
    pike_rim_height_m,
    sample_diameters,
    stamp_crater,
)
from hdabench.synth.fractal import fractal_surface, rms_slope_deg
from hdabench.synth.rocks import cumulative_number, fractional_area, golombek_q, stamp_rock
from hdabench.synth.terrain import TerrainClass, generate_terrain
from hdabench.util.errors import InputError


def _check_bins(diam, cum, edges, area):
    counts, _ = np.histogram(diam, bins=edges)
    n = np.asarray(cum(edges), dtype=np.float64)
    expected = area * (n[:-1] - n[1:])
    for obs, exp in zip(counts, expected, strict=True):
        assert abs(obs - exp) <= 4 * np.sqrt(exp) + 2, (obs, exp)
    return counts, expected


@pytest.mark.parametrize("k", [0.005, 0.02, 0.08])
def test_rock_counts_follow_golombek_rapp(k):
    rng = np.random.default_rng(int(k * 1e4))
    area = 4e4
    edges = np.geomspace(0.15, 3.0, 9)
    d = sample_diameters(lambda x: cumulative_number(x, k), 0.15, 3.0, area, rng)
    _check_bins(d, lambda x: cumulative_number(x, k), edges, area)
    # the model's own definition: area fraction covered by rocks in [0.15, 3] m
    frac = np.sum(np.pi * d**2 / 4) / area
    expected = fractional_area(0.15, k) - fractional_area(3.0, k)
    assert abs(frac - expected) < 0.15 * expected + 1e-4


def test_golombek_q_and_closed_form():
    assert golombek_q(0.1) == pytest.approx(1.79 + 1.52)
    # N(>=D) from the closed form equals the numerical integral of n(D)
    from scipy.integrate import quad

    k, q = 0.05, golombek_q(0.05)
    num, _ = quad(lambda x: 4 * k * q * np.exp(-q * x) / (np.pi * x**2), 0.3, 50)
    assert cumulative_number(0.3, k) == pytest.approx(num, rel=1e-6)


@pytest.mark.parametrize(("fraction", "age"), [(0.2, 3.5), (1.0, 3.8), (0.05, 1.0)])
def test_crater_counts_follow_the_sfd(fraction, age):
    pop = CraterPopulation(fraction, age, 0.5, 60.0)
    rng = np.random.default_rng(7)
    area = 3e4
    d = sample_diameters(lambda x: cumulative(pop, x), 0.5, 60.0, area, rng)
    _check_bins(d, lambda x: cumulative(pop, x), np.geomspace(0.5, 60.0, 10), area)


def test_sfd_pieces():
    # Neukum et al. (2001): N(>=1 km) = 10^a0 per km^2 at 1 Gyr
    assert npf_cumulative(1000.0, 1.0) * 1e6 == pytest.approx(neukum_n1km(1.0), rel=1e-9)
    assert neukum_n1km(1.0) == pytest.approx(10**-3.0876, rel=1e-6)  # exponential term is tiny at 1 Gyr
    # Trask equilibrium: N(>=1 m) = 10^-1.1 per m^2
    assert equilibrium_cumulative(1.0) == pytest.approx(10**-1.1)
    pop = CraterPopulation(1.0, 3.5, 0.5, 60.0)
    d = np.geomspace(0.5, 60, 50)
    n = cumulative(pop, d)
    assert np.all(np.diff(n) < 0)


def test_fresh_crater_matches_pike():
    z = np.zeros((400, 400), np.float32)
    depth = stamp_crater(z, 200.0, 200.0, 20.0, 0.1, floor_frac=0.2, degrade=0.0)
    assert depth == pytest.approx(pike_depth_m(20.0), rel=0.01)
    assert -z[200, 200] == pytest.approx(pike_depth_m(20.0), rel=0.01)
    assert z.max() == pytest.approx(pike_rim_height_m(20.0), rel=0.05)
    # diffusion makes craters shallower, monotonically, and leaves the far field flat
    depths = [
        stamp_crater(np.zeros_like(z), 200.0, 200.0, 20.0, 0.1, 0.2, degrade=g) for g in (0.1, 0.2, 0.3)
    ]
    assert depth > depths[0] > depths[1] > depths[2]
    z3 = np.zeros((1000, 1000), np.float32)
    stamp_crater(z3, 500.0, 500.0, 20.0, 0.1, 0.2, degrade=0.2)
    rows, cols = np.mgrid[0:1000, 0:1000]
    far = np.hypot(rows - 500, cols - 500) > 300  # beyond 3 radii
    assert np.abs(z3[far]).max() < 0.01


def test_rock_height_is_half_diameter():
    z = np.zeros((50, 50), np.float32)
    h = stamp_rock(z, 25.0, 25.0, 0.8, 0.1)
    assert h == pytest.approx(0.4) and z.max() == pytest.approx(0.4, rel=1e-3)


def test_fractal_rms_slope_and_determinism():
    z = fractal_surface((256, 256), 0.1, 6.0, 0.8, np.random.default_rng(3))
    assert rms_slope_deg(z, 0.1) == pytest.approx(6.0, rel=1e-3)
    z2 = fractal_surface((256, 256), 0.1, 6.0, 0.8, np.random.default_rng(3))
    np.testing.assert_array_equal(z, z2)


def test_terrain_labels_every_rock_and_crater():
    tc = TerrainClass("t", 2.0, 0.8, CraterPopulation(0.3, 3.5, 1.0, 20.0), rock_k=0.04)
    size, gsd = 512, 0.1
    ter = generate_terrain(tc, size, gsd, np.random.default_rng(5))
    expected_rocks = (size * gsd) ** 2 * (cumulative_number(0.15, 0.04) - cumulative_number(2.0, 0.04))
    assert abs(len(ter.rocks) - expected_rocks) < 4 * np.sqrt(expected_rocks)
    assert (ter.rocks.diameter_m >= 0.15).all()  # nothing below 1.5 px
    np.testing.assert_allclose(ter.rocks.size_m, 0.5 * ter.rocks.diameter_m)
    assert len(ter.craters) > 10 and (ter.craters.size_m > 0).all()


def test_mars_production_function_and_chronology():
    # Ivanov (2001) PF with Hartmann & Neukum (2001) chronology: N(>=1 km) per km^2
    assert npf_cumulative(1000.0, 1.0, "mars") * 1e6 == pytest.approx(10**-3.384, rel=1e-3)
    n35 = 2.68e-14 * (np.exp(6.93 * 3.5) - 1.0) + 4.13e-4 * 3.5
    assert neukum_n1km(3.5, "mars") == pytest.approx(n35, rel=1e-12)
    with pytest.raises(InputError, match="15 m"):
        npf_cumulative(10.0, 1.0, "mars")  # below the Martian PF's range
    pop = CraterPopulation(0.1, 3.5, 0.5, 60.0, body="mars")
    d = np.geomspace(0.5, 60, 200)
    n = cumulative(pop, d)
    assert np.all(np.diff(n) < 0)
    at = cumulative(pop, np.array([15.0 * (1 - 1e-9), 15.0]))
    assert at[0] == pytest.approx(at[1], rel=1e-6)  # continuous where the PF takes over
    with pytest.raises(InputError, match="venus"):
        cumulative(CraterPopulation(0.1, 3.5, 0.5, 60.0, body="venus"), d)
