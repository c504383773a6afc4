"""Section V from the dimensional side: parameter ranges and an independent check of Eq. (7).

The paper's central claim (Section V) is that the five system parameters
``[T₀, m̄, L̇₀, h, L_f]`` act on the deployment only through the two groups of
Eq. (7),

    T̃₀ = T₀ / (m̄ L_f Ω²),        L̃′₀ = L̇₀ / (Ω L_f),        Ω² = μ / (R_e + h)³ .

This module checks that claim without the rest of the library's solver: it
integrates the *dimensional* Eqs. (1)–(3) in SI units with SciPy's ``RK45``
(:func:`dimensional_map`), so two configurations with the same (L̃′₀, T̃₀) can
be compared with each other and with :func:`tetherlib.deployment_map`.  It also

* recomputes the nondimensional ranges the paper derives from the dimensional
  operating ranges (:func:`parameter_ranges`, :func:`altitude_for_orbital_rate`);
* picks subsets of the book's 30 × 30 grid for fast runs (:func:`grid_subset`);
* reads the grids of Figs. 12–15: the closed-form edge of full deployment
  (:func:`polar_threshold`), where each T̃₀ row passes given AD/PFD levels
  (:func:`transition_speeds`) and how dark/white the two triangles of a grid
  are (:func:`triangle_shares`).

Everything here is plain NumPy/SciPy (no numba): it is a check, not a hot path.
"""

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from tetherlib._validation import check_array, check_attitude, check_number, check_positive, check_tolerances, check_whole
from tetherlib.core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, INITIAL_LENGTH
from tetherlib.core.stepper import FAILED, FULL, STOPPED
from tetherlib.full_deployment import full_deployment_speed
from tetherlib.parameters import orbital_rate, to_nondimensional

PAPER_RANGES = dict(altitude_m=(300e3, 1200e3), length_m=(100.0, 10_000.0), tension_N=(0.050, 0.200),
                    mass_kg=(10.0, 17.5), speed_mps=(3.0, 6.0))
"""The dimensional operating ranges of Section IV: h, L_f, T₀, m̄, L̇₀ (SI units)."""

PAPER_TENSION_RANGE = (0.21343, 218.31)
"""The range of T̃₀ that Section V derives from :data:`PAPER_RANGES` (printed)."""
PAPER_LP0_RANGE = (0.25929, 62.87)
"""The range of L̃′₀ that Section V derives from :data:`PAPER_RANGES` (printed; the upper end is
inconsistent with the printed T̃₀ bound, see :func:`parameter_ranges` and the book)."""

# Below this |cos φ| the tether lies along the orbit normal to within rounding
# (cos(float(π/2)) = 6.1e-17): there θ is undefined and φ̇ tan φ is taken as 0.
_POLE_COS = 1e-12


# --------------------------------------------------------------------------- ranges

@dataclass(frozen=True)
class ParameterRanges:
    """Extremes of (L̃′₀, T̃₀) over a box of dimensional parameters (Section V).

    Attributes
    ----------
    lp0, tension : tuple of float
        (min, max) of L̃′₀ and of T̃₀.
    lp0_corners, tension_corners : tuple of dict
        The dimensional parameters (h, L_f, T₀, m̄, L̇₀ in SI) at which each minimum and maximum
        occurs; a parameter the group does not depend on (T₀ and m̄ for L̃′₀, L̇₀ for T̃₀) is
        reported at the first corner found (its low end).
    """

    lp0: tuple
    tension: tuple
    lp0_corners: tuple
    tension_corners: tuple


