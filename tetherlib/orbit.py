"""An eccentric orbit of the centre of mass: its checks, and the change of variable between t̃ and ν.

The paper's centre of mass moves on a circle at the constant rate Ω.  On a Keplerian ellipse of eccentricity e
the orbital frame (x up along the centre of mass's radius vector, z the orbit normal, y = z × x) turns at the
true anomaly's rate ν̇, which varies around the orbit.  The library keeps one unit of time for every orbit:
the **mean motion** n = √(μ/a³) (a the semi-major axis), t̃ = n t, so that (Eq. 7 with Ω → n)

    L̃′₀ = L̇₀/(n L_f),        T̃₀ = T₀/(m̄ L_f n²)

mean for an eccentric orbit what they mean for a circular one, and e = 0 is the paper's model.  t̃ is then the
mean anomaly elapsed since the release, and ν̇/n = (1 + e cos ν)²/(1 − e²)^{3/2}.

The eccentric models (:func:`tetherlib.core.equations.rhs_eccentric`, ``rhs_eccentric_exact``) integrate in the
true anomaly (′ = d/dν): the release speed goes in as dL̃/dν (:func:`release_speed`), and the times and rates
that come out are turned back into t̃ by Kepler's equation (:func:`from_anomaly`).  The release is at rest in the
orbital frame apart from the payout (θ̇₀ = φ̇₀ = 0 there), at true anomaly ν₀ measured from perigee.

A dimensional orbit is given by its perigee altitude h_p and e (r_p = R_e + h_p, a = r_p/(1 − e)), or by its
perigee and apogee altitudes (:func:`eccentricity_of`); the perigee must clear the atmosphere,
:data:`PERIGEE_ALTITUDE_MIN_M`.
"""

import math

import numpy as np

from ._validation import SQRT_MAX_SIXTH, UNITS_M, check_altitude, check_kernel_range, check_number
from .core.constants import EARTH_RADIUS_M

ECCENTRICITY_MAX = 1.0
"""e lies in [0, 1): a closed orbit (e = 1 is a parabola)."""

PERIGEE_ALTITUDE_MIN_M = 100e3
"""The lowest perigee altitude accepted for a dimensional orbit: the Kármán line, 100 km, the conventional edge of
the atmosphere.  Below it the drag of one perigee pass is no longer small against the tidal forces the models
keep, and none of them has drag."""

EXACT_GRAVITY_BOUND = 55.0
"""The bound on the exact-gravity terms per unit L̃ at the release on a circular orbit (see
:func:`tetherlib._validation.kernel_limits`); on an ellipse they are divided by k = 1 + e cos ν₀."""


def check_orbit(eccentricity, true_anomaly_deg):
    """``(e, ν₀ in degrees)`` checked: e in [0, 1), ν₀ in [−360, 360] given as [0, 360).

    A circular orbit has no perigee, so ν₀ ≠ 0 with e = 0 is an error (the result would not depend on it),
    as a setting of another model is elsewhere.
    """
    eccentricity = check_number("eccentricity", eccentricity, 0.0, ECCENTRICITY_MAX, high_open=True)
    anomaly = check_number("true_anomaly_deg", true_anomaly_deg, -360.0, 360.0)
    if eccentricity == 0.0 and anomaly != 0.0:
        raise ValueError(f"true_anomaly_deg applies only to an eccentric orbit (eccentricity > 0; a circular orbit "
                         f"has no perigee), got {true_anomaly_deg!r}")
    return eccentricity, anomaly % 360.0 + 0.0


def anomaly_rate(eccentricity, anomaly):
    """dν/dt̃ = ν̇/n = (1 + e cos ν)²/(1 − e²)^{3/2} at the true anomaly ν (rad; arrays welcome)."""
    latus = (1.0 - eccentricity) * (1.0 + eccentricity)
    k = 1.0 + eccentricity * np.cos(anomaly)
    return k * k / (latus * np.sqrt(latus))


def release_speed(lp0, eccentricity, anomaly):
    """dL̃/dν at the release at true anomaly ``anomaly`` (rad) of a separation speed L̃′₀ = dL̃/dt̃: L̃′₀/(ν̇/n)."""
    return lp0 / anomaly_rate(eccentricity, anomaly)


def mean_anomaly(eccentricity, anomaly):
    """The mean anomaly M(ν) = E − e sin E, continuous in ν (one turn of ν adds 2π), rad.

    E = 2 atan2(√(1 − e) sin(ν/2), √(1 + e) cos(ν/2)) on the turn [−π, π) that holds ν.
    """
    anomaly = np.asarray(anomaly, dtype=float)
    turns = np.floor((anomaly + math.pi) / (2.0 * math.pi))
    half = 0.5 * (anomaly - 2.0 * math.pi * turns)
    eccentric = 2.0 * np.arctan2(math.sqrt(1.0 - eccentricity) * np.sin(half),
                                 math.sqrt(1.0 + eccentricity) * np.cos(half))
    return eccentric - eccentricity * np.sin(eccentric) + 2.0 * math.pi * turns


