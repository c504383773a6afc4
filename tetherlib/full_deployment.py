"""Where full deployment begins: the boundaries PFD = 100 % and PFD > 0 in the (L̃′₀, T̃₀) plane.

Two facts of the model (Eqs. 4–6) fix the upper boundary in closed form.

* **The polar IPs φ₀ = ±90° are the hardest to deploy from.**  There the tether
  lies on the orbit normal, φ′ ≡ 0, and Eq. (4) reduces to L″ = −L − T̃₀, so
  L′² = L̃′₀² + (L₀ + T̃₀)² − (L + T̃₀)² (energy, or the Jacobi integral with
  no angular motion).  That IP deploys fully iff L′ stays positive up to L = 1:

      L̃′₀ ≥ √((1 + T̃₀)² − (L₀ + T̃₀)²) = √((1 − L₀)(1 + L₀ + 2T̃₀)) ≈ √(1 + 2T̃₀).

  Every other IP of the paper's grid deploys fully at that speed too (measured
  over T̃₀ ∈ [0.1, 220]: :func:`check_full_deployment_speed`,
  :func:`threshold_map`), so on any IP grid that contains φ₀ = ±90° — the paper's
  5° grid does, as does every step dividing 90° — this is *the* speed of 100 % PFD
  (:func:`full_deployment_speed`).
* **The gravity-gradient potential is largest on the pole.**  The Jacobi integral

      J = ½(L′² + L²θ′²cos²φ + L²φ′²) − (3/2)L²cos²θcos²φ + ½L²sin²φ + T̃₀L

  is conserved (:func:`tetherlib.core.equations.jacobi_integral`).  Its potential
  per L², u = −(3/2)cos²θcos²φ + ½sin²φ, lies in [−3/2, ½] with ½ only on the
  pole: other IPs have energy to spare, but their angular motion can take some of
  it, so that they deploy further is measured, not proven (:func:`energy_budget`).

The lower boundary, the onset of any full deployment (PFD > 0), is measured by
bisection on L̃′₀ (:func:`onset`); the Jacobi integral with angular kinetic
energy ≥ 0 and u ≥ −3/2 gives a necessary condition below it
(:func:`onset_bound`, ≈ √(2T̃₀ − 3) for T̃₀ ≥ 3).
"""

import math
from dataclasses import dataclass

import numpy as np

from ._validation import (
    check_array,
    check_attitude,
    check_fraction,
    check_nonnegative,
    check_number,
    check_pair,
    check_positive,
    check_relative_tolerance,
)
from .core.constants import INITIAL_LENGTH
from .core.equations import jacobi_integral_cartesian
from .core.grid import attitude_angles
from .core.stepper import FULL
from .integration import integrate_tasks
from .maps import compute_map
from .options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, Options
from .trajectory import trajectory


def _initial_length(initial_length):
    """L̃(0) in (0, 1), for the closed forms (the integrator needs [√τ, 1): :class:`~tetherlib.options.Options`)."""
    return check_fraction("initial_length", initial_length)


def _tensions(tension):
    """Scalar or 1-D array of T̃₀ ≥ 0; returns (array, was_scalar)."""
    if np.ndim(tension) == 0:
        return np.array([check_nonnegative("tension", tension)]), True
    shape = np.shape(tension)
    return check_array("tension", np.ravel(tension), 0.0, math.inf, high_open=True).reshape(shape), False


def _same_shape(values, scalar):
    return float(values[0]) if scalar else values


# --------------------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------------------

