"""Section V: parameter ranges and the dimensional check of Eq. (7) (studies.nondimensional)."""

import math

import numpy as np
import pytest

import tetherlib
from tetherlib.core import equations
from tetherlib.core.stepper import FULL, STOPPED
from studies import nondimensional as dimensional
from studies.paper import GRID_LP0, GRID_TENSION, TABLE_1


def test_ranges_match_the_paper():
    # Section V prints T̃0 ∈ [0.21343, 218.31] and L̃'0 ∈ [0.25929, 62.87].
    ranges = dimensional.parameter_ranges()
    assert ranges.tension[0] == pytest.approx(0.21343, rel=1e-4)
    assert ranges.tension[1] == pytest.approx(218.31, rel=1e-4)
    assert ranges.lp0[0] == pytest.approx(0.25929, rel=1e-4)
    # The printed upper bound 62.87 is 0.29 % off: see the next test.
    assert ranges.lp0[1] == pytest.approx(62.69, abs=0.005)
    assert ranges.tension_corners[1]["altitude_m"] == 1200e3 and ranges.tension_corners[1]["length_m"] == 100.0
    assert ranges.lp0_corners[0]["altitude_m"] == 300e3 and ranges.lp0_corners[0]["length_m"] == 10_000.0


@pytest.mark.parametrize("mu, radius", [(tetherlib.EARTH_MU_M3PS2, tetherlib.EARTH_RADIUS_M),
                                        (6.6742e-11 * 5.98e24, 6_378_000.0), (3.986004418e14, 6_378_137.0)])
def test_upper_bounds_are_tied_whatever_the_constants(mu, radius):
    # At the corner (h = 1200 km, L_f = 100 m): L̃'0² / T̃0 = m̄ L̇0² / (T0 L_f) = 10·36/(0.2·100) = 18.
    ranges = dimensional.parameter_ranges(mu_m3ps2=mu, earth_radius_m=radius)
    assert ranges.lp0[1] ** 2 / ranges.tension[1] == pytest.approx(18.0, rel=1e-12)
    assert math.sqrt(18.0 * 218.31) < 62.87 - 0.15


def test_altitude_for_orbital_rate_inverts_orbital_rate():
    for altitude in (0.0, 300e3, 1200e3, 35_786e3):
        assert dimensional.altitude_for_orbital_rate(tetherlib.orbital_rate(altitude)) == pytest.approx(
            altitude, abs=1e-6)


@pytest.mark.parametrize("count", [2, 3, 4, 6, 10, 29, 30, 40])
def test_grid_subset(count):
    chosen = dimensional.grid_subset(GRID_TENSION, count, keep=(1.1, 1.4))
    assert chosen.size == min(count, GRID_TENSION.size)
    assert np.all(np.diff(chosen) > 0) and np.all(np.isin(chosen, GRID_TENSION))
    assert chosen[0] == GRID_TENSION[0] and chosen[-1] == GRID_TENSION[-1]
    if count >= 4:
        assert 1.1 in chosen and 1.4 in chosen
    assert 2.0 in dimensional.grid_subset(GRID_LP0, max(count, 3), keep=(2.0,))
    with pytest.raises(ValueError):
        dimensional.grid_subset(GRID_TENSION, count, keep=(1.15,))


def test_polar_threshold_is_the_closed_form():
    # peak length of the polar IP: −T̃0 + √((L̃0 + T̃0)² + L̃'0²) = 1 exactly at the threshold.
    for tension in (0.0, 0.1, 1.4, 220.0):
        lp0 = dimensional.polar_threshold(tension)
        assert tetherlib.polar_final_length(lp0 * (1 + 1e-12), tension, 1e-5) == pytest.approx(1.0, abs=1e-9)
        assert tetherlib.polar_final_length(lp0 * 0.999, tension, 1e-5) < 1.0
    assert dimensional.polar_threshold(220.0) == pytest.approx(21.0, abs=1e-3)


def test_dimensional_rhs_is_the_scaled_nondimensional_rhs():
    # Eqs. (1)–(3) in SI = Eqs. (4)–(6) with L = L_f L̃, t = t̃/Ω, T0/m̄ = T̃0 L_f Ω².
    rng = np.random.default_rng(1)
    omega, length = tetherlib.orbital_rate(700e3), 4200.0
    for _ in range(20):
        tension = rng.uniform(0, 5)
        nondimensional = (rng.uniform(0.01, 1), rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-1, 1),
                          rng.uniform(-1.5, 1.5), rng.uniform(-1, 1))
        si = [nondimensional[0] * length, nondimensional[1] * length * omega, nondimensional[2],
              nondimensional[3] * omega, nondimensional[4], nondimensional[5] * omega]
        derivative = dimensional.dimensional_rhs(0.0, si, omega, tension * length * omega**2)
        expected = equations.rhs(nondimensional, tension, 0.0)
        scale = [length * omega, length * omega**2, omega, omega**2, omega, omega**2]
        np.testing.assert_allclose(np.array(derivative) / scale, expected, rtol=1e-12, atol=1e-12)


