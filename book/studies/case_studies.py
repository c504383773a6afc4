"""Section VI's two case studies recomputed: mission adjustment (VI.A) and parameter selection (VI.B).

Each function returns data; the book chapter ``04_applications`` shows it and
:mod:`tetherlib.plotting` draws it.  The paper's printed numbers come from
:mod:`studies.paper` (``CASE_A``, ``CASE_B_*``) and, for what it does not hold,
from the constants below (the operating ranges of Section IV and the
conclusions the paper draws in Section VI.A).

What the recomputation finds, in one place:

* Case A's printed pairs (L̃′₀, T̃₀) are not what Eq. (7) gives at the stated
  h = 1000 km; they are what it gives with Ω² = μ/R_e³ = g/R_e, the orbital rate
  *at the surface* (:func:`surface_pair`).  The last pair is also reproduced by
  rescaling the previous printed (rounded) pair (:func:`chained_pairs`).
* Case B's Eq. (8) constants reproduce; its ranges are printed truncated, and
  one digit of the L̃′₀ range is wrong (:func:`case_b_ranges`).
"""

import math
from dataclasses import dataclass

import numpy as np

from tetherlib._validation import check_number, check_positive, check_whole
from tetherlib.core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, STANDARD_GRAVITY_MPS2
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, deployment_map
from tetherlib.parameters import orbital_rate, to_dimensional, to_nondimensional
from tetherlib.sweeps import sweep
from .paper import CASE_A, CASE_B_ALTITUDE_M, CASE_B_LENGTH_M, CASE_B_PAPER, GRID_LP0, GRID_TENSION

# --------------------------------------------------------------------------------------------
# The paper's numbers that studies.paper does not hold
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Interval:
    """A range of percentages as the paper writes them, e.g. ``[50, 75)``; ``low == high`` is one value."""

    low: float
    high: float
    closed_low: bool = True
    closed_high: bool = False

    def __contains__(self, value):
        if self.low == self.high:
            return value == self.low
        above = value >= self.low if self.closed_low else value > self.low
        below = value <= self.high if self.closed_high else value < self.high
        return above and below

    def __str__(self):
        if self.low == self.high:
            return f"{self.low:g}"
        return f"{'[' if self.closed_low else '('}{self.low:g}, {self.high:g}{']' if self.closed_high else ')'}"


@dataclass(frozen=True)
class Claim:
    """What Section VI.A concludes about one step: AD and PFD intervals, % (``None``: no claim)."""

    ad: Interval | None
    pfd: Interval | None


CASE_A_CLAIMS = {
    "A0": Claim(Interval(0.0, 25.0), Interval(0.0, 0.0)),                     # Figs. 16-17: AD < 25 %, PFD = 0
    "A1": Claim(None, None),                                                 # no reading for 6 m/s alone
    "A2": Claim(Interval(50.0, 75.0), Interval(0.0, 25.0, closed_low=False)),  # Figs. 18-19
    "A3": Claim(Interval(100.0, 100.0), Interval(100.0, 100.0)),             # Fig. 21 / Figs. 12-13
}
"""Section VI.A's readings of the charts, per step label of :data:`studies.paper.CASE_A`."""

CASE_A_DECIMALS = 2
"""Case A's pairs are printed with two decimals (e.g. 1.01, 5.02, 1.40)."""

FIGURE_21_CAPTION_PAIR = (1.4, 2.02)
"""The pair Fig. 21's caption prints, (L̃′₀ = 1.4, T̃₀ = 2.02): the text's (2.02, 1.40) with the numbers swapped."""


@dataclass(frozen=True)
class OperatingRanges:
    """Section IV's operating ranges of the design parameters (closed intervals)."""

    tension_N: tuple = (0.050, 0.200)
    """T₀ ∈ [50 mN, 200 mN] (50 mN measured, safety factor 4)."""
    speed_mps: tuple = (3.0, 6.0)
    """L̇₀ ∈ [3 m/s, 6 m/s] (deployer springs)."""
    mass_kg: tuple = (10.0, 17.5)
    """m̄ ∈ [10 kg, 17.5 kg] as printed (70 kg total, each body ≥ 12 kg; 12·58/70 = 9.94 kg is printed as 10)."""


OPERATING_RANGES = OperatingRanges()
"""Section IV's ranges, as printed."""