def full_deployment_speed(tension, initial_length=INITIAL_LENGTH):
    """Smallest L̃′₀ that gives 100 % PFD at T̃₀ on an IP grid containing φ₀ = ±90° (the paper's 5° grid).

    It is the speed at which the polar IP (tether along the orbit normal) just
    reaches L̃ = 1: from L″ = −L − T̃₀ (Eq. 4 with φ = ±90°, φ′ = 0),

        L̃′₀ = √((1 + T̃₀)² − (L₀ + T̃₀)²) = √((1 − L₀)(1 + L₀ + 2T̃₀)).

    All other IPs of the grid deploy fully at this speed (measured over
    T̃₀ ∈ [0.1, 220], see :func:`check_full_deployment_speed`), so 100 % PFD holds
    for every L̃′₀ above it and fails below it.

    Parameters
    ----------
    tension : float or array_like
        Nondimensional tension T̃₀ = T₀/(m̄ L_f Ω²) (Eq. 7), ≥ 0 (any array shape).
    initial_length : float
        L̃(0) = L₀, in (0, 1) (paper: 1e-5).

    Returns
    -------
    float or ndarray
        L̃′₀ = L̇₀/(Ω L_f), same shape as ``tension``.
    """
    values, scalar = _tensions(tension)
    initial_length = _initial_length(initial_length)
    return _same_shape(np.sqrt((1.0 - initial_length) * (1.0 + initial_length + 2.0 * values)), scalar)


def full_deployment_tension(lp0, initial_length=INITIAL_LENGTH):
    """Largest T̃₀ with 100 % PFD at separation speed L̃′₀: :func:`full_deployment_speed` inverted.

    T̃₀ = (L̃′₀²/(1 − L₀) − 1 − L₀)/2.  Negative when L̃′₀ < √(1 − L₀²): then even
    T̃₀ = 0 leaves the polar IP short of full length.

    Parameters
    ----------
    lp0 : float or array_like
        L̃′₀ (> 0), Eq. (7).
    initial_length : float
        L̃(0), in (0, 1).
    """
    if np.ndim(lp0) == 0:
        values, scalar = np.array([check_positive("lp0", lp0)]), True
    else:
        values = check_array("lp0", np.ravel(lp0), 0.0, math.inf, low_open=True, high_open=True)
        values, scalar = values.reshape(np.shape(lp0)), False
    initial_length = _initial_length(initial_length)
    return _same_shape(0.5 * (values**2 / (1.0 - initial_length) - 1.0 - initial_length), scalar)


def onset_bound(tension, initial_length=INITIAL_LENGTH):
    """A necessary condition for any full deployment (PFD > 0), from the Jacobi integral.

    With θ′(0) = φ′(0) = 0, J(0) = ½L̃′₀² + L₀²u₀ + T̃₀L₀ where
    u = −(3/2)cos²θcos²φ + ½sin²φ ∈ [−3/2, ½].  Later, with angular kinetic energy
    ≥ 0 and u ≥ −3/2,

        ½L′² ≤ ½L̃′₀² + ½L₀² + T̃₀L₀ − T̃₀L + (3/2)L²,

    and L′ must stay positive for every L in [L₀, 1], so no IP can deploy fully unless

        L̃′₀² ≥ max over L in [L₀, 1] of 2T̃₀(L − L₀) − 3L² − L₀²

    (≈ T̃₀²/3 for T̃₀ ≤ 3 and 2T̃₀ − 3 above).  Returns the square root (0 if the
    maximum is negative).
    """
    values, scalar = _tensions(tension)
    initial_length = _initial_length(initial_length)
    length = np.clip(values / 3.0, initial_length, 1.0)
    square = 2.0 * values * (length - initial_length) - 3.0 * length**2 - initial_length**2
    return _same_shape(np.sqrt(np.maximum(square, 0.0)), scalar)