def test_pole_follows_the_closed_form():
    # φ0 = 90°: L̈ = −Ω² L − T0/m̄; the run stops where L = −T̃0 + √((L̃0 + T̃0)² + L̃'0²) (in units of L_f).
    configuration = TABLE_1[0]
    lp0, tension = configuration.nondimensional
    final, outcome, _, _ = dimensional.dimensional_deployment(
        configuration.altitude_m, configuration.length_m, configuration.tension_N, configuration.mass_kg,
        configuration.speed_mps, 30.0, 90.0)
    assert outcome == STOPPED
    assert final == pytest.approx(tetherlib.polar_final_length(lp0, tension, 1e-5), abs=1e-8)


def test_same_nondimensional_pair_same_deployment():
    # Section V: two very different systems with the same (L̃'0, T̃0) deploy identically,
    # and as the library's nondimensional map says.
    configuration = TABLE_1[4]                       # 75 mN, 17.5 kg, 4 m/s at 1200 km, 2.85 km (Fig. 8)
    lp0, tension = configuration.nondimensional
    tension_b, speed_b = tetherlib.to_dimensional(lp0, tension, 400e3, 10_000.0, 50.0)
    angles = tetherlib.attitude_grid(30.0)
    a = dimensional.dimensional_map(configuration.altitude_m, configuration.length_m, configuration.tension_N,
                                    configuration.mass_kg, configuration.speed_mps, angles)
    b = dimensional.dimensional_map(400e3, 10_000.0, tension_b, 50.0, speed_b, angles)
    library = tetherlib.deployment_map(lp0, tension, 30.0)
    assert a.lp0 == pytest.approx(b.lp0, rel=1e-12) and a.tension == pytest.approx(b.tension, rel=1e-12)
    assert np.all(a.outcome == b.outcome) and np.all(a.outcome == library.outcome)
    assert np.any(a.outcome == FULL) and np.any(a.outcome == STOPPED)
    np.testing.assert_allclose(a.final_length, b.final_length, atol=1e-9)
    np.testing.assert_allclose(a.final_length, library.final_length, atol=1e-6)
    np.testing.assert_allclose(a.final_time_s * a.omega_radps, b.final_time_s * b.omega_radps, atol=1e-8)
    assert a.average_deployment == pytest.approx(library.average_deployment, abs=1e-4)


def test_a_different_pair_gives_a_different_map():
    # The check can fail: changing the speed alone changes L̃'0 and the map.
    configuration = TABLE_1[4]
    angles = np.array([-30.0, 0.0, 30.0])
    slow = dimensional.dimensional_map(configuration.altitude_m, configuration.length_m, configuration.tension_N,
                                       configuration.mass_kg, configuration.speed_mps, angles)
    fast = dimensional.dimensional_map(configuration.altitude_m, configuration.length_m, configuration.tension_N,
                                       configuration.mass_kg, 1.2 * configuration.speed_mps, angles)
    assert np.max(np.abs(slow.final_length - fast.final_length)) > 0.05


def test_transition_readers_on_a_small_sweep():
    lp0 = np.array([0.5, 1.0, 2.0, 4.0, 8.0])
    tension = np.array([0.5, 2.0, 8.0, 30.0])
    grid = tetherlib.sweep(lp0, tension, step_deg=30, progress=False, cache=False)
    speeds = dimensional.transition_speeds(grid)
    for i, t in enumerate(tension):
        # PFD = 100 % from the first L̃'0 above the polar threshold (the orbit-normal IP deploys last).
        above = lp0[lp0 >= dimensional.polar_threshold(t)]
        assert speeds["full"][i] == (above[0] if above.size else np.nan) or (np.isnan(speeds["full"][i]) and not above.size)
        assert speeds["ad_10"][i] <= speeds["ad_50"][i] <= speeds["full"][i] or np.isnan(speeds["full"][i])
    dark, white = dimensional.triangle_shares(grid, "AD", dark_below=101.0)
    assert dark == 100.0 and 0.0 <= white <= 100.0
    with pytest.raises(ValueError):
        dimensional.triangle_shares(grid, "XY")