CASE_B_DECIMALS = dict(tension_range=(3, 2), lp0_range=(3, 4), speed_mps=2, tension_mN=1,
                       tension_per_mass=4, lf_omega2=7, omega_lf=4)
"""Decimals the paper prints for each case-B number (ranges: low, high)."""


# --------------------------------------------------------------------------------------------
# Printed-digit comparisons
# --------------------------------------------------------------------------------------------

def reproduces(value, printed, decimals):
    """True when ``value`` rounds to ``printed`` at ``decimals`` decimals (|value − printed| ≤ half a unit)."""
    return abs(value - printed) <= 0.5 * 10.0 ** (-decimals) * (1 + 1e-9)


def truncates_to(value, printed, decimals):
    """True when ``value`` cut (not rounded) after ``decimals`` decimals gives ``printed``."""
    scale = 10.0 ** decimals
    return math.floor(value * scale + 1e-9) == round(printed * scale)


# --------------------------------------------------------------------------------------------
# Case A: mission design from given parameters (Section VI.A, Figs. 16-21)
# --------------------------------------------------------------------------------------------

def surface_pair(configuration, earth_radius_m=EARTH_RADIUS_M):
    """(L̃′₀, T̃₀) of a configuration with its altitude replaced by h = 0: Ω² = μ/R_e³ = g/R_e.

    The hypothesis that explains case A's printed pairs (Section VI.A): Eq. (7)
    evaluated at the Earth's surface instead of at h = 1000 km.  ``earth_radius_m``
    changes R_e with μ = g R_e² (g = 9.8 m/s²), i.e. Ω² = g/R_e.
    """
    c = configuration
    earth_radius_m = check_positive("earth_radius_m", earth_radius_m)
    return to_nondimensional(0.0, c.length_m, c.tension_N, c.mass_kg, c.speed_mps,
                             mu_m3ps2=STANDARD_GRAVITY_MPS2 * earth_radius_m**2, earth_radius_m=earth_radius_m)


def intersect(intervals):
    """The common part (low, high) of closed intervals, or ``None`` if they do not overlap."""
    low = max(i[0] for i in intervals)
    high = min(i[1] for i in intervals)
    return (low, high) if low <= high else None


def chained_pairs(steps=CASE_A):
    """Case A's pairs obtained from the first printed pair by the ratios of each change (Section VI.A).

    Each step changes one dimensional parameter; with h and L_f fixed, L̃′₀ ∝ L̇₀
    and T̃₀ ∝ T₀/m̄ (Eq. 7), so step k's pair is step k−1's *printed* pair times
    those ratios.  Returns one (L̃′₀, T̃₀) per step (the first is the printed one).
    """
    first = steps[0].configuration
    pairs = [(first.paper_lp0, first.paper_tension)]
    for previous, step in zip(steps[:-1], steps[1:]):
        a, b = previous.configuration, step.configuration
        lp0 = a.paper_lp0 * b.speed_mps / a.speed_mps
        tension = a.paper_tension * (b.tension_N / b.mass_kg) / (a.tension_N / a.mass_kg)
        pairs.append((lp0, tension))
    return pairs


@dataclass(frozen=True)
class CaseAStep:
    """One step of case A: the paper's pair, the recomputed pairs, and deployment maps of both.

    Attributes
    ----------
    step : studies.paper.CaseStep
        The paper's step (description, configuration, printed pair).
    paper_pair : tuple
        (L̃′₀, T̃₀) as printed.
    book_pair : tuple
        Eq. (7) at the stated altitude with the library's constants.
    surface_pair : tuple
        Eq. (7) at h = 0 (:func:`surface_pair`).
    chained_pair : tuple
        From the previous printed pair by ratios (:func:`chained_pairs`).
    claim : Claim
        What the paper concludes for this step.
    paper_map, book_map, surface_map : tetherlib.DeploymentMap or None
        Deployment over the IP grid at the printed, the recomputed and the h = 0 pair.
    """

    step: object
    paper_pair: tuple
    book_pair: tuple
    surface_pair: tuple
    chained_pair: tuple
    claim: Claim
    paper_map: object = None
    book_map: object = None
    surface_map: object = None

    @property
    def label(self):
        return self.step.configuration.label

    @property
    def surface_reproduces(self):
        """(L̃′₀ ok, T̃₀ ok): does the h = 0 pair round to the printed one?"""
        return tuple(reproduces(v, p, CASE_A_DECIMALS) for v, p in zip(self.surface_pair, self.paper_pair))

    @property
    def chained_reproduces(self):
        """(L̃′₀ ok, T̃₀ ok): does the chained pair round to the printed one?"""
        return tuple(reproduces(v, p, CASE_A_DECIMALS) for v, p in zip(self.chained_pair, self.paper_pair))