def frozen_attitude_speed(tension, pitch_deg=0.0, roll_deg=0.0, initial_length=INITIAL_LENGTH):
    """Full-deployment speed of one IP if the tether kept its inertial direction (fast-deployment limit).

    A tether spooled out from L₀ ≈ 0 starts with no inertial angular momentum, so
    while it deploys quickly it keeps its direction in inertial space: θ′ ≈ −1,
    φ′ ≈ 0, and Eq. (4) becomes L″ = L(3c² − 1) − T̃₀ with c = cos θ₀ cos φ₀.
    Then ½L′² = ½L̃′₀² − T̃₀(L − L₀) + ½(3c² − 1)(L² − L₀²), and full deployment
    needs L̃′₀² ≥ max over L in [L₀, 1] of 2T̃₀(L − L₀) − (3c² − 1)(L² − L₀²):
    ≈ 2T̃₀ + 1 − 3c² for large T̃₀.  On the pole (c = 0) this is exact
    (:func:`full_deployment_speed`); elsewhere it neglects the drift of θ and the
    gravity-gradient torque, which matter when the deployment is slow (small T̃₀).

    Parameters
    ----------
    tension : float or array_like
        T̃₀ ≥ 0.
    pitch_deg, roll_deg : float
        The IP θ₀, φ₀ in degrees, each in [−90, 90].
    initial_length : float
        L̃(0), in (0, 1).
    """
    values, scalar = _tensions(tension)
    pitch, roll = (math.radians(angle) for angle in check_attitude(pitch_deg, roll_deg))
    initial_length = _initial_length(initial_length)
    stiffness = 3.0 * (math.cos(pitch) * math.cos(roll)) ** 2 - 1.0

    def square(length):
        return 2.0 * values * (length - initial_length) - stiffness * (length**2 - initial_length**2)

    candidates = [square(np.ones_like(values)), square(np.full_like(values, initial_length))]
    if stiffness > 0.0:
        candidates.append(square(np.clip(values / stiffness, initial_length, 1.0)))
    return _same_shape(np.sqrt(np.maximum(np.max(candidates, axis=0), 0.0)), scalar)


# --------------------------------------------------------------------------------------------
# Measurements
# --------------------------------------------------------------------------------------------

def _is_full_somewhere(lp0, tension, options):
    return compute_map(lp0, tension, options).full_count > 0


@dataclass(frozen=True)
class Onset:
    """Where the first IP of the grid deploys fully, at one T̃₀ (from :func:`onset`).

    Attributes
    ----------
    tension : float
        T̃₀.
    speed : float
        Smallest L̃′₀ found with PFD > 0 (upper end of the final bisection bracket).
    lower : float
        Largest L̃′₀ found with PFD = 0 (lower end of the bracket).
    pitch_deg, roll_deg : ndarray
        The IPs that deploy fully at ``speed`` (usually one, or a ±φ₀ pair).
    bound : float
        :func:`onset_bound` at this T̃₀ (a necessary condition: ≤ ``lower``).
    full_speed : float
        :func:`full_deployment_speed` at this T̃₀ (100 % PFD).
    """

    tension: float
    speed: float
    lower: float
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    bound: float
    full_speed: float


def onset(tension, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *, initial_length=INITIAL_LENGTH,
          relative_tolerance=1e-4):
    """Measure the onset of full deployment: the smallest L̃′₀ at which some IP of the grid deploys fully.

    Bisection on L̃′₀ with :func:`tetherlib.deployment_map`, between
    :func:`onset_bound` (no IP can deploy fully below it) and 1.001 ×
    :func:`full_deployment_speed` (every IP does), until the bracket is narrower
    than ``relative_tolerance`` × its upper end.  The bracket ends keep
    PFD = 0 (``lower``) and PFD > 0 (``speed``) whatever the shape of PFD(L̃′₀).

    Parameters
    ----------
    tension : float
        T̃₀ > 0.  (At T̃₀ = 0 the onset is 0: with no friction the gravity gradient
        along the local vertical pulls any separation out to full length.)
    step_deg, rtol, atol, initial_length
        As for :func:`tetherlib.deployment_map`.
    relative_tolerance : float
        Relative width of the final bracket, in [ε, 0.1] with ε = 2⁻⁵² ≈ 2.2e-16: no bisection on floats gets
        narrower (:data:`~tetherlib._validation.BISECTION_TOLERANCE_MIN`).

    Returns
    -------
    Onset
    """
    tension = check_positive("tension", tension)
    relative_tolerance = check_relative_tolerance("relative_tolerance", relative_tolerance)
    initial_length = _initial_length(initial_length)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, step_deg=step_deg)
    bound = onset_bound(tension, initial_length)
    full_speed = full_deployment_speed(tension, initial_length)
    low = max(bound, 1e-6)
    high = 1.001 * full_speed
    if _is_full_somewhere(low, tension, options):  # pragma: no cover
        raise RuntimeError(f"an IP deploys fully at the Jacobi bound L'0 = {low:g} (tension={tension:g}), "
                           "which the bound forbids: check the tolerances")
    while high - low > relative_tolerance * high:
        middle = 0.5 * (low + high)
        if _is_full_somewhere(middle, tension, options):
            high = middle
        else:
            low = middle
    result = compute_map(high, tension, options)
    rows, columns = np.nonzero(result.outcome == FULL)
    return Onset(tension=tension, speed=high, lower=low, pitch_deg=result.pitch_deg[rows],
                 roll_deg=result.roll_deg[columns], bound=bound, full_speed=full_speed)