def elapsed_time(eccentricity, anomaly, swept):
    """t̃ = n t from the true anomaly ``anomaly`` to ``anomaly + swept`` (rad): Kepler's equation."""
    return mean_anomaly(eccentricity, anomaly + swept) - mean_anomaly(eccentricity, anomaly)


def from_anomaly(eccentricity, anomaly, swept, states):
    """Times and Cartesian states of an eccentric model, from the true anomaly to t̃.

    Parameters
    ----------
    eccentricity, anomaly : float
        e and ν₀ (rad) of the run.
    swept : array_like
        ν − ν₀ at each point (the integrator's independent variable).
    states : array_like, shape (..., 6)
        ``(x, y, z, dx/dν, dy/dν, dz/dν)`` at the same points.

    Returns
    -------
    time : ndarray
        t̃ at each point.
    states : ndarray, shape (..., 6)
        ``(x, y, z, x′, y′, z′)`` with ′ = d/dt̃ (the velocities times ν̇/n there).
    """
    swept = np.asarray(swept, dtype=float)
    states = np.array(states, dtype=float)
    states[..., 3:] *= anomaly_rate(eccentricity, anomaly + swept)[..., None]
    return elapsed_time(eccentricity, anomaly, swept), states


def release_factors(eccentricity, anomaly, exact=False):
    """How much larger than on a circle the integrator's first derivative can be at the release on an ellipse:
    ``(speed, tension, gravity)``, for :func:`check_release_range`.

    In ν the release speed is L̃′₀/(ν̇/n) and the tension T̃₀ (n/ν̇)²; the frame adds q = 2e sin ν₀/k times the
    velocity and the position (k = 1 + e cos ν₀), and the tidal terms per unit L̃ are 1 + 2/k (linear gravity)
    or 1 + 55/k (exact) besides.  So every component of the derivative is at most 2 s L̃′₀ + g L₀ + c T̃₀ +
    k̃ (s L̃′₀)² with s = (1 + |q|/2)/(ν̇/n), c = (n/ν̇)² and g the gravity bound returned.
    """
    k = 1.0 + eccentricity * math.cos(anomaly)
    turn = abs(2.0 * eccentricity * math.sin(anomaly) / k)
    rate = float(anomaly_rate(eccentricity, anomaly))
    gravity = 1.0 + turn + (EXACT_GRAVITY_BOUND if exact else 2.0) / k
    return (1.0 + 0.5 * turn) / rate, 1.0 / (rate * rate), gravity


def check_release_range(lp0, tension, drag, atol, eccentricity, anomaly, exact=False, names=None):
    """:func:`tetherlib._validation.check_kernel_range` for a release on an ellipse: its bounds on L̃′₀ and T̃₀
    divided by the :func:`release_factors`, and ``atol`` large enough for the gravity terms (a bound that only
    an absolute tolerance below about 1e-150 can miss)."""
    speed, pull, gravity = release_factors(eccentricity, anomaly, exact)
    check_kernel_range(lp0, tension, drag, atol, names, factors=(speed, pull))
    needed = 4.0 * gravity / SQRT_MAX_SIXTH
    if atol < needed:
        raise ValueError(f"atol must be at least {needed:.3g} at eccentricity={eccentricity:g} (the range the "
                         f"integrator handles on this orbit; see tetherlib.orbit.release_factors), got {atol!r}")


def check_perigee(perigee_altitude_m, name="perigee_altitude_m", unit="m"):
    """A perigee altitude at or above :data:`PERIGEE_ALTITUDE_MIN_M`, in ``unit`` ("m" or "km"), up to where the
    orbit's rate is a finite float (:func:`tetherlib._validation.check_altitude`)."""
    value = check_altitude(perigee_altitude_m, name, unit)
    lowest = PERIGEE_ALTITUDE_MIN_M / UNITS_M[unit]
    if value < lowest:
        raise ValueError(f"{name} must be at least {lowest:g} {unit} (a perigee above the atmosphere, the Karman "
                         f"line), got {perigee_altitude_m!r}")
    return value


def eccentricity_of(perigee_altitude_m, apogee_altitude_m, earth_radius_m=EARTH_RADIUS_M):
    """e = (r_a − r_p)/(r_a + r_p) of the orbit with these perigee and apogee altitudes (apogee ≥ perigee)."""
    if apogee_altitude_m < perigee_altitude_m:
        raise ValueError(f"the apogee altitude must be at least the perigee altitude ({perigee_altitude_m:g} m), "
                         f"got {apogee_altitude_m!r}")
    perigee, apogee = earth_radius_m + perigee_altitude_m, earth_radius_m + apogee_altitude_m
    return (apogee - perigee) / (apogee + perigee)


def semi_major_altitude_m(perigee_altitude_m, eccentricity, earth_radius_m=EARTH_RADIUS_M):
    """a − R_e: the altitude of a circular orbit whose rate Ω is this ellipse's mean motion n, a = r_p/(1 − e).

    :func:`tetherlib.parameters.to_nondimensional` at this altitude gives the (L̃′₀, T̃₀) of the eccentric
    models, and :func:`tetherlib.parameters.length_ratio` their ε = L_f/a.
    """
    return (earth_radius_m + perigee_altitude_m) / (1.0 - eccentricity) - earth_radius_m