def case_a(step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, maps=True, steps=CASE_A):
    """Section VI.A step by step: printed, recomputed, h = 0 and chained pairs, and (optionally) the maps.

    Parameters
    ----------
    step_deg, rtol, atol : float
        IP grid step and tolerances of the maps (:func:`tetherlib.deployment_map`).
    maps : bool
        Compute the deployment maps at the printed, the recomputed and the h = 0 pair of every step.
    steps : sequence of studies.paper.CaseStep
        The steps (default: :data:`studies.paper.CASE_A`).

    Returns
    -------
    list of CaseAStep
    """
    chained = chained_pairs(steps)
    result = []
    for step, chain in zip(steps, chained):
        c = step.configuration
        paper_pair = (c.paper_lp0, c.paper_tension)
        book_pair = c.nondimensional
        paper_map = deployment_map(*paper_pair, step_deg, rtol, atol) if maps else None
        book_map = deployment_map(*book_pair, step_deg, rtol, atol) if maps else None
        surface = surface_pair(c)
        surface_map = deployment_map(*surface, step_deg, rtol, atol) if maps else None
        result.append(CaseAStep(step, paper_pair, book_pair, surface, chain,
                                CASE_A_CLAIMS.get(c.label, Claim(None, None)), paper_map, book_map, surface_map))
    return result


def implied_altitudes(configuration, decimals=CASE_A_DECIMALS, mu_m3ps2=EARTH_MU_M3PS2,
                      earth_radius_m=EARTH_RADIUS_M):
    """The altitudes h (m) at which Eq. (7) rounds to the printed pair of a configuration (Section VI.A).

    A printed value p at ``decimals`` decimals stands for [p − u/2, p + u/2].
    L̃′₀ = L̇₀/(Ω L_f) gives Ω = L̇₀/(L_f L̃′₀) and T̃₀ gives Ω² = T₀/(m̄ L_f T̃₀);
    h = (μ/Ω²)^(1/3) − R_e, increasing with both L̃′₀ and T̃₀.  Negative h
    (below the surface) is allowed, so that an interval is never cut.

    Returns
    -------
    lp0_interval, tension_interval : tuple of float
        (lowest h, highest h) consistent with the printed L̃′₀ and with the printed T̃₀, m.
    """
    c = configuration
    half = 0.5 * 10.0 ** (-decimals)

    def altitude(omega_squared):
        return (mu_m3ps2 / omega_squared) ** (1.0 / 3.0) - earth_radius_m

    def from_lp0(lp0):
        return altitude((c.speed_mps / (c.length_m * lp0)) ** 2)

    def from_tension(tension):
        return altitude(c.tension_N / (c.mass_kg * c.length_m * tension))

    return ((from_lp0(c.paper_lp0 - half), from_lp0(c.paper_lp0 + half)),
            (from_tension(c.paper_tension - half), from_tension(c.paper_tension + half)))


def orbital_rate_ratio(altitude_m):
    """Ω(h = 0)/Ω(h): the factor by which using the surface rate shrinks L̃′₀ (its square shrinks T̃₀)."""
    return orbital_rate(0.0) / orbital_rate(altitude_m)


# --------------------------------------------------------------------------------------------
# Case B: mission parameter determination (Section VI.B, Eq. 8, Fig. 22)
# --------------------------------------------------------------------------------------------

def eq8_constants(altitude_m=CASE_B_ALTITUDE_M, length_m=CASE_B_LENGTH_M):
    """Eq. (8)'s two constants: (L_f Ω² in m/s², Ω L_f in m/s), so T̃₀ = (T₀/m̄)/(L_f Ω²), L̃′₀ = L̇₀/(Ω L_f)."""
    omega = orbital_rate(altitude_m)
    length_m = check_positive("length_m", length_m)
    return length_m * omega**2, omega * length_m