def onset_speed(tension, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *, initial_length=INITIAL_LENGTH,
                relative_tolerance=1e-4):
    """Smallest L̃′₀ with PFD > 0 at T̃₀ > 0 (measured; :attr:`Onset.speed` of :func:`onset`)."""
    return onset(tension, step_deg, rtol, atol, initial_length=initial_length,
                 relative_tolerance=relative_tolerance).speed


@dataclass(frozen=True)
class ThresholdMap:
    """Per-IP full-deployment speed over the θ₀ × φ₀ grid at one T̃₀ (from :func:`threshold_map`).

    Attributes
    ----------
    tension : float
        T̃₀.
    pitch_deg, roll_deg : ndarray
        Grid axes (rows θ₀, columns φ₀), degrees.
    speed : ndarray, shape (len(pitch_deg), len(roll_deg))
        Smallest L̃′₀ found at which the IP deploys fully (upper bracket end).
    lower : ndarray
        Largest L̃′₀ found at which it does not (lower bracket end).
    full_speed : float
        :func:`full_deployment_speed` at T̃₀ (the polar IP's exact threshold).
    """

    tension: float
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    speed: np.ndarray
    lower: np.ndarray
    full_speed: float

    @property
    def hardest(self):
        """(θ₀, φ₀, speed) of the IP that needs the largest L̃′₀ (first in row order)."""
        i, j = np.unravel_index(np.argmax(self.speed), self.speed.shape)
        return float(self.pitch_deg[i]), float(self.roll_deg[j]), float(self.speed[i, j])

    @property
    def easiest(self):
        """(θ₀, φ₀, speed) of the IP that deploys fully at the smallest L̃′₀."""
        i, j = np.unravel_index(np.argmin(self.speed), self.speed.shape)
        return float(self.pitch_deg[i]), float(self.roll_deg[j]), float(self.speed[i, j])

    @property
    def off_pole_hardest(self):
        """(θ₀, φ₀, speed) of the hardest IP with |φ₀| < 90° (first in row order)."""
        columns = np.flatnonzero(np.abs(self.roll_deg) < 90.0)
        speeds = self.speed[:, columns]
        i, j = np.unravel_index(np.argmax(speeds), speeds.shape)
        return float(self.pitch_deg[i]), float(self.roll_deg[columns[j]]), float(speeds[i, j])


def threshold_map(tension, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *, initial_length=INITIAL_LENGTH,
                  relative_tolerance=1e-4, max_steps=DEFAULT_MAX_STEPS):
    """For every IP of the grid, the smallest L̃′₀ at which it deploys fully at T̃₀ (simultaneous bisection).

    Each IP's bracket starts at [:func:`onset_bound`, 1.001 × :func:`full_deployment_speed`]
    (widened upwards if an IP does not deploy fully at its top) and is halved
    until narrower than ``relative_tolerance`` × its upper end; all IPs are
    integrated together by the parallel kernel (:mod:`tetherlib.integration`), using the
    grid's symmetries.  The maximum over the grid is the 100 % PFD speed, the
    minimum the onset of PFD > 0 (both to the bracket width).

    Parameters
    ----------
    tension : float
        T̃₀ > 0 (see :func:`onset`).
    step_deg, rtol, atol, initial_length, max_steps
        As for :func:`tetherlib.deployment_map`.
    relative_tolerance : float
        Relative bracket width, in [ε, 0.1] (ε ≈ 2.2e-16, as for :func:`onset`).

    Returns
    -------
    ThresholdMap
    """
    tension = check_positive("tension", tension)
    relative_tolerance = check_relative_tolerance("relative_tolerance", relative_tolerance)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, max_steps=max_steps, step_deg=step_deg)
    angles = attitude_angles(options.step_deg)
    reduced = options.reduced_grid()
    count = reduced.task_pitch_deg.size
    tensions, tasks = np.full(count, tension), np.arange(count)
    full_speed = full_deployment_speed(tension, options.initial_length)

    def full(speeds):
        run = integrate_tasks(speeds, tensions, tasks, reduced.task_pitch_deg, reduced.task_roll_deg, options)
        return run.outcome == FULL

    low = np.full(count, max(onset_bound(tension, options.initial_length), 1e-6))
    high = np.full(count, 1.001 * full_speed)
    options.check_kernel_range(high, tension, names={  # as compute_map does for onset's maps
        "lp0": f"the bisection's top speed 1.001 x full_deployment_speed(tension={tension:g})"})
    for _ in range(60):
        short = ~full(high)
        if not short.any():
            break
        low[short] = high[short]
        high[short] *= 2.0
    while np.any(high - low > relative_tolerance * high):
        middle = 0.5 * (low + high)
        ok = full(middle)
        high = np.where(ok, middle, high)
        low = np.where(ok, low, middle)
    return ThresholdMap(tension=tension, pitch_deg=angles, roll_deg=angles, speed=high[reduced.source],
                        lower=low[reduced.source], full_speed=full_speed)


