"""Velocity-dependent deployer friction T = T₀ + k L̇² (beyond the paper's constant tension).

The paper assumes the deployer friction, hence the tether tension, constant
(Sections II and IV) and notes that this "is not always true especially in
systems with high ejection velocity".  Deployers of the SEDS kind showed a
fixed part plus a part growing with the square of the payout speed.  With
L̇ = Ω L_f L̃′ (Eq. 7), Eq. (1) divided by m̄ L_f Ω² gives

    T / (m̄ L_f Ω²) = T̃₀ + k̃ L̃′²,        k̃ = k L_f / m̄

(:func:`tetherlib.to_nondimensional_drag`); the kernels take k̃ as ``drag``.

Closed forms on the polar IP (φ₀ = ±90°, tether along the orbit normal, where
φ′ ≡ 0 and Eq. (4) reduces to L″ = −L − T̃₀ − k̃ L′²): with w = L′² as a
function of L the equation is linear, dw/dL + 2k̃ w = −2(L + T̃₀), so

    w(L) = L̃′₀² e^{−x} − 2 a d q(x) + 2 d² h(x),   d = L − L₀, x = 2k̃d, a = L₀ + T̃₀,

with q(x) = (1 − e^{−x})/x and h(x) = (1 − x − e^{−x})/x² (→ 1 and −½ as
k̃ → 0, giving back the constant-tension energy law).  The run stops where w
first vanishes, L = (1 + W₀(z))/(2k̃) − T̃₀ with z = (2k̃²L̃′₀² + u₀) e^{u₀},
u₀ = 2k̃a − 1 and W₀ the principal Lambert W branch
(:func:`polar_final_length_with_drag` finds the same root of w directly, which
stays accurate as k̃ → 0).  It reaches L = 1 iff

    L̃′₀² ≥ 2 a d q₁(x) + 2 d² g(x),   d = 1 − L₀,   q₁(x) = (eˣ − 1)/x,   g(x) = (x eˣ − eˣ + 1)/x²

(:func:`full_deployment_speed_with_drag`; ≈ (T̃₀/k̃)(e^{2k̃} − 1) +
(1 + (2k̃ − 1)e^{2k̃})/(2k̃²) for L₀ → 0, and 1 + 2T̃₀ at k̃ = 0).  The polar IP
is the last of the grid to deploy fully, so this is the speed of 100 % PFD on
any grid containing φ₀ = ±90° (measured in the tests and the book chapter
``08_friction``, with and without drag).

The Jacobi integral J (:func:`tetherlib.core.equations.jacobi_integral`, with T̃₀)
is no longer conserved: dJ/dt̃ = −k̃ L̃′³ (:func:`energy_balance`).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherlib._validation import check_array, check_fraction, check_nonnegative, check_number, check_positive
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.equations import jacobi_integral
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, deployment_map
from tetherlib.parameters import orbital_rate, to_nondimensional, to_nondimensional_drag


def _series_or(x, series, direct, threshold=0.05):
    """``series(x)`` for |x| below ``threshold`` (where ``direct`` cancels), else ``direct(x)``."""
    return series(x) if abs(x) < threshold else direct(x)


def _q(x):
    """(1 − e^{−x})/x."""
    return 1.0 if x == 0.0 else -math.expm1(-x) / x


def _h(x):
    """(1 − x − e^{−x})/x² = −½ + x/6 − x²/24 + …"""
    return _series_or(x, lambda x: sum((-1.0) ** (n + 1) * x ** (n - 2) / math.factorial(n) for n in range(2, 12)),
                      lambda x: (-math.expm1(-x) - x) / (x * x))


def _q1(x):
    """(eˣ − 1)/x."""
    return 1.0 if x == 0.0 else math.expm1(x) / x


def _g(x):
    """(x eˣ − eˣ + 1)/x² = Σ_{n≥2} (n − 1) x^{n−2}/n! = ½ + x/3 + x²/8 + …"""
    return _series_or(x, lambda x: sum((n - 1) * x ** (n - 2) / math.factorial(n) for n in range(2, 14)),
                      lambda x: (x * math.exp(x) - math.expm1(x)) / (x * x))


def _check_polar(tension, drag, initial_length):
    return check_nonnegative("tension", tension), check_nonnegative("drag", drag), check_fraction("initial_length",
                                                                                                    initial_length)


def polar_speed_squared(length, lp0, tension, drag, initial_length=INITIAL_LENGTH):
    """L̃′² as a function of L̃ on the polar IP, φ₀ = ±90° (closed form, module docstring).

    Parameters
    ----------
    length : float
        L̃ ≥ L₀ at which to evaluate.
    lp0, tension, drag : float
        L̃′₀ (> 0), T̃₀ (≥ 0), k̃ (≥ 0).
    initial_length : float
        L₀ = L̃(0), in (0, 1).

    Returns
    -------
    float
        w(L) = L̃′²; the run is still deploying at L while it is positive.
    """
    lp0 = check_positive("lp0", lp0)
    tension, drag, initial_length = _check_polar(tension, drag, initial_length)
    length = check_number("length", length, initial_length, math.inf, high_open=True)
    return _polar_w(length, lp0, tension, drag, initial_length)


def _polar_w(length, lp0, tension, drag, initial_length):
    d = length - initial_length
    x = 2.0 * drag * d
    a = initial_length + tension
    return lp0 * lp0 * math.exp(-x) - 2.0 * a * d * _q(x) + 2.0 * d * d * _h(x)


def polar_final_length_with_drag(lp0, tension, drag, initial_length=INITIAL_LENGTH):
    """Final length of the polar IP (φ₀ = ±90°) with T̃ = T̃₀ + k̃ L̃′² (closed form).

    Generalises :func:`tetherlib.polar_final_length` (k̃ = 0) to quadratic
    friction: the run stops at the first root of w(L) = L̃′² (module
    docstring), equivalently L = (1 + W₀(z))/(2k̃) − T̃₀ with the Lambert W
    function; the root is found by Brent's method to rounding.

    Parameters
    ----------
    lp0 : float
        L̃′₀ = L̇₀/(Ω L_f) (Eq. 7), > 0.
    tension : float
        T̃₀ = T₀/(m̄ L_f Ω²) (Eq. 7), ≥ 0.
    drag : float
        k̃ = k L_f/m̄, ≥ 0.
    initial_length : float
        L₀ = L̃(0), in (0, 1) (paper: 1e-5).

    Returns
    -------
    float
        L̃ where L̃′ first vanishes, or 1.0 if the tether reaches its full length.
    """
    lp0 = check_positive("lp0", lp0)
    tension, drag, initial_length = _check_polar(tension, drag, initial_length)
    if _polar_w(1.0, lp0, tension, drag, initial_length) >= 0.0:
        return 1.0
    return brentq(_polar_w, initial_length, 1.0, args=(lp0, tension, drag, initial_length),
                  xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)


def full_deployment_speed_with_drag(tension, drag, initial_length=INITIAL_LENGTH):
    """Smallest L̃′₀ at which the polar IP reaches full length, with T̃ = T̃₀ + k̃ L̃′².

    L̃′₀² = 2 a d q₁(x) + 2 d² g(x), d = 1 − L₀, a = L₀ + T̃₀, x = 2k̃d (module
    docstring); at k̃ = 0 it is √((1 − L₀)(1 + L₀ + 2T̃₀)).  On an IP grid that
    contains φ₀ = ±90° (every step dividing 90°) this is the speed of 100 % PFD:
    the polar IPs are the last to deploy fully (measured, not proven; see the
    tests and chapter ``08_friction``).

    Parameters
    ----------
    tension : float or array_like
        T̃₀ (≥ 0), Eq. (7).
    drag : float
        k̃ = k L_f/m̄ (≥ 0).
    initial_length : float
        L₀, in (0, 1).

    Returns
    -------
    float or ndarray
        L̃′₀, same shape as ``tension``.
    """
    scalar = np.ndim(tension) == 0
    if scalar:
        values = np.array([check_number("tension", tension, 0.0, math.inf, high_open=True)])
    else:
        values = check_array("tension", tension, 0.0, math.inf, high_open=True)
    _, drag, initial_length = _check_polar(0.0, drag, initial_length)
    d = 1.0 - initial_length
    x = 2.0 * drag * d
    speed = np.sqrt(2.0 * (initial_length + values) * d * _q1(x) + 2.0 * d * d * _g(x))
    return float(speed[0]) if scalar else speed


def crossover_drag_kgpm(tension_N, speed_mps):
    """Quadratic friction coefficient k = T₀/v* (kg/m) that doubles the friction at the speed v*.

    With T = T₀ + k L̇², the speed-dependent part equals the constant part at
    L̇ = v*; nondimensionally k̃ = T̃₀/L̃′*² (:func:`crossover_drag`).

    Parameters
    ----------
    tension_N : float
        Constant part T₀ of the friction, N (≥ 0).
    speed_mps : float
        Crossover speed v*, m/s (> 0).
    """
    tension_N = check_number("tension_N", tension_N, 0.0, math.inf, high_open=True)
    speed_mps = check_positive("speed_mps", speed_mps)
    return tension_N / speed_mps**2


def crossover_drag(tension, lp):
    """Nondimensional k̃ = T̃₀/L̃′*² at which k̃L̃′² equals T̃₀ at L̃′ = L̃′* (> 0)."""
    tension = check_number("tension", tension, 0.0, math.inf, high_open=True)
    lp = check_positive("lp", lp)
    return tension / lp**2


def energy_balance(run, tension, drag):
    """Change of the Jacobi integral along a trajectory and the energy the friction took.

    With T̃ = T̃₀ + k̃ L̃′², J (with T̃₀) obeys dJ/dt̃ = −k̃ L̃′³, so
    J(t̃) − J(0) = −∫₀^t̃ k̃ L̃′³ dt̃ (0 for the paper's constant tension).

    Parameters
    ----------
    run : tetherlib.Trajectory
        A time history from :func:`tetherlib.trajectory` (small ``max_step`` for a fine quadrature).
    tension, drag : float
        T̃₀ and k̃ the run used.

    Returns
    -------
    change : ndarray
        J(t̃) − J(0) at every recorded step.
    dissipated : ndarray
        ∫₀^t̃ k̃ L̃′³ dt̃ by the trapezoidal rule on the recorded steps.
    """
    tension = check_number("tension", tension, 0.0, math.inf, high_open=True)
    drag = check_number("drag", drag, 0.0, math.inf, high_open=True)
    rows = np.column_stack([run.length, run.length_rate, run.pitch, run.pitch_rate, run.roll, run.roll_rate])
    jacobi = np.array([jacobi_integral(tuple(row), tension) for row in rows])
    power = drag * run.length_rate**3
    dissipated = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(run.time) * (power[1:] + power[:-1]))])
    return jacobi - jacobi[0], dissipated


@dataclass(frozen=True)
class DragRow:
    """One dimensional configuration with and without the quadratic friction that doubles T₀ at v*.

    Attributes
    ----------
    configuration : studies.paper.Configuration
        The configuration (its T₀ is the constant part of the friction).
    lp0, tension : float
        (L̃′₀, T̃₀), Eq. (7).
    drag_kgpm, drag : float
        k = T₀/v*² in kg/m and k̃ = k L_f/m̄.
    constant, quadratic : tetherlib.DeploymentMap
        The maps at k̃ = 0 (the paper's model) and at k̃.
    initial_friction : tetherlib.DeploymentMap
        Constant tension equal to the friction at the separation speed, T̃₀ + k̃ L̃′₀², k̃ = 0
        (the paper's constant-friction model used as a bound).
    speed_constant_mps, speed_quadratic_mps : float
        Separation speed for 100 % PFD (the polar IP's closed form) without and with the friction, m/s.
    """

    configuration: object
    lp0: float
    tension: float
    drag_kgpm: float
    drag: float
    constant: object
    quadratic: object
    initial_friction: object
    speed_constant_mps: float
    speed_quadratic_mps: float


def configurations_with_drag(configurations, crossover_speed_mps=5.0, step_deg=5.0, rtol=DEFAULT_RTOL,
                             atol=DEFAULT_ATOL):
    """Table 1 (or any list of configurations) recomputed with the friction doubled at v*.

    For each configuration: k = T₀/v*² (:func:`crossover_drag_kgpm`), k̃ = k L_f/m̄,
    the deployment maps at k̃ = 0 and k̃ and with the constant tension
    T̃₀ + k̃ L̃′₀² (the friction at the separation speed), and the separation
    speed of 100 % PFD with and without the friction
    (:func:`full_deployment_speed_with_drag` times Ω L_f).

    Parameters
    ----------
    configurations : sequence of studies.paper.Configuration
        E.g. :data:`studies.paper.TABLE_1`.
    crossover_speed_mps : float
        v*, m/s (> 0): the speed at which the speed-dependent friction equals T₀.
    step_deg, rtol, atol : float
        As for :func:`tetherlib.deployment_map`.

    Returns
    -------
    list of DragRow
    """
    crossover_speed_mps = check_positive("crossover_speed_mps", crossover_speed_mps)
    rows = []
    for c in configurations:
        lp0, tension = to_nondimensional(c.altitude_m, c.length_m, c.tension_N, c.mass_kg, c.speed_mps)
        drag_kgpm = crossover_drag_kgpm(c.tension_N, crossover_speed_mps)
        drag = to_nondimensional_drag(drag_kgpm, c.length_m, c.mass_kg)
        scale = orbital_rate(c.altitude_m) * c.length_m
        rows.append(DragRow(
            configuration=c, lp0=lp0, tension=tension, drag_kgpm=drag_kgpm, drag=drag,
            constant=deployment_map(lp0, tension, step_deg, rtol, atol),
            quadratic=deployment_map(lp0, tension, step_deg, rtol, atol, drag=drag),
            initial_friction=deployment_map(lp0, tension + drag * lp0**2, step_deg, rtol, atol),
            speed_constant_mps=scale * full_deployment_speed_with_drag(tension, 0.0),
            speed_quadratic_mps=scale * full_deployment_speed_with_drag(tension, drag)))
    return rows