@dataclass(frozen=True)
class CaseBRanges:
    """Section VI.B's ranges: T₀/m̄ in N/kg, T̃₀ and L̃′₀, each (low, high)."""

    tension_per_mass: tuple
    tension: tuple
    lp0: tuple
    speed_mps: tuple


def case_b_ranges(altitude_m=CASE_B_ALTITUDE_M, length_m=CASE_B_LENGTH_M, ranges=OPERATING_RANGES):
    """The nondimensional box a design in Section IV's operating ranges can reach (Section VI.B).

    T₀/m̄ runs from T₀,min/m̄,max to T₀,max/m̄,min; Eq. (8) maps it and L̇₀ ∈ [3, 6] m/s
    to T̃₀ and L̃′₀.
    """
    lf_omega2, omega_lf = eq8_constants(altitude_m, length_m)
    per_mass = (ranges.tension_N[0] / ranges.mass_kg[1], ranges.tension_N[1] / ranges.mass_kg[0])
    return CaseBRanges(tension_per_mass=per_mass,
                       tension=tuple(v / lf_omega2 for v in per_mass),
                       lp0=tuple(v / omega_lf for v in ranges.speed_mps),
                       speed_mps=tuple(ranges.speed_mps))


def full_points(grid):
    """The (L̃′₀, T̃₀) of a :class:`tetherlib.Sweep` where AD and PFD are both 100 % (Fig. 22's reading)."""
    rows, columns = np.nonzero((grid.average_deployment >= 100.0) & (grid.full_deployment >= 100.0))
    return [(float(grid.lp0[j]), float(grid.tension[i])) for i, j in zip(rows, columns)]


@dataclass(frozen=True)
class Design:
    """A dimensional design from a chosen nondimensional point (Section VI.B)."""

    lp0: float
    tension: float
    mass_kg: float
    tension_N: float
    speed_mps: float

    @property
    def tension_per_mass(self):
        """T₀/m̄, N/kg."""
        return self.tension_N / self.mass_kg


def case_b_design(chosen=CASE_B_PAPER["chosen"], mass_kg=17.5, altitude_m=CASE_B_ALTITUDE_M,
                  length_m=CASE_B_LENGTH_M):
    """Eq. (8) inverted at the chosen point (L̃′₀, T̃₀) = (2, 1.4) with m̄ = 17.5 kg (Section VI.B)."""
    tension_N, speed_mps = to_dimensional(chosen[0], chosen[1], altitude_m, length_m, mass_kg)
    return Design(chosen[0], chosen[1], mass_kg, tension_N, speed_mps)


# --------------------------------------------------------------------------------------------
# Margins: how far a design is from losing full deployment
# --------------------------------------------------------------------------------------------

def _is_full(lp0, tension, step_deg, rtol, atol):
    result = deployment_map(lp0, tension, step_deg, rtol, atol)
    return result.full_count == result.count


def full_deployment_tension_limit(lp0, tension_start, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL,
                                  relative_tolerance=1e-4, tension_max=220.0):
    """Largest T̃₀ at which every IP still deploys fully, for a fixed L̃′₀ (bisection).

    Starts from ``tension_start`` (which must deploy fully), doubles until a
    tension fails, then bisects to ``relative_tolerance``.  Assumes, as
    Figs. 12–15 show, that full deployment is lost once and for all as T̃₀ grows.

    Returns
    -------
    float or None
        The limit, or ``None`` if ``tension_start`` does not deploy fully;
        ``inf`` if every tension up to ``tension_max`` does.
    """
    lp0 = check_positive("lp0", lp0)
    low = check_positive("tension_start", tension_start)
    relative_tolerance = check_number("relative_tolerance", relative_tolerance, 0.0, 0.5, low_open=True)
    if not _is_full(lp0, low, step_deg, rtol, atol):
        return None
    high = low
    while True:
        high = min(2.0 * high, tension_max)
        if not _is_full(lp0, high, step_deg, rtol, atol):
            break
        if high >= tension_max:
            return math.inf
        low = high
    while high - low > relative_tolerance * low:
        middle = 0.5 * (low + high)
        if _is_full(lp0, middle, step_deg, rtol, atol):
            low = middle
        else:
            high = middle
    return low