@dataclass(frozen=True)
class LawCheck:
    """PFD just above and just below :func:`full_deployment_speed` (from :func:`check_full_deployment_speed`).

    Attributes
    ----------
    tension : ndarray
        T̃₀ values.
    speed : ndarray
        :func:`full_deployment_speed` at each.
    factor : float
        Relative offset: maps at (1 + factor) × and (1 − factor) × ``speed``.
    pfd_above, pfd_below, ad_above, ad_below : ndarray
        PFD and AD (%) of those maps.
    short_below : list of ndarray
        Per T̃₀, the distinct |φ₀| (deg) of the IPs that fail to deploy fully below the law.
    """

    tension: np.ndarray
    speed: np.ndarray
    factor: float
    pfd_above: np.ndarray
    pfd_below: np.ndarray
    ad_above: np.ndarray
    ad_below: np.ndarray
    short_below: list

    @property
    def holds(self):
        """True when PFD is 100 % above the law and below 100 % under it at every T̃₀."""
        return bool(np.all(self.pfd_above >= 100.0) and np.all(self.pfd_below < 100.0))


def check_full_deployment_speed(tensions, factor=1e-3, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
                                initial_length=INITIAL_LENGTH):
    """Deployment maps at (1 ± ``factor``) × :func:`full_deployment_speed` for each T̃₀.

    Parameters
    ----------
    tensions : array_like
        T̃₀ values (≥ 0).
    factor : float
        Relative offset from the law, in (0, 0.5).
    step_deg, rtol, atol, initial_length
        As for :func:`tetherlib.deployment_map`; ``step_deg`` divides 90, so the
        grid contains φ₀ = ±90°.

    Returns
    -------
    LawCheck
    """
    tensions = check_array("tensions", tensions, 0.0, math.inf, high_open=True)
    factor = check_number("factor", factor, 0.0, 0.5, low_open=True, high_open=True)
    speeds = full_deployment_speed(tensions, initial_length)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, step_deg=step_deg)
    columns = {name: np.empty(tensions.size) for name in ("pfd_above", "pfd_below", "ad_above", "ad_below")}
    short = []
    for k, (tension, speed) in enumerate(zip(tensions, speeds)):
        above = compute_map((1 + factor) * speed, tension, options)
        below = compute_map((1 - factor) * speed, tension, options)
        columns["pfd_above"][k], columns["ad_above"][k] = above.full_deployment, above.average_deployment
        columns["pfd_below"][k], columns["ad_below"][k] = below.full_deployment, below.average_deployment
        short.append(np.unique(np.abs(below.roll_deg[np.nonzero(below.outcome != FULL)[1]])))
    return LawCheck(tension=tensions, speed=speeds, factor=factor, short_below=short, **columns)