def parameter_ranges(altitude_m=PAPER_RANGES["altitude_m"], length_m=PAPER_RANGES["length_m"],
                     tension_N=PAPER_RANGES["tension_N"], mass_kg=PAPER_RANGES["mass_kg"],
                     speed_mps=PAPER_RANGES["speed_mps"], mu_m3ps2=EARTH_MU_M3PS2,
                     earth_radius_m=EARTH_RADIUS_M):
    """Range of the nondimensional parameters of Eq. (7) over ranges of the dimensional ones.

    Both groups of Eq. (7) are monotonic in every dimensional parameter, so their
    extremes lie on corners of the box; all 2⁵ corners are evaluated (no
    assumption about which corner wins).  The paper (Section V) prints
    T̃₀ ∈ [0.21343, 218.31] and L̃′₀ ∈ [0.25929, 62.87] for the defaults.

    Parameters
    ----------
    altitude_m, length_m, tension_N, mass_kg, speed_mps : (float, float)
        (low, high) of h (m), L_f (m), T₀ (N), m̄ (kg), L̇₀ (m/s); defaults: Section IV.
    mu_m3ps2, earth_radius_m : float
        Constants of Ω (defaults reproduce Eq. 8).

    Returns
    -------
    ParameterRanges
    """
    names = ("altitude_m", "length_m", "tension_N", "mass_kg", "speed_mps")
    boxes = (altitude_m, length_m, tension_N, mass_kg, speed_mps)
    for name, box in zip(names, boxes):
        if len(box) != 2 or not box[0] <= box[1]:
            raise ValueError(f"{name} must be a (low, high) pair with low <= high, got {box!r}")
    corners = [dict(zip(names, values)) for values in itertools.product(*boxes)]
    values = np.array([to_nondimensional(**corner, mu_m3ps2=mu_m3ps2, earth_radius_m=earth_radius_m)
                       for corner in corners])
    pick = lambda column: (corners[int(np.argmin(values[:, column]))], corners[int(np.argmax(values[:, column]))])
    return ParameterRanges(lp0=(float(values[:, 0].min()), float(values[:, 0].max())),
                           tension=(float(values[:, 1].min()), float(values[:, 1].max())),
                           lp0_corners=pick(0), tension_corners=pick(1))


