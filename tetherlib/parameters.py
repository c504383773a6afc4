"""Dimensional mission/design parameters ⇄ the two nondimensional parameters (Eq. 7).

The paper's five *system parameters* are the tether tension T₀ (deployer
friction), the effective mass m̄, the separation speed L̇₀ (design
parameters) and the altitude h and tether length L_f (mission parameters).
Eq. (7) folds them into

    T̃₀ = T₀ / (m̄ L_f Ω²)        L̃′₀ = L̇₀ / (Ω L_f)        Ω² = μ / (R_e + h)³ .
"""

import math

from ._validation import (
    FLOAT_TINY,
    RADIUS_MAX_M,
    check_altitude,
    check_nonnegative,
    check_number,
    check_pair,
    check_positive,
)
from .core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M


def orbital_rate(altitude_m, mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """Orbital angular velocity Ω of a circular orbit, rad/s (nomenclature, Ω² = μ/(R_e+h)³).

    Parameters
    ----------
    altitude_m : float
        Orbital altitude h above the surface, m (≥ 0).
    mu_m3ps2 : float
        Gravitational parameter μ, m³/s² (default: the paper's g R_e²).
    earth_radius_m : float
        Earth radius R_e, m.
    """
    earth_radius_m = check_number("earth_radius_m", earth_radius_m, 0.0, RADIUS_MAX_M, low_open=True, high_open=True)
    altitude_m = check_altitude(altitude_m, earth_radius_m=earth_radius_m)
    mu_m3ps2 = check_positive("mu_m3ps2", mu_m3ps2)
    radius = earth_radius_m + altitude_m
    rate = math.sqrt(mu_m3ps2 / radius) / radius  # = √(μ/r³), without forming r³
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ValueError(f"mu_m3ps2 = {mu_m3ps2!r} with an orbit radius of {radius:g} m gives an orbital rate of "
                         f"{rate!r} rad/s, outside the floating-point range")
    return rate


def effective_mass(mass_a_kg, mass_b_kg):
    """Effective mass m̄ = m_A m_B / (m_A + m_B), kg (nomenclature).

    Formed as written wherever the product m_A m_B is a normal float (the bits every result was computed
    with); where it overflows or underflows (masses beyond about 1e154 kg, or below 1e-154 kg), as
    m/(1 + m/M) with m ≤ M the two masses, which neither overflows nor loses m̄ to the underflow.
    """
    mass_a_kg = check_positive("mass_a_kg", mass_a_kg)
    mass_b_kg = check_positive("mass_b_kg", mass_b_kg)
    product = mass_a_kg * mass_b_kg
    if math.isfinite(product) and product >= FLOAT_TINY:
        return product / (mass_a_kg + mass_b_kg)
    small, large = sorted((mass_a_kg, mass_b_kg))
    return small / (1.0 + small / large)


def length_ratio(altitude_m, length_m, earth_radius_m=EARTH_RADIUS_M):
    """ε = L_f/(R_e + h), the tether's length in orbital radii (exact gravity; the paper's model has ε → 0)."""
    altitude_m = check_nonnegative("altitude_m", altitude_m)
    length_m = check_positive("length_m", length_m)
    earth_radius_m = check_positive("earth_radius_m", earth_radius_m)
    return length_m / (earth_radius_m + altitude_m)


def mass_fraction(mass_a_kg, mass_b_kg):
    """m_A/(m_A + m_B) of body A, the end the attitude vector points to (exact gravity)."""
    mass_a_kg = check_positive("mass_a_kg", mass_a_kg)
    mass_b_kg = check_positive("mass_b_kg", mass_b_kg)
    return mass_a_kg / (mass_a_kg + mass_b_kg)


def to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed_mps,
                      mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """Nondimensional separation speed and tension of a configuration (Eq. 7).

    Parameters
    ----------
    altitude_m : float
        Orbital altitude h, m (≥ 0: at or above the surface).
    length_m : float
        Total tether length L_f, m (> 0).
    tension_N : float
        Tether tension T₀ = deployer friction, N (≥ 0).
    mass_kg : float
        Effective mass m̄, kg (> 0); see :func:`effective_mass`.
    speed_mps : float
        Initial separation speed L̇₀, m/s (> 0).
    mu_m3ps2, earth_radius_m : float, optional
        Gravitational parameter and Earth radius (defaults reproduce Eq. 8).

    Returns
    -------
    lp0 : float
        L̃′₀ = L̇₀ / (Ω L_f).
    tension : float
        T̃₀ = T₀ / (m̄ L_f Ω²).
    """
    omega = orbital_rate(altitude_m, mu_m3ps2, earth_radius_m)
    length_m = check_positive("length_m", length_m)
    tension_N = check_nonnegative("tension_N", tension_N)
    mass_kg = check_positive("mass_kg", mass_kg)
    speed_mps = check_positive("speed_mps", speed_mps)
    lp0 = _finite_ratio("L'0 = speed_mps / (orbital rate x length_m)", speed_mps, omega * length_m)
    tension = _finite_ratio("T0 = tension_N / (mass_kg x length_m x orbital rate^2)", tension_N / mass_kg,
                            length_m * omega * omega)
    if lp0 == 0.0:
        raise ValueError(f"L'0 = speed_mps / (orbital rate x length_m) underflows to 0 (speed_mps={speed_mps!r}, "
                         f"length_m={length_m!r}): outside the floating-point range")
    return lp0, tension


def _finite_ratio(what, numerator, denominator):
    """numerator / denominator as a finite float, else a one-line ``ValueError`` saying ``what`` overflowed."""
    try:
        value = numerator / denominator
    except (OverflowError, ZeroDivisionError):
        value = math.inf
    if not math.isfinite(value):
        raise ValueError(f"{what} overflows (numerator {numerator!r}, denominator {denominator!r}): "
                         "outside the floating-point range")
    return value


def to_nondimensional_drag(drag_kgpm, length_m, mass_kg):
    """Nondimensional quadratic deployer friction k̃ = k L_f / m̄.

    With T = T₀ + k L̇² and L̇ = Ω L_f L̃′, T/(m̄ L_f Ω²) = T̃₀ + (k L_f / m̄) L̃′².
    """
    drag_kgpm = check_nonnegative("drag_kgpm", drag_kgpm)
    length_m = check_positive("length_m", length_m)
    mass_kg = check_positive("mass_kg", mass_kg)
    return _finite_ratio("k = drag_kgpm x length_m / mass_kg", drag_kgpm * length_m, mass_kg)


def to_dimensional(lp0, tension, altitude_m, length_m, mass_kg,
                   mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """Invert Eq. (7): the tension and separation speed that give (L̃′₀, T̃₀).

    Parameters
    ----------
    lp0, tension : float
        Nondimensional separation speed L̃′₀ (> 0) and tension T̃₀ (≥ 0).
    altitude_m, length_m, mass_kg : float
        Orbital altitude h (m), tether length L_f (m), effective mass m̄ (kg).

    Returns
    -------
    tension_N : float
        T₀ = T̃₀ m̄ L_f Ω², N.
    speed_mps : float
        L̇₀ = L̃′₀ Ω L_f, m/s.
    """
    lp0, tension = check_pair(lp0, tension)
    omega = orbital_rate(altitude_m, mu_m3ps2, earth_radius_m)
    length_m = check_positive("length_m", length_m)
    mass_kg = check_positive("mass_kg", mass_kg)
    return tension * mass_kg * length_m * omega**2, lp0 * omega * length_m
