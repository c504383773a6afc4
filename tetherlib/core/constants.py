"""Physical constants, stated once.

The paper's nomenclature lists ``G = 6.6742e-11`` and ``M_e = 5.98e24 kg`` but
leaves the Earth radius blank.  Those two values do **not** reproduce the
numbers the paper prints in Eq. (8) (``L_f Ω² = 0.0027482`` and
``Ω L_f = 2.8714`` for h = 1200 km, L_f = 3 km); the nomenclature's other
entry, ``g = 9.8 m/s²``, does: with ``μ = g R_e²`` and ``R_e = 6378 km`` both
printed numbers come out to every printed digit.  The library therefore uses

* ``STANDARD_GRAVITY_MPS2 = 9.8`` (paper, nomenclature),
* ``EARTH_RADIUS_M = 6 378 000`` (equatorial radius, rounded to the km, as
  used in the paper; IERS/WGS-84 give 6 378 137 m),
* ``EARTH_MU_M3PS2 = g R_e²`` (= 3.986 53e14 m³/s²).

The IERS/WGS-84 value ``3.986 004 418e14 m³/s²`` differs from this by 0.013 %,
which moves Ω by 0.007 %: irrelevant for deployment, but available as
:data:`EARTH_MU_WGS84_M3PS2` for users who want it.  ``tests/test_model.py``
checks the defaults against Eq. (8).
"""

STANDARD_GRAVITY_MPS2 = 9.8
"""Surface gravity g used by the paper (nomenclature), m/s²."""

EARTH_RADIUS_M = 6_378_000.0
"""Earth radius R_e, m (paper's value, reproduces Eq. 8)."""

EARTH_MU_M3PS2 = STANDARD_GRAVITY_MPS2 * EARTH_RADIUS_M**2
"""Earth's gravitational parameter μ = g R_e², m³/s² (reproduces Eq. 8)."""

EARTH_MU_WGS84_M3PS2 = 3.986004418e14
"""IERS/WGS-84 gravitational parameter of the Earth, m³/s² (for comparison)."""

NEWTON_G_PAPER = 6.6742e-11
"""Universal gravitational constant as printed in the paper's nomenclature, m³/(kg s²)."""

EARTH_MASS_PAPER_KG = 5.98e24
"""Mass of the Earth as printed in the paper's nomenclature, kg."""

TOTAL_MASS_PAPER_KG = 70.0
"""Total end-body mass assumed throughout the paper, kg."""

MINIMUM_BODY_MASS_PAPER_KG = 12.0
"""Smallest end-body mass allowed in the paper, kg."""

INITIAL_LENGTH = 1e-5
"""Default initial nondimensional length L̃(0) (paper: "L(0) ≈ 1e-5", unit unstated)."""