def altitude_for_orbital_rate(omega_radps, mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """The altitude h (m) of the circular orbit with rate Ω: h = (μ/Ω²)^(1/3) − R_e (inverse of Ω² = μ/(R_e+h)³)."""
    omega_radps = check_positive("omega_radps", omega_radps)
    return (mu_m3ps2 / omega_radps**2) ** (1.0 / 3.0) - earth_radius_m


def grid_subset(values, count, keep=()):
    """``count`` entries of the sorted grid ``values``, spread evenly, keeping both ends and ``keep``.

    Used for fast runs of the 30 × 30 grid of Figs. 12–13: the first and last
    values and the values in ``keep`` (e.g. the points the paper quotes) are
    always chosen if ``count`` allows; the rest are added one at a time, each
    time the entry farthest (in index) from those chosen.  ``count`` ≥ the grid
    size returns the whole grid.

    Parameters
    ----------
    values : array_like
        Ascending grid values.
    count : int
        How many to return (≥ 2).
    keep : sequence of float
        Values of ``values`` to keep (ignored where ``count`` is too small for them).

    Returns
    -------
    ndarray
        The chosen values, ascending.
    """
    values = check_array("values", values)
    if np.any(np.diff(values) <= 0):
        raise ValueError("values must be strictly ascending")
    count = check_whole("count", count, 2, 10**6)
    kept = []
    for value in keep:
        index = int(np.argmin(np.abs(values - value)))
        if not math.isclose(values[index], value, rel_tol=1e-12):
            raise ValueError(f"keep value {value!r} is not in the grid")
        kept.append(index)
    if count >= values.size:
        return values.copy()
    chosen = [0, values.size - 1]
    for index in kept:
        if index not in chosen and len(chosen) < count:
            chosen.append(index)
    while len(chosen) < count:
        distance = np.min(np.abs(np.arange(values.size)[:, None] - np.array(chosen)[None, :]), axis=1)
        chosen.append(int(np.argmax(distance)))
    return values[np.sort(chosen)]


# --------------------------------------------------------------------------- reading the grids

def polar_threshold(tension, initial_length=INITIAL_LENGTH):
    """Smallest L̃′₀ that fully deploys the IP on the orbit normal (φ₀ = ±90°): the closed form
    √((1 + T̃₀)² − (L̃₀ + T̃₀)²) ≈ √(1 + 2T̃₀), where AD and PFD reach 100 % in Figs. 12–15.

    The same law as :func:`tetherlib.full_deployment.full_deployment_speed` (derived and verified in the
    chapter "Where full deployment begins"), under the name this chapter uses.
    """
    return full_deployment_speed(tension, initial_length)


def transition_speeds(grid):
    """Per T̃₀ row of a sweep, the first L̃′₀ at which AD and PFD pass given levels (Figs. 12–15).

    Parameters
    ----------
    grid : tetherlib.Sweep
        AD/PFD over (L̃′₀ columns, T̃₀ rows).

    Returns
    -------
    dict of ndarray, each of shape (n_tension,)
        ``"ad_10"``, ``"ad_50"``: first L̃′₀ with AD ≥ 10 % and ≥ 50 %; ``"pfd_any"``:
        first with PFD > 0; ``"full"``: first with PFD = 100 % (NaN where the row never gets there).
    """
    def first(mask):
        found = mask.any(axis=1)
        return np.where(found, grid.lp0[np.argmax(mask, axis=1)], np.nan)

    return {"ad_10": first(grid.average_deployment >= 10.0), "ad_50": first(grid.average_deployment >= 50.0),
            "pfd_any": first(grid.full_deployment > 0.0), "full": first(grid.full_deployment >= 100.0)}


def triangle_shares(grid, quantity="AD", dark_below=None):
    """Shares of dark cells above and white cells below the grid's diagonal (Section V on Figs. 12–13).

    The diagonal runs from the bottom-left cell (smallest L̃′₀ and T̃₀) to the
    top-right one in *index* space, as the grid is drawn; it therefore depends on
    the grid values chosen.  White is 100 % (AD = PFD = 100 %).

    Parameters
    ----------
    grid : tetherlib.Sweep
        AD/PFD over (L̃′₀ columns, T̃₀ rows).
    quantity : {"AD", "PFD"}
        Which quantity decides "dark".
    dark_below : float, optional
        A cell is dark when the quantity is below this (in %); default: the darkest
        shade of the paper-style figures (AD < 10 %, PFD = 0 %).

    Returns
    -------
    (float, float)
        % of the top-left triangle's cells that are dark, % of the bottom-right triangle's cells that are white
        (cells on the diagonal belong to neither).
    """
    if quantity == "AD":
        values = grid.average_deployment
        dark = values < (10.0 if dark_below is None else dark_below)
    elif quantity == "PFD":
        values = grid.full_deployment
        dark = values <= 0.0 if dark_below is None else values < dark_below
    else:
        raise ValueError(f"quantity must be 'AD' or 'PFD', got {quantity!r}")
    white = grid.full_deployment >= 100.0
    rows, columns = values.shape
    row = np.arange(rows)[:, None] / max(rows - 1, 1)
    column = np.arange(columns)[None, :] / max(columns - 1, 1)
    upper, lower = row > column + 1e-12, row < column - 1e-12
    return 100.0 * float(dark[upper].mean()), 100.0 * float(white[lower].mean())


# --------------------------------------------------------------------------- dimensional equations

def dimensional_rhs(time_s, state, omega_radps, tension_per_mass):
    """Right-hand side of the dimensional Eqs. (1)–(3), SI units.

    Parameters
    ----------
    time_s : float
        Time t, s (the equations are autonomous).
    state : sequence of 6 floats
        ``(L, L̇, θ, θ̇, φ, φ̇)``: length (m), rate (m/s), pitch (rad), pitch rate
        (rad/s), roll (rad), roll rate (rad/s).
    omega_radps : float
        Orbital rate Ω, rad/s.
    tension_per_mass : float
        T₀/m̄, m/s² (constant tension: the paper's model).

    Returns
    -------
    list of 6 floats
        ``(L̇, L̈, θ̇, θ̈, φ̇, φ̈)``.  On the pole (|cos φ| < 1e-12, the tether along
        the orbit normal) θ is undefined; there φ̇ tan φ is taken as 0 and cos φ as 0,
        so that L̈ = L(φ̇² − Ω²) − T₀/m̄ exactly, as Eq. (1) gives for φ = ±90°.
    """
    length, length_rate, pitch, pitch_rate, roll, roll_rate = state
    cos_pitch, sin_pitch = math.cos(pitch), math.sin(pitch)
    cos_roll, sin_roll = math.cos(roll), math.sin(roll)
    on_pole = abs(cos_roll) < _POLE_COS
    if on_pole:
        cos_roll = 0.0
    spin = pitch_rate + omega_radps
    omega2 = omega_radps * omega_radps
    gravity_gradient = 3.0 * omega2 * cos_pitch * cos_pitch
    rate_ratio = length_rate / length
    roll_coupling = 0.0 if on_pole else roll_rate * sin_roll / cos_roll
    length_acc = (length * (spin * spin * cos_roll * cos_roll + roll_rate * roll_rate
                            + gravity_gradient * cos_roll * cos_roll - omega2) - tension_per_mass)      # Eq. (1)
    pitch_acc = (2.0 * spin * roll_coupling - 2.0 * rate_ratio * spin
                 - 3.0 * omega2 * cos_pitch * sin_pitch)                                            # Eq. (2)
    roll_acc = -2.0 * rate_ratio * roll_rate - (spin * spin + gravity_gradient) * cos_roll * sin_roll  # Eq. (3)
    return [length_rate, length_acc, pitch_rate, pitch_acc, roll_rate, roll_acc]


@dataclass(frozen=True)
class DimensionalMap:
    """Final lengths over a θ₀ × φ₀ grid from the dimensional Eqs. (1)–(3).

    Attributes
    ----------
    altitude_m, length_m, tension_N, mass_kg, speed_mps : float
        The configuration (SI).
    omega_radps : float
        Ω, rad/s.
    lp0, tension : float
        Its (L̃′₀, T̃₀) by Eq. (7), for reference (not used in the integration).
    pitch_deg, roll_deg : ndarray
        Grid axes (rows θ₀, columns φ₀), degrees.
    final_length : ndarray
        L/L_f at the terminal event (1 for full deployment, NaN if the run failed).
    outcome : ndarray of int8
        :data:`~tetherlib.core.stepper.STOPPED`, :data:`~tetherlib.core.stepper.FULL` or :data:`~tetherlib.core.stepper.FAILED`.
    final_time_s : ndarray
        Time of the terminal event, s.
    evaluations : int
        Right-hand-side evaluations, all IPs together.
    """

    altitude_m: float
    length_m: float
    tension_N: float
    mass_kg: float
    speed_mps: float
    omega_radps: float
    lp0: float
    tension: float
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    final_length: np.ndarray
    outcome: np.ndarray
    final_time_s: np.ndarray
    evaluations: int

    @property
    def average_deployment(self):
        """AD, % of L_f (NaN if any run failed)."""
        return 100.0 * float(np.mean(self.final_length))

    @property
    def full_deployment(self):
        """PFD, % of IPs (NaN if any run failed)."""
        if np.any(self.outcome == FAILED):
            return math.nan
        return 100.0 * float(np.mean(self.outcome == FULL))


def dimensional_deployment(altitude_m, length_m, tension_N, mass_kg, speed_mps, pitch_deg, roll_deg, *,
                           initial_fraction=INITIAL_LENGTH, rtol=1e-10, atol=1e-12, max_orbits=20.0,
                           mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """One deployment from the dimensional Eqs. (1)–(3) with SciPy ``solve_ivp`` (RK45).

    Starts at rest in the orbital frame (θ̇ = φ̇ = 0) with L(0) = ``initial_fraction`` · L_f
    and L̇(0) = L̇₀, and stops at the first terminal event: L̇ = 0 crossed downwards
    (the deployer's static friction holds it: outcome STOPPED) or L = L_f crossed
    upwards (FULL).  Tolerances are per component, scaled to the problem: the
    absolute tolerance is ``atol`` × (L_f, Ω L_f, 1, Ω, 1, Ω) for (L, L̇, θ, θ̇, φ, φ̇).

    Parameters
    ----------
    altitude_m, length_m, tension_N, mass_kg, speed_mps : float
        h (m), L_f (m), T₀ (N), m̄ (kg), L̇₀ (m/s).
    pitch_deg, roll_deg : float
        Initial position θ₀, φ₀ (deg, in [−90, 90]).
    initial_fraction : float
        L(0)/L_f (paper: L(0) ≈ 1e-5; here a fraction of L_f, so that every
        configuration starts at the same nondimensional L̃(0)).
    rtol, atol : float
        Relative tolerance and (scaled) absolute tolerance of RK45.
    max_orbits : float
        Give up (outcome FAILED) after this many orbital periods without an event.
    mu_m3ps2, earth_radius_m : float
        Constants of Ω.

    Returns
    -------
    final_fraction : float
        L/L_f at the event (1.0 for FULL, NaN for FAILED).
    outcome : int
    final_time_s : float
    evaluations : int
    """
    length_m = check_positive("length_m", length_m)
    tension_N = check_number("tension_N", tension_N, 0.0, math.inf, high_open=True)
    mass_kg = check_positive("mass_kg", mass_kg)
    speed_mps = check_positive("speed_mps", speed_mps)
    pitch, roll = (math.radians(angle) for angle in check_attitude(pitch_deg, roll_deg))
    initial_fraction = check_number("initial_fraction", initial_fraction, 0.0, 1.0, low_open=True, high_open=True)
    rtol, atol = check_tolerances(rtol, atol)
    max_orbits = check_positive("max_orbits", max_orbits)
    omega = orbital_rate(altitude_m, mu_m3ps2, earth_radius_m)
    tension_per_mass = tension_N / mass_kg

    def stopped(t, y, *args):
        return y[1]

    stopped.terminal, stopped.direction = True, -1.0

    def full(t, y, *args):
        return y[0] - length_m

    full.terminal, full.direction = True, 1.0

    scale = np.array([length_m, omega * length_m, 1.0, omega, 1.0, omega])
    result = solve_ivp(dimensional_rhs, (0.0, 2.0 * math.pi * max_orbits / omega),
                       [initial_fraction * length_m, speed_mps, pitch, 0.0, roll, 0.0],
                       method="RK45", args=(omega, tension_per_mass), events=(stopped, full),
                       rtol=rtol, atol=atol * scale)
    if result.status == 1 and result.t_events[1].size:
        return 1.0, FULL, float(result.t_events[1][0]), int(result.nfev)
    if result.status == 1 and result.t_events[0].size:
        return (float(result.y_events[0][0][0]) / length_m, STOPPED, float(result.t_events[0][0]),
                int(result.nfev))
    return math.nan, FAILED, float(result.t[-1]), int(result.nfev)


def dimensional_map(altitude_m, length_m, tension_N, mass_kg, speed_mps, pitch_deg, roll_deg=None, *,
                    initial_fraction=INITIAL_LENGTH, rtol=1e-10, atol=1e-12, max_orbits=20.0,
                    mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """Final lengths L/L_f over an IP grid from the dimensional Eqs. (1)–(3) (cf. Figs. 3–11).

    Every IP is integrated on its own by :func:`dimensional_deployment` (no
    symmetry is used), so the result is independent of the library's own
    integrator and of its nondimensional form.

    Parameters
    ----------
    altitude_m, length_m, tension_N, mass_kg, speed_mps : float
        h (m), L_f (m), T₀ (N), m̄ (kg), L̇₀ (m/s).
    pitch_deg : array_like
        θ₀ values (rows), degrees.
    roll_deg : array_like, optional
        φ₀ values (columns), degrees (default: the same as ``pitch_deg``).
    initial_fraction, rtol, atol, max_orbits, mu_m3ps2, earth_radius_m
        As for :func:`dimensional_deployment`.

    Returns
    -------
    DimensionalMap
    """
    pitch_deg = check_array("pitch_deg", pitch_deg, -90.0, 90.0)
    roll_deg = pitch_deg.copy() if roll_deg is None else check_array("roll_deg", roll_deg, -90.0, 90.0)
    omega = orbital_rate(altitude_m, mu_m3ps2, earth_radius_m)
    lp0, tension = to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed_mps, mu_m3ps2, earth_radius_m)
    final = np.empty((pitch_deg.size, roll_deg.size))
    outcome = np.empty(final.shape, dtype=np.int8)
    final_time = np.empty(final.shape)
    evaluations = 0
    for i, pitch in enumerate(pitch_deg):
        for j, roll in enumerate(roll_deg):
            final[i, j], outcome[i, j], final_time[i, j], calls = dimensional_deployment(
                altitude_m, length_m, tension_N, mass_kg, speed_mps, pitch, roll,
                initial_fraction=initial_fraction, rtol=rtol, atol=atol, max_orbits=max_orbits,
                mu_m3ps2=mu_m3ps2, earth_radius_m=earth_radius_m)
            evaluations += calls
    return DimensionalMap(altitude_m=float(altitude_m), length_m=length_m, tension_N=float(tension_N),
                          mass_kg=float(mass_kg), speed_mps=float(speed_mps), omega_radps=omega, lp0=lp0,
                          tension=tension, pitch_deg=pitch_deg, roll_deg=roll_deg, final_length=final,
                          outcome=outcome, final_time_s=final_time, evaluations=evaluations)
