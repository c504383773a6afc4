"""Constants, Eq. (7) conversions and the two forms of the equations of motion."""

import math

import numpy as np
import pytest

import tetherlib
from tetherlib.core.equations import cartesian_from_spherical, rhs, rhs_cartesian


def test_constants_reproduce_eq8():
    # Eq. (8): h = 1200 km, L_f = 3 km gives L_f Ω² = 0.0027482 and Ω L_f = 2.8714.
    omega = tetherlib.orbital_rate(1200e3)
    assert round(3000 * omega**2, 7) == 0.0027482
    assert round(3000 * omega, 4) == 2.8714


def test_nomenclature_G_and_Me_do_not_reproduce_eq8():
    # The reason the library uses μ = g R_e² (see tetherlib.core.constants).
    from tetherlib.core.constants import EARTH_MASS_PAPER_KG, NEWTON_G_PAPER
    omega = tetherlib.orbital_rate(1200e3, mu_m3ps2=NEWTON_G_PAPER * EARTH_MASS_PAPER_KG)
    assert round(3000 * omega**2, 7) != 0.0027482


def test_nondimensional_ranges_of_section_v():
    # Section V: T̃0 ∈ [0.21343, 218.31], L̃'0 ∈ [0.25929, 62.87] from the dimensional ranges.
    low = tetherlib.to_nondimensional(300e3, 10_000, 0.050, 17.5, 3.0)
    high = tetherlib.to_nondimensional(1200e3, 100, 0.200, 10.0, 6.0)
    assert low[1] == pytest.approx(0.21343, abs=5e-5)
    assert high[1] == pytest.approx(218.31, rel=1e-4)  # we get 218.32: 0.006 % off the print
    assert low[0] == pytest.approx(0.25929, abs=5e-5)
    # The paper prints 62.87; Eq. (7) with its own constants gives 62.69 (0.29 % lower),
    # the only one of the four bounds that is off by more than rounding.
    assert high[0] == pytest.approx(62.87, rel=3e-3)


def test_case_study_b_design():
    # Section VI.B: (L̃'0, T̃0) = (2, 1.4) at h = 1200 km, L_f = 3 km, m̄ = 17.5 kg
    # gives L̇0 = 5.75 m/s and T0 = 67.3 mN.
    tension_N, speed_mps = tetherlib.to_dimensional(2.0, 1.4, 1200e3, 3000, 17.5)
    assert speed_mps == pytest.approx(5.75, abs=0.01)
    assert tension_N * 1e3 == pytest.approx(67.3, abs=0.05)


def test_round_trip_and_effective_mass():
    lp0, tension = tetherlib.to_nondimensional(800e3, 4000, 0.12, 14.0, 4.2)
    tension_N, speed_mps = tetherlib.to_dimensional(lp0, tension, 800e3, 4000, 14.0)
    assert tension_N == pytest.approx(0.12, rel=1e-14)
    assert speed_mps == pytest.approx(4.2, rel=1e-14)
    # 70 kg total, 12 kg minimum body: m̄ ∈ [10, 17.5] kg (Section IV).
    assert tetherlib.effective_mass(12, 58) == pytest.approx(10.0, abs=0.06)
    assert tetherlib.effective_mass(35, 35) == 17.5


def test_nondimensional_drag_definition():
    # T/(m̄ L_f Ω²) = T̃0 + k̃ L̃'² with k̃ = k L_f / m̄.
    k, length_m, mass = 0.3, 2000.0, 12.0
    omega = tetherlib.orbital_rate(700e3)
    speed = 4.0
    drag = tetherlib.to_nondimensional_drag(k, length_m, mass)
    lp = speed / (omega * length_m)
    assert k * speed**2 / (mass * length_m * omega**2) == pytest.approx(drag * lp**2, rel=1e-13)


def _spherical_state(rng):
    return (rng.uniform(0.01, 1.0), rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-2, 2),
            rng.uniform(-1.4, 1.4), rng.uniform(-2, 2))


@pytest.mark.parametrize("drag", [0.0, 0.7])
def test_cartesian_form_is_the_same_model(drag):
    """d/dt of the Cartesian image of a state moving by Eqs. (4)–(6) equals the Cartesian RHS."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        state = _spherical_state(rng)
        tension = rng.uniform(0.1, 5)
        derivative = rhs(state, tension, drag)
        eps = 1e-6
        forward = cartesian_from_spherical(tuple(s + eps * d for s, d in zip(state, derivative)))
        backward = cartesian_from_spherical(tuple(s - eps * d for s, d in zip(state, derivative)))
        numeric = (np.array(forward) - np.array(backward)) / (2 * eps)
        np.testing.assert_allclose(numeric, rhs_cartesian(cartesian_from_spherical(state), tension, drag),
                                   rtol=1e-7, atol=1e-7)


def test_spherical_rhs_follows_eq_4_to_6():
    # Independent transcription of Eqs. (4)–(6) (with 3cos²θ in Eq. 6).
    rng = np.random.default_rng(2)
    for _ in range(20):
        L, Lp, th, thp, ph, php = _spherical_state(rng)
        T = rng.uniform(0.1, 5)
        expected = (
            Lp,
            L * ((thp + 1) ** 2 * math.cos(ph) ** 2 + php**2 + 3 * math.cos(th) ** 2 * math.cos(ph) ** 2 - 1) - T,
            thp,
            2 * (thp + 1) * php * math.tan(ph) - 2 * Lp / L * (thp + 1) - 3 * math.cos(th) * math.sin(th),
            php,
            -2 * Lp / L * php - ((thp + 1) ** 2 + 3 * math.cos(th) ** 2) * math.cos(ph) * math.sin(ph),
        )
        np.testing.assert_allclose(rhs((L, Lp, th, thp, ph, php), T, 0.0), expected, rtol=1e-13, atol=1e-13)