def tension_margin_N(altitude_m, length_m, mass_kg, speed_mps, tension_N, step_deg=5.0, rtol=DEFAULT_RTOL,
                     atol=DEFAULT_ATOL, relative_tolerance=1e-4):
    """Largest deployer friction T₀ (N) with full deployment for a dimensional design, or ``None``/``inf``.

    The design (h, L_f, m̄, L̇₀, T₀) is converted by Eq. (7); the limit is
    :func:`full_deployment_tension_limit` converted back to newtons.
    """
    lp0, tension = to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed_mps)
    limit = full_deployment_tension_limit(lp0, tension, step_deg, rtol, atol, relative_tolerance)
    if limit is None or math.isinf(limit):
        return limit
    return to_dimensional(lp0, limit, altitude_m, length_m, mass_kg)[0]


def tension_scan(altitude_m, length_m, mass_kg, speed_mps, tensions_N, step_deg=5.0, rtol=DEFAULT_RTOL,
                 atol=DEFAULT_ATOL):
    """AD and PFD (%) of a design as the deployer friction T₀ varies (one sweep column, not cached).

    Returns
    -------
    ad, pfd : ndarray
        One value per entry of ``tensions_N``.
    """
    tensions_N = np.asarray(tensions_N, dtype=float)
    pairs = [to_nondimensional(altitude_m, length_m, t, mass_kg, speed_mps) for t in tensions_N]
    lp0 = pairs[0][0]
    result = sweep([lp0], [p[1] for p in pairs], step_deg, rtol, atol, progress=False, cache=False)
    return result.average_deployment[:, 0], result.full_deployment[:, 0]


# --------------------------------------------------------------------------------------------
# Windows of the 30 x 30 grid (Figs. 16, 17, 22)
# --------------------------------------------------------------------------------------------

def zoom_ranges(points, lp0_grid=GRID_LP0, tension_grid=GRID_TENSION, margin=1):
    """(L̃′₀ range, T̃₀ range) of the sub-grid around ``points`` (Figs. 16–17), for :meth:`Sweep.select`.

    The window runs from the grid value at or below the smallest coordinate to
    the one at or above the largest, widened by ``margin`` grid cells on each
    side (clipped to the grid).
    """
    margin = check_whole("margin", margin, 0, 100)

    def span(values, grid):
        grid = np.asarray(grid, dtype=float)
        low = int(np.clip(np.searchsorted(grid, min(values), side="right") - 1, 0, grid.size - 1))
        high = int(np.clip(np.searchsorted(grid, max(values), side="left"), 0, grid.size - 1))
        return float(grid[max(low - margin, 0)]), float(grid[min(high + margin, grid.size - 1)])

    points = list(points)
    return span([p[0] for p in points], lp0_grid), span([p[1] for p in points], tension_grid)


def grid_position(value, grid_values):
    """Fractional cell index of ``value`` on a grid axis (linear between cells), to mark a point on
    :func:`tetherlib.plotting.plot_parameter_grid`."""
    grid_values = np.asarray(grid_values, dtype=float)
    return float(np.interp(value, grid_values, np.arange(grid_values.size)))


def grid_axes(grid_points=30, focus=None):
    """A ``grid_points`` × ``grid_points`` window of the book's 30 × 30 grid (all of it for 30).

    Fewer points (for fast runs) keep the consecutive grid values centred on
    ``focus`` = ((L̃′₀ low, high), (T̃₀ low, high)), by default the region the
    case studies read (case A's zoom and case B's box).

    Returns
    -------
    lp0, tension : ndarray
    """
    grid_points = check_whole("grid_points", grid_points, 2, GRID_LP0.size)
    if focus is None:
        zoom = zoom_ranges([(a.paper_lp0, a.paper_tension) for a in (CASE_A[0].configuration,)]
                           + [CASE_A[0].configuration.nondimensional])
        box = case_b_ranges()
        focus = ((min(zoom[0][0], box.lp0[0]), max(zoom[0][1], box.lp0[1])),
                 (min(zoom[1][0], box.tension[0]), max(zoom[1][1], box.tension[1])))

    def window(grid, low, high):
        inside = np.nonzero((grid >= low) & (grid <= high))[0]
        centre = 0.5 * (inside[0] + inside[-1]) if inside.size else 0.5 * (grid.size - 1)
        start = int(np.clip(round(centre - 0.5 * (grid_points - 1)), 0, grid.size - grid_points))
        return grid[start:start + grid_points].copy()

    return window(GRID_LP0, *focus[0]), window(GRID_TENSION, *focus[1])
