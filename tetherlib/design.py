"""Design tool: which deployer friction, mass split and spring speed deploy fully, and with what margin.

A mission (altitude h, tether length L_f) and the ranges a designer can build —
deployer friction T₀, effective mass m̄ (or the end-body masses) and separation
speed L̇₀ — define a box of (L̃′₀, T̃₀) through Eq. (7).  By
:func:`tetherlib.full_deployment.full_deployment_speed` a configuration deploys fully
from every IP of the paper's grid (100 % PFD) iff

    L̃′₀ ≥ √((1 − L₀)(1 + L₀ + 2T̃₀)),   L̃′₀ = L̇₀/(Ω L_f),  T̃₀ = T₀/(m̄ L_f Ω²),

so the design problem has a closed-form answer; every design the tool reports
is also checked with a direct :func:`tetherlib.deployment_map`.

**Margin.**  The margin ε of a design is the largest fraction by which the
separation speed may fall short *and* the friction exceed its design value at
the same time — the configuration ((1 − ε) L̇₀, (1 + ε) T₀) — with 100 % PFD
still guaranteed by the law.  With a = L̃′₀², c = 1 − L₀ and u = 1 − ε, the
condition a u² ≥ c(1 + L₀ + 2T̃₀(2 − u)) gives

    ε = 1 − (−cT̃₀ + √(c²T̃₀² + a c (1 + L₀ + 4T̃₀)))/a          (ε < 0: no full deployment).

The margin grows with L̇₀ and m̄ and falls with T₀, so the largest margin in a
box is always at (lowest T₀, largest m̄, largest L̇₀).  Designers prefer a high
friction (it is hard to guarantee a low one; case study B, Section VI.B), so the
tool also reports the largest T₀ that still keeps a required margin, at the
largest m̄ and L̇₀:

    T̃₀,max(ε) = ((1 − ε)² L̃′₀²/(1 − L₀) − 1 − L₀) / (2(1 + ε)).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ._validation import (
    check_flag,
    check_initial_length,
    check_nonnegative,
    check_number,
    check_positive,
    check_range,
    check_tether_length,
    check_whole,
)
from .core.constants import INITIAL_LENGTH
from .full_deployment import full_deployment_speed
from .maps import compute_map
from .options import DEFAULT_ATOL, DEFAULT_RTOL, Options
from .parameters import effective_mass, orbital_rate, to_nondimensional
from .report import format_design, format_design_markdown


def _required_margin(margin):
    return check_number("margin", margin, 0.0, 1.0, high_open=True)


# --------------------------------------------------------------------------------------------
# Closed forms (nondimensional)
# --------------------------------------------------------------------------------------------

def deployment_margin(lp0, tension, initial_length=INITIAL_LENGTH):
    """Margin ε of a configuration: ((1 − ε) L̃′₀, (1 + ε) T̃₀) is exactly on the 100 % PFD law.

    Parameters
    ----------
    lp0 : float or array_like
        L̃′₀ > 0 (Eq. 7).
    tension : float or array_like
        T̃₀ ≥ 0 (Eq. 7); broadcast against ``lp0``.
    initial_length : float
        L̃(0), in (0, 1).

    Returns
    -------
    float or ndarray
        ε < 1; ε ≥ 0 iff the configuration deploys fully from every IP (ε < 0: by how
        much it falls short, in the same sense: a faster spring and less friction by |ε|
        would just reach the law; for ε ≤ −1 that would need a negative friction).
    """
    scalar = np.ndim(lp0) == 0 and np.ndim(tension) == 0
    if scalar:
        speed = np.float64(check_positive("lp0", lp0))
        t = check_nonnegative("tension", tension)
    else:
        try:
            speed, t = np.asarray(lp0, dtype=float), np.asarray(tension, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"lp0 and tension must be arrays of real numbers, got {lp0!r}, {tension!r}") from None
        if not (np.all(np.isfinite(speed)) and np.all(speed > 0)):
            raise ValueError("lp0 entries must be finite numbers > 0")
        if not (np.all(np.isfinite(t)) and np.all(t >= 0)):
            raise ValueError("tension entries must be finite numbers >= 0")
    initial_length = check_initial_length(initial_length)
    c = 1.0 - initial_length
    with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
        a = speed * speed
        u = (-c * t + np.sqrt(c * c * t * t + a * c * (1.0 + initial_length + 4.0 * t))) / a
    if not np.all(np.isfinite(u)):
        raise ValueError(f"lp0, tension: the margin (1 - u, u = (-cT0 + sqrt(c^2 T0^2 + L'0^2 c (1 + L0 + 4 T0))) "
                         f"/ L'0^2) is not a finite float at lp0={lp0!r}, tension={tension!r}")
    return float(1.0 - u) if scalar else 1.0 - u


def tension_limit(lp0, margin=0.0, initial_length=INITIAL_LENGTH):
    """Largest T̃₀ whose margin at separation speed L̃′₀ is at least ``margin`` (negative: none).

    T̃₀,max = ((1 − ε)² L̃′₀²/(1 − L₀) − 1 − L₀) / (2(1 + ε)); with ε = 0 this is
    :func:`tetherlib.full_deployment.full_deployment_tension`.
    """
    lp0 = check_positive("lp0", lp0)
    margin = _required_margin(margin)
    initial_length = check_initial_length(initial_length)
    return (((1.0 - margin) * lp0) ** 2 / (1.0 - initial_length) - 1.0 - initial_length) / (2.0 * (1.0 + margin))


def speed_needed(tension, margin=0.0, initial_length=INITIAL_LENGTH):
    """Smallest L̃′₀ whose margin at T̃₀ is at least ``margin``: √((1 − L₀)(1 + L₀ + 2(1 + ε)T̃₀))/(1 − ε)."""
    tension = check_nonnegative("tension", tension)
    margin = _required_margin(margin)
    return full_deployment_speed((1.0 + margin) * tension, initial_length) / (1.0 - margin)


# --------------------------------------------------------------------------------------------
# Masses and ranges
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MassRange:
    """The effective-mass range of a design and the end-body masses at its ends.

    Attributes
    ----------
    low, high : float
        m̄ range, kg.
    bodies_low, bodies_high : tuple or None
        (m_A, m_B) in kg giving ``low`` and ``high`` (``None`` when only m̄ was given).
    description : str
        How the range was obtained, for reports.
    """

    low: float
    high: float
    bodies_low: tuple | None = None
    bodies_high: tuple | None = None
    description: str = ""


def effective_mass_range(mass_range_kg=None, *, total_mass_kg=None, min_body_mass_kg=None,
                         body_mass_ranges_kg=None):
    """The range of the effective mass m̄ = m_A m_B/(m_A + m_B) a design can have (Section IV.3).

    Give exactly one of

    * ``mass_range_kg`` = (m̄ low, m̄ high);
    * ``total_mass_kg`` with ``min_body_mass_kg``: m_A + m_B = M, each ≥ m, so
      m̄ ∈ [m(M − m)/M, M/4], the top for equal bodies (paper: M = 70 kg, m = 12 kg →
      [9.94, 17.5] kg, printed as [10, 17.5]);
    * ``body_mass_ranges_kg`` = ((m_A low, m_A high), (m_B low, m_B high)), independent
      ranges: m̄ grows with each mass, so m̄ ∈ [m̄(lows), m̄(highs)].

    Returns
    -------
    MassRange
    """
    given = [mass_range_kg is not None, total_mass_kg is not None or min_body_mass_kg is not None,
             body_mass_ranges_kg is not None]
    if sum(given) != 1:
        raise ValueError("give exactly one of mass_range_kg, total_mass_kg with min_body_mass_kg, "
                         "or body_mass_ranges_kg")
    if mass_range_kg is not None:
        low, high = check_range("mass_range_kg", mass_range_kg, low_open=True)
        return MassRange(low, high, description="given")
    if body_mass_ranges_kg is not None:
        try:
            range_a, range_b = body_mass_ranges_kg
        except (TypeError, ValueError):
            raise ValueError("body_mass_ranges_kg must be two (low, high) pairs, "
                             f"got {body_mass_ranges_kg!r}") from None
        a = check_range("body_mass_ranges_kg", range_a, low_open=True)
        b = check_range("body_mass_ranges_kg", range_b, low_open=True)
        return MassRange(effective_mass(a[0], b[0]), effective_mass(a[1], b[1]), (a[0], b[0]), (a[1], b[1]),
                         f"end bodies m_A in [{a[0]:g}, {a[1]:g}] kg, m_B in [{b[0]:g}, {b[1]:g}] kg")
    if total_mass_kg is None or min_body_mass_kg is None:
        raise ValueError("total_mass_kg and min_body_mass_kg must be given together")
    total = check_positive("total_mass_kg", total_mass_kg)
    smallest = check_number("min_body_mass_kg", min_body_mass_kg, 0.0, total / 2.0, low_open=True)
    half = total / 2.0
    return MassRange(effective_mass(smallest, total - smallest), total / 4.0, (smallest, total - smallest),
                     (half, half), f"{total:g} kg in all, each end body at least {smallest:g} kg")


# --------------------------------------------------------------------------------------------
# Design points and the report
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignPoint:
    """One dimensional design, its nondimensional pair, margin, and the maps that verify it.

    Attributes
    ----------
    tension_N, speed_mps, mass_kg : float
        Deployer friction T₀ (N), separation speed L̇₀ (m/s), effective mass m̄ (kg).
    body_masses_kg : tuple or None
        End-body masses (m_A, m_B) giving ``mass_kg``, when known.
    lp0, tension : float
        (L̃′₀, T̃₀) from Eq. (7).
    margin : float
        :func:`deployment_margin` ε (≥ 0: full deployment guaranteed).
    required_margin : float
        The margin asked for; the *worst case* is ((1 − required) L̇₀, (1 + required) T₀).
    pfd, ad : float
        PFD and AD (%) of a direct deployment map at the design (NaN if not verified).
    worst_pfd, worst_ad : float
        The same at the worst case.
    """

    tension_N: float
    speed_mps: float
    mass_kg: float
    body_masses_kg: tuple | None
    lp0: float
    tension: float
    margin: float
    required_margin: float
    pfd: float = math.nan
    ad: float = math.nan
    worst_pfd: float = math.nan
    worst_ad: float = math.nan

    @property
    def verified(self):
        """True when both maps (design and worst case) give 100 % PFD."""
        return bool(self.pfd >= 100.0 and self.worst_pfd >= 100.0)

    def to_dict(self):
        return {"tension_mN": 1e3 * self.tension_N, "speed_mps": self.speed_mps, "mass_kg": self.mass_kg,
                "body_masses_kg": None if self.body_masses_kg is None else list(self.body_masses_kg),
                "lp0": self.lp0, "tension": self.tension, "margin": self.margin,
                "required_margin": self.required_margin, "pfd": self.pfd, "ad": self.ad,
                "worst_pfd": self.worst_pfd, "worst_ad": self.worst_ad, "verified": self.verified}


def design_point(altitude_m, length_m, tension_N, mass_kg, speed_mps, margin=0.0, *, body_masses_kg=None,
                 step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, initial_length=INITIAL_LENGTH,
                 formulation="cartesian", verify=True):
    """Evaluate one dimensional design: Eq. (7), its margin, and (optionally) the verifying maps.

    Parameters
    ----------
    altitude_m, length_m : float
        Mission: altitude h (m, ≥ 0) and tether length L_f (m, > 0).
    tension_N, mass_kg, speed_mps : float
        Design: friction T₀ (N, ≥ 0), effective mass m̄ (kg, > 0), separation speed L̇₀ (m/s, > 0).
    margin : float
        Required margin in [0, 1): the worst case ((1 − margin) L̇₀, (1 + margin) T₀) is also mapped.
    body_masses_kg : tuple, optional
        (m_A, m_B), reported only.
    step_deg, rtol, atol, initial_length, formulation
        Settings of the verifying :func:`tetherlib.deployment_map` (``step_deg`` must divide 90, so that
        the grid contains φ₀ = ±90°, where the law is exact).
    verify : bool
        Run the two deployment maps.

    Returns
    -------
    DesignPoint
    """
    options = _options(step_deg, rtol, atol, initial_length, formulation)
    return _point(altitude_m, length_m, tension_N, mass_kg, speed_mps, _required_margin(margin), body_masses_kg,
                  options, check_flag("verify", verify))


def _options(step_deg, rtol, atol, initial_length, formulation):
    """The :class:`~tetherlib.options.Options` of the verifying maps."""
    return Options(rtol=rtol, atol=atol, initial_length=initial_length, formulation=formulation, step_deg=step_deg)


def _point(altitude_m, length_m, tension_N, mass_kg, speed_mps, required, bodies, options, verify):
    lp0, tension = to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed_mps)
    values = dict(tension_N=float(tension_N), speed_mps=float(speed_mps), mass_kg=float(mass_kg),
                  body_masses_kg=None if bodies is None else tuple(float(m) for m in bodies),
                  lp0=lp0, tension=tension, margin=deployment_margin(lp0, tension, options.initial_length),
                  required_margin=required)
    if verify:
        nominal = compute_map(lp0, tension, options)
        worst = compute_map((1.0 - required) * lp0, (1.0 + required) * tension, options)
        values.update(pfd=nominal.full_deployment, ad=nominal.average_deployment,
                      worst_pfd=worst.full_deployment, worst_ad=worst.average_deployment)
    return DesignPoint(**values)


@dataclass(frozen=True)
class DesignReport:
    """What :func:`design` finds for a mission and the ranges of the design parameters.

    Attributes
    ----------
    altitude_m, length_m : float
        The mission.
    tension_range_N, speed_range_mps : tuple
        (low, high) of T₀ (N) and L̇₀ (m/s).
    masses : MassRange
        The m̄ range (and end-body masses at its ends).
    required_margin : float
        ε asked for.
    orbital_rate : float
        Ω, rad/s.
    lp0_range, tension_range : tuple
        The nondimensional box: L̃′₀ from the speeds, T̃₀ from T₀/m̄ (Eq. 7).
    reachable : bool
        Some design in the box deploys fully (largest margin ≥ 0).
    meets_margin : bool
        Some design in the box has margin ≥ ``required_margin``.
    largest_margin : DesignPoint
        The design with the largest margin: lowest T₀, largest m̄, largest L̇₀.
    highest_tension : DesignPoint or None
        The largest T₀ in the range (rounded down to ``resolution_N``) whose margin is at least
        ``required_margin``, at the largest m̄ and L̇₀; ``None`` if none.
    tension_limit_N : float
        That largest T₀ before clipping to the range and rounding (may lie outside the range;
        negative: none).
    speed_needed_mps : float
        Separation speed that the *highest* T₀ of the range needs, at the largest m̄, for the
        required margin (may exceed the range).
    feasible_fraction : float
        Share of the (T₀, L̇₀) rectangle with margin ≥ required at the largest m̄.
    full_fraction : float
        Share of that rectangle that deploys fully (margin ≥ 0).
    box_fraction : float
        Share of the whole (T₀, m̄, L̇₀) box (m̄ uniform) with margin ≥ required.
    checked : bool
        The reported designs were verified with deployment maps.
    tension_grid_N, speed_grid_mps, mass_grid_kg : ndarray
        Plot-ready axes.
    margin_grid : ndarray, shape (n_mass, n_tension, n_speed)
        ε at every grid point.
    feasible_fraction_by_mass : ndarray
        ``feasible_fraction`` for each entry of ``mass_grid_kg``.
    """

    altitude_m: float
    length_m: float
    tension_range_N: tuple
    speed_range_mps: tuple
    masses: MassRange
    required_margin: float
    orbital_rate: float
    lp0_range: tuple
    tension_range: tuple
    reachable: bool
    meets_margin: bool
    largest_margin: DesignPoint
    highest_tension: DesignPoint | None
    tension_limit_N: float
    speed_needed_mps: float
    feasible_fraction: float
    full_fraction: float
    box_fraction: float
    checked: bool
    tension_grid_N: np.ndarray = field(repr=False)
    speed_grid_mps: np.ndarray = field(repr=False)
    mass_grid_kg: np.ndarray = field(repr=False)
    margin_grid: np.ndarray = field(repr=False)
    feasible_fraction_by_mass: np.ndarray = field(repr=False)
    initial_length: float = INITIAL_LENGTH

    def boundary_speed_mps(self, tension_N, mass_kg, margin=0.0):
        """Smallest L̇₀ (m/s) with margin ≥ ``margin`` at friction(s) ``tension_N`` and effective mass ``mass_kg``.

        ``margin = 0`` is the 100 % PFD boundary in the (T₀, L̇₀) plane.
        """
        tension_N = np.asarray(tension_N, dtype=float)
        mass_kg = check_positive("mass_kg", mass_kg)
        margin = _required_margin(margin)
        tension = (1.0 + margin) * tension_N / (mass_kg * self.length_m * self.orbital_rate**2)
        lp0 = np.sqrt((1.0 - self.initial_length) * (1.0 + self.initial_length + 2.0 * tension)) / (1.0 - margin)
        return lp0 * self.orbital_rate * self.length_m

    @property
    def designs(self):
        """The reported designs: ``{"largest margin": ..., "highest tension": ...}`` (those that exist)."""
        found = {"largest margin": self.largest_margin}
        if self.highest_tension is not None:
            found["highest tension"] = self.highest_tension
        return found

    @property
    def verified(self):
        """Every reported design that should deploy fully does so in its maps (design and worst case)."""
        return all(point.verified for point in self.designs.values() if point.margin >= point.required_margin)

    def to_dict(self):
        """JSON-ready summary (no grids)."""
        return {
            "mission": {"altitude_km": self.altitude_m / 1e3, "length_km": self.length_m / 1e3},
            "ranges": {"tension_mN": [1e3 * v for v in self.tension_range_N],
                       "speed_mps": list(self.speed_range_mps),
                       "mass_kg": [self.masses.low, self.masses.high],
                       "mass_description": self.masses.description,
                       "lp0": list(self.lp0_range), "tension": list(self.tension_range)},
            "required_margin": self.required_margin,
            "reachable": self.reachable, "meets_margin": self.meets_margin,
            "largest_margin": self.largest_margin.to_dict(),
            "highest_tension": None if self.highest_tension is None else self.highest_tension.to_dict(),
            "tension_limit_mN": 1e3 * self.tension_limit_N,
            "speed_needed_mps": self.speed_needed_mps,
            "feasible_fraction": self.feasible_fraction, "full_fraction": self.full_fraction,
            "box_fraction": self.box_fraction, "verified": self.verified if self.checked else None,
        }

    def summary(self):
        """A designer-readable report (several lines of text: :func:`tetherlib.report.format_design`)."""
        return format_design(self.to_dict())

    def summary_markdown(self):
        """The report as Markdown: prose and a table of the designs
        (:func:`tetherlib.report.format_design_markdown`)."""
        return format_design_markdown(self.to_dict())


def _fraction_above(needed, low, high):
    """Share of [low, high] above each ``needed`` value (an indicator when low == high)."""
    if high == low:
        return (needed <= high).astype(float)
    return np.clip((high - np.maximum(needed, low)) / (high - low), 0.0, 1.0)


def _mean(values, axis_low, axis_high, axis=-1):
    return np.mean(values, axis=axis) if axis_high > axis_low else np.take(values, 0, axis=axis)


def design(altitude_m, length_m, tension_range_N, speed_range_mps, mass_range_kg=None, *,
           total_mass_kg=None, min_body_mass_kg=None, body_mass_ranges_kg=None, margin=0.0,
           step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, initial_length=INITIAL_LENGTH,
           formulation="cartesian", points=41, mass_points=4, resolution_N=1e-4, verify=True):
    """Find the designs that deploy fully (100 % PFD) within the ranges a designer can build.

    Parameters
    ----------
    altitude_m : float
        Orbital altitude h, m (≥ 0).
    length_m : float
        Tether length L_f, m (> 0).
    tension_range_N : (float, float)
        Deployer friction T₀ range, N (0 ≤ low ≤ high; a single number is a fixed T₀).
    speed_range_mps : (float, float)
        Separation speed L̇₀ range, m/s (0 < low ≤ high).
    mass_range_kg, total_mass_kg, min_body_mass_kg, body_mass_ranges_kg
        The effective mass, one way (see :func:`effective_mass_range`).
    margin : float
        Required margin ε in [0, 1) (see the module docstring); 0: just full deployment.
    step_deg, rtol, atol, initial_length, formulation
        Settings of the verifying :func:`tetherlib.deployment_map` runs (``step_deg`` divides 90).
    points : int
        Values per axis of the plot-ready (T₀, L̇₀) grid, 2 to 401.
    mass_points : int
        Values of m̄ in the grid, 1 to 50 (evenly spaced from low to high).
    resolution_N : float
        The highest-tension design's T₀ is rounded down to a multiple of this (N, > 0; default 0.1 mN),
        which also keeps its worst case strictly inside the full-deployment region.
    verify : bool
        Run the deployment maps of the reported designs (default; ``False`` only for quick scans).

    Returns
    -------
    DesignReport
    """
    altitude_m = check_nonnegative("altitude_m", altitude_m)  # its upper end: orbital_rate, below
    length_m = check_positive("length_m", length_m)
    tension_lo, tension_hi = check_range("tension_range_N", tension_range_N)
    speed_lo, speed_hi = check_range("speed_range_mps", speed_range_mps, low_open=True)
    masses = effective_mass_range(mass_range_kg, total_mass_kg=total_mass_kg, min_body_mass_kg=min_body_mass_kg,
                                  body_mass_ranges_kg=body_mass_ranges_kg)
    required = _required_margin(margin)
    options = _options(step_deg, rtol, atol, initial_length, formulation)
    points = check_whole("points", points, 2, 401)
    mass_points = check_whole("mass_points", mass_points, 1, 50)
    resolution_N = check_positive("resolution_N", resolution_N)
    verify = check_flag("verify", verify)
    l0 = options.initial_length

    omega = orbital_rate(altitude_m)
    check_tether_length(altitude_m, length_m)
    scale_tension = length_m * omega**2          # T̃₀ = (T₀/m̄)/scale_tension  (Eq. 8)
    scale_speed = omega * length_m               # L̃′₀ = L̇₀/scale_speed
    lp0_range = (speed_lo / scale_speed, speed_hi / scale_speed)
    tension_range = (tension_lo / masses.high / scale_tension, tension_hi / masses.low / scale_tension)
    # Every pair a verifying map may run (the worst case too) must be in the integrator's range.
    options.check_kernel_range([(1.0 - required) * lp0_range[0], lp0_range[1]],
                               [(1.0 + required) * tension_range[1]], names={"lp0": "L'0 from speed_range_mps, altitude_m and length_m",
                                      "tension": "T0 from tension_range_N, the masses, altitude_m and length_m"})

    def margins(tension_N, mass_kg, speed_mps):
        return deployment_margin(np.asarray(speed_mps) / scale_speed,
                                 np.asarray(tension_N) / (np.asarray(mass_kg) * scale_tension), l0)

    best_margin = float(margins(tension_lo, masses.high, speed_hi))
    largest = _point(altitude_m, length_m, tension_lo, masses.high, speed_hi, required, masses.bodies_high,
                     options, verify)

    limit = tension_limit(speed_hi / scale_speed, required, l0) * masses.high * scale_tension
    highest = None
    if limit >= tension_lo:
        chosen = tension_hi if limit >= tension_hi else max(tension_lo, math.floor(limit / resolution_N) * resolution_N)
        highest = _point(altitude_m, length_m, chosen, masses.high, speed_hi, required, masses.bodies_high,
                         options, verify)
    needed = speed_needed(tension_hi / masses.high / scale_tension, required, l0) * scale_speed

    # Plot-ready grid and feasible shares (the speed axis in closed form).
    tension_grid = np.linspace(tension_lo, tension_hi, points)
    speed_grid = np.linspace(speed_lo, speed_hi, points)
    mass_grid = np.linspace(masses.low, masses.high, mass_points) if mass_points > 1 else np.array([masses.high])
    margin_grid = margins(tension_grid[None, :, None], mass_grid[:, None, None], speed_grid[None, None, :])
    fine_tension = np.linspace(tension_lo, tension_hi, 2001)
    fine_mass = np.linspace(masses.low, masses.high, 201)

    def share(mass_kg, margin):
        tension = (1.0 + margin) * fine_tension[None, :] / (np.asarray(mass_kg)[:, None] * scale_tension)
        speed = np.sqrt((1.0 - l0) * (1.0 + l0 + 2.0 * tension)) / (1.0 - margin) * scale_speed
        return _mean(_fraction_above(speed, speed_lo, speed_hi), tension_lo, tension_hi)

    by_mass = share(mass_grid, required)
    box = float(_mean(share(fine_mass, required), masses.low, masses.high))
    feasible = float(share([masses.high], required)[0])
    full = float(share([masses.high], 0.0)[0])
    return DesignReport(
        altitude_m=altitude_m, length_m=length_m, tension_range_N=(tension_lo, tension_hi),
        speed_range_mps=(speed_lo, speed_hi), masses=masses, required_margin=required, orbital_rate=omega,
        lp0_range=lp0_range, tension_range=tension_range, reachable=best_margin >= 0.0,
        meets_margin=best_margin >= required, largest_margin=largest, highest_tension=highest,
        tension_limit_N=float(limit), speed_needed_mps=float(needed),
        feasible_fraction=feasible, full_fraction=full, box_fraction=box, checked=bool(verify),
        tension_grid_N=tension_grid, speed_grid_mps=speed_grid, mass_grid_kg=mass_grid,
        margin_grid=margin_grid, feasible_fraction_by_mass=np.asarray(by_mass), initial_length=l0)


def design_margin(altitude_m, length_m, tension_N, mass_kg, speed_mps, initial_length=INITIAL_LENGTH):
    """Margin ε (:func:`deployment_margin`) of a dimensional design, via Eq. (7)."""
    lp0, tension = to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed_mps)
    return deployment_margin(lp0, tension, initial_length)