@dataclass(frozen=True)
class EnergyBudget:
    """Terms of the Jacobi integral along one deployment (from :func:`energy_budget`).

    J = radial + angular + potential + tension_work, with (per unit m̄ L_f² Ω²)
    radial = ½L′², angular = ½L²(θ′²cos²φ + φ′²) (rotating frame),
    potential = L²u with u = −(3/2)cos²θcos²φ + ½sin²φ, tension_work = T̃₀L.

    Attributes
    ----------
    time, length, radial, angular, potential, tension_work, jacobi : ndarray
        Along the accepted steps of the run.
    final_length : float
    outcome : int
    """

    time: np.ndarray
    length: np.ndarray
    radial: np.ndarray
    angular: np.ndarray
    potential: np.ndarray
    tension_work: np.ndarray
    jacobi: np.ndarray
    final_length: float
    outcome: int

    @property
    def pole_potential(self):
        """The potential the same length would have on the pole, ½L² (the largest possible)."""
        return 0.5 * self.length**2


def energy_budget(lp0, tension, pitch_deg, roll_deg, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
                  initial_length=INITIAL_LENGTH, max_step=0.01):
    """Split the Jacobi integral into radial and angular kinetic energy, potential and tension work.

    Integrates one deployment (:func:`tetherlib.trajectory`, Cartesian form) and
    evaluates, at every accepted step, ½|v|² = radial + angular,
    potential = −(3/2)x² + ½z² and tension work T̃₀|r|; their sum J stays
    constant to the integration error.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ (> 0) and T̃₀ (≥ 0).
    pitch_deg, roll_deg : float
        The IP, degrees.
    rtol, atol, initial_length
        As for :func:`tetherlib.trajectory`.
    max_step : float
        Largest step in t̃ (for smooth curves).

    Returns
    -------
    EnergyBudget
    """
    run = trajectory(lp0, tension, pitch_deg, roll_deg, rtol, atol, initial_length=initial_length,
                     max_step=max_step, formulation="cartesian")
    x, y, z, vx, vy, vz = run.state.T
    length = np.sqrt(x * x + y * y + z * z)
    radial_rate = (x * vx + y * vy + z * vz) / length
    kinetic = 0.5 * (vx * vx + vy * vy + vz * vz)
    radial = 0.5 * radial_rate**2
    potential = -1.5 * x * x + 0.5 * z * z
    tension_work = tension * length
    jacobi = np.array([jacobi_integral_cartesian(tuple(row), tension) for row in run.state])
    return EnergyBudget(time=run.time, length=length, radial=radial, angular=kinetic - radial,
                        potential=potential, tension_work=tension_work, jacobi=jacobi,
                        final_length=run.final_length, outcome=run.outcome)


def snap_percentages(grid, tolerance=1e-9):
    """A copy of a :class:`tetherlib.Sweep` with AD and PFD within ``tolerance`` of 0 or 100 % set to exactly that.

    :func:`tetherlib.sweep` forms AD and PFD as weighted sums over the distinct
    trajectories, so a pair where every IP deploys fully can come out as
    100 − 1e-14 %; the paper-style shading (white = exactly 100 %) and tests of
    ``== 100`` need the exact value.
    """
    import dataclasses

    tolerance = check_number("tolerance", tolerance, 0.0, 1.0)

    def snap(values):
        values = np.array(values, dtype=float)
        values[np.abs(values - 100.0) <= tolerance] = 100.0
        values[np.abs(values) <= tolerance] = 0.0
        return values

    return dataclasses.replace(grid, average_deployment=snap(grid.average_deployment),
                               full_deployment=snap(grid.full_deployment))


def polar_final_length(lp0, tension, initial_length):
    """Closed-form final length for φ₀ = ±90° (tether along the orbit normal), constant tension.

    With φ ≡ ±π/2 and φ′ ≡ 0, Eq. (4) reduces to L″ = −L − T̃₀, so
    L(t) = −T̃₀ + (L₀ + T̃₀) cos t + L̃′₀ sin t and L′ first vanishes where
    L = −T̃₀ + √((L₀ + T̃₀)² + L̃′₀²).  The deployment is full if that reaches 1.
    """
    lp0, tension = check_pair(lp0, tension)
    initial_length = _initial_length(initial_length)
    peak = -tension + math.hypot(initial_length + tension, lp0)
    return min(peak, 1.0)
