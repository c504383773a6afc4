"""How the L′ = 0 stop is found, and what a step-end detector misses (chapter 07).

The library searches every step on which L′ turns from falling to rising; a detector that
compares the sign of L′ only at step ends (``ode45``'s) steps over *grazing stops*, where L′
dips below zero inside one step.  :func:`sampled_stop_map` and friends emulate such detectors
on the library's own steps (``event_checks`` of :func:`tetherlib.core.stepper.deploy`);
:func:`stop_window` and :func:`closest_approach` measure how close a trajectory comes to a stop.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from tetherlib import cache as disk_cache
from tetherlib._validation import check_array, check_attitude, check_number, check_positive, check_tolerances, check_whole
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.equations import cartesian_from_spherical, rhs_cartesian
from tetherlib.core.stepper import FULL
from tetherlib._validation import check_pair
from tetherlib.integration import integrate_reduced
from tetherlib.maps import DeploymentMap, attitude_grid, deployment_map
from tetherlib.options import DEFAULT_ATOL, DEFAULT_RTOL, Options
from tetherlib.trajectory import trajectory
from .settings import TIGHTEST_ATOL, TIGHTEST_RTOL, check_configurations


def check_samples(samples):
    """The number of samples per step of the sampled stop detector: a whole number in [1, 10000]."""
    return check_whole("samples", samples, 1, 10_000)


def _sampled_maps(lp0, tension, options, samples):
    """Final length, outcome and steps of the sampled detector over the IP grid for each (lp0, tension)."""
    angles = attitude_grid(options.step_deg)
    reduced = options.reduced_grid()
    final, outcome, steps = integrate_reduced(lp0, tension, reduced, options, samples)[:3]
    return angles, final[:, reduced.source], outcome[:, reduced.source], steps[:, reduced.source]


def sampled_stop_map(lp0, tension, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, samples=1,
                     formulation="cartesian", initial_length=INITIAL_LENGTH):
    """A deployment map (Figs. 3–11) whose L′ = 0 stop is detected only by sign changes at sampled points.

    The library's stepper (same steps as :func:`tetherlib.deployment_map`) with
    the detector it had before version 0.2: the sign of L̃′ is looked at in
    ``samples`` equally spaced points of each accepted step (``samples = 1``:
    the two step ends, as MATLAB's ``ode45``), and a stop is located only
    between two points of opposite sign.  A *grazing stop* — L̃′ dips below 0
    and recovers between two such points — is stepped over and the deployment
    goes on.  The library itself also searches every step on which L̃′ turns
    from falling to rising, and finds those stops.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ > 0, T̃₀ ≥ 0 (Eq. 7).
    step_deg : float
        IP grid step (paper: 5°).
    rtol, atol : float
        Integrator tolerances.
    samples : int
        Points per step at which the sign of L̃′ is checked, ≥ 1.
    formulation : {"cartesian", "spherical"}
    initial_length : float
        L̃(0).

    Returns
    -------
    DeploymentMap
    """
    lp0, tension = check_pair(lp0, tension)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, formulation=formulation, step_deg=step_deg)
    samples = check_samples(samples)
    angles, final, outcome, steps = _sampled_maps(np.array([lp0]), np.array([tension]), options, samples)
    return DeploymentMap(lp0=lp0, tension=tension, drag=0.0, pitch_deg=angles, roll_deg=angles,
                         final_length=final[0], outcome=outcome[0], steps=steps[0], rtol=options.rtol,
                         atol=options.atol, initial_length=options.initial_length)


def sampled_stop_trajectory(lp0, tension, pitch_deg, roll_deg, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, samples=1,
                            formulation="cartesian", initial_length=INITIAL_LENGTH):
    """One run with the sampled stop detector of :func:`sampled_stop_map`: its accepted steps, as a Trajectory.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀, T̃₀ (Eq. 7).
    pitch_deg, roll_deg : float
        The IP θ₀, φ₀, degrees.
    rtol, atol, samples, formulation, initial_length
        As for :func:`sampled_stop_map`.

    Returns
    -------
    tetherlib.Trajectory
    """
    return trajectory(lp0, tension, pitch_deg, roll_deg, rtol, atol, initial_length=initial_length,
                      formulation=formulation, event_checks=check_samples(samples))


@dataclass(frozen=True)
class SampledStopStudy:
    """The sampled stop detector against the library on several configurations (:func:`sampled_stop_study`).

    Arrays indexed ``[configuration, detector]``; detector ``k`` samples
    ``samples[k]`` points per step, and "library" is
    :func:`tetherlib.deployment_map` at the same tolerances and form.

    Attributes
    ----------
    lp0, tension : ndarray, shape (n_config,)
    samples : ndarray of int, shape (n_detector,)
    rtol, atol : float
    formulation : str
    step_deg : float
    count : int
        IPs per map.
    average_deployment, full_count : ndarray
        Of the sampled detector's maps (AD %, IPs).
    library_average_deployment, library_full_count : ndarray, shape (n_config,)
        Of the library's maps at the same tolerances.
    changed : ndarray of int
        IPs whose final length differs from the library's at the same tolerances by more than 1e-6.
    reference_average_deployment, reference_full_count : ndarray, shape (n_config,)
        Of the library's maps at the reference tolerances.
    changed_outcomes : ndarray of int
        IPs whose outcome (full or not) differs from the reference map's.
    """

    lp0: np.ndarray
    tension: np.ndarray
    samples: np.ndarray
    rtol: float
    atol: float
    formulation: str
    step_deg: float
    count: int
    average_deployment: np.ndarray
    full_count: np.ndarray
    library_average_deployment: np.ndarray
    library_full_count: np.ndarray
    changed: np.ndarray
    reference_average_deployment: np.ndarray
    reference_full_count: np.ndarray
    changed_outcomes: np.ndarray

    @property
    def full_deployment(self):
        """PFD of the sampled detector's maps, %."""
        return 100.0 * self.full_count / self.count

    @property
    def library_full_deployment(self):
        """PFD of the library's maps, %."""
        return 100.0 * self.library_full_count / self.count

    @property
    def ad_change(self):
        """AD(sampled) − AD(library), percentage points (signed)."""
        return self.average_deployment - self.library_average_deployment[:, None]

    @property
    def count_change(self):
        """full count(sampled) − full count(library), IPs (signed)."""
        return self.full_count - self.library_full_count[:, None]


def sampled_stop_study(lp0, tension, rtol, atol, samples=(1, 4), step_deg=5.0, formulation="cartesian",
                       reference_rtol=TIGHTEST_RTOL, reference_atol=TIGHTEST_ATOL):
    """How much a step-end (or few-point) sign check of L′ changes the maps at given tolerances.

    Parameters
    ----------
    lp0, tension : array_like, shape (n_config,)
        Configurations (L̃′₀, T̃₀), Eq. (7).
    rtol, atol : float
        Integrator tolerances (e.g. ``ode45``'s defaults, 1e-3 and 1e-6).
    samples : sequence of int
        Detectors to run: points per step where the sign of L̃′ is checked
        (1: step ends, as ``ode45``; 4: also at ``ode45``'s default Refine output points).
    step_deg : float
        IP grid step.
    formulation : {"cartesian", "spherical"}
    reference_rtol, reference_atol : float
        Tolerances of the library's reference maps.

    Returns
    -------
    SampledStopStudy
    """
    lp0, tension = check_configurations(lp0, tension)
    options = Options(rtol=rtol, atol=atol, formulation=formulation, step_deg=step_deg)
    rtol, atol, step_deg = options.rtol, options.atol, options.step_deg
    samples = np.array([check_samples(s) for s in np.atleast_1d(np.asarray(samples, dtype=object)).tolist()],
                       dtype=np.int64)
    reference_rtol, reference_atol = check_tolerances(reference_rtol, reference_atol)
    library = [deployment_map(a, b, step_deg, rtol, atol, formulation=formulation) for a, b in zip(lp0, tension)]
    tight = [deployment_map(a, b, step_deg, reference_rtol, reference_atol, formulation=formulation)
             for a, b in zip(lp0, tension)]
    same = np.array([m.final_length for m in library])
    reference_full = np.array([m.outcome == FULL for m in tight])
    ad = np.empty((lp0.size, samples.size))
    full = np.empty((lp0.size, samples.size), dtype=np.int64)
    changed = np.empty((lp0.size, samples.size), dtype=np.int64)
    flipped = np.empty((lp0.size, samples.size), dtype=np.int64)
    for k, n in enumerate(samples):
        _, final, outcome, _ = _sampled_maps(lp0, tension, options, int(n))
        ad[:, k] = 100.0 * final.mean(axis=(1, 2))
        full[:, k] = np.count_nonzero(outcome == FULL, axis=(1, 2))
        changed[:, k] = np.count_nonzero(np.abs(final - same) > 1e-6, axis=(1, 2))
        flipped[:, k] = np.count_nonzero((outcome == FULL) != reference_full, axis=(1, 2))
    return SampledStopStudy(lp0=lp0, tension=tension, samples=samples, rtol=rtol, atol=atol,
                            formulation=formulation, step_deg=step_deg, count=library[0].count,
                            average_deployment=ad, full_count=full,
                            library_average_deployment=np.array([m.average_deployment for m in library]),
                            library_full_count=np.array([m.full_count for m in library]), changed=changed,
                            reference_average_deployment=np.array([m.average_deployment for m in tight]),
                            reference_full_count=np.array([m.full_count for m in tight]),
                            changed_outcomes=flipped)


@dataclass(frozen=True)
class MissedStops:
    """IPs where the sampled stop detector's map differs from the tight reference (:func:`missed_stops`).

    Attributes
    ----------
    pitch_deg, roll_deg : ndarray
        θ₀, φ₀ of each such IP, degrees.
    final_length : ndarray
        L̃_final with the sampled detector at the loose tolerance.
    library_length : ndarray
        L̃_final of :func:`tetherlib.deployment_map` at the same loose tolerance.
    reference_length : ndarray
        L̃_final at the reference tolerance.
    """

    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    final_length: np.ndarray
    library_length: np.ndarray
    reference_length: np.ndarray


def missed_stops(lp0, tension, rtol, atol, step_deg=5.0, formulation="cartesian", threshold=1e-3, samples=1,
                 reference_rtol=TIGHTEST_RTOL, reference_atol=TIGHTEST_ATOL):
    """The IPs whose final length, with the sampled stop detector at a loose tolerance, is off by > ``threshold``.

    At loose tolerances these are, in every case examined, *grazing stops*: L̃′
    dips below zero for a short while and comes back, and a long step jumps
    over the whole dip, so the sign check at the sampled points never sees the
    stop (see :func:`stop_window`).  ``library_length`` shows what the library,
    which searches such steps, gives at the same loose tolerance.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀, T̃₀ (Eq. 7).
    rtol, atol : float
        The loose tolerances.
    step_deg : float
        IP grid step.
    formulation : {"cartesian", "spherical"}
        Form of the model integrated (all runs).
    threshold : float
        Smallest |ΔL̃_final| reported, > 0.
    samples : int
        Points per step of the sampled detector (1: step ends only).
    reference_rtol, reference_atol : float
        The reference tolerances (the library's detector).

    Returns
    -------
    MissedStops
        Sorted by decreasing |ΔL̃_final|.
    """
    lp0, tension = check_pair(lp0, tension)
    threshold = check_number("threshold", threshold, 0.0, 1.0, low_open=True)
    loose = sampled_stop_map(lp0, tension, step_deg, rtol, atol, samples, formulation)
    library = deployment_map(lp0, tension, step_deg, rtol, atol, formulation=formulation)
    tight = deployment_map(lp0, tension, step_deg, reference_rtol, reference_atol, formulation=formulation)
    change = np.abs(loose.final_length - tight.final_length)
    rows, columns = np.nonzero(change > threshold)
    order = np.argsort(-change[rows, columns], kind="stable")
    rows, columns = rows[order], columns[order]
    return MissedStops(pitch_deg=loose.pitch_deg[rows], roll_deg=loose.roll_deg[columns],
                       final_length=loose.final_length[rows, columns],
                       library_length=library.final_length[rows, columns],
                       reference_length=tight.final_length[rows, columns])


@dataclass(frozen=True)
class StopWindow:
    """The first interval where L̃′ < 0 on a trajectory integrated *without* the stop (:func:`stop_window`).

    Attributes
    ----------
    time, length, length_rate : ndarray
        Dense samples of t̃, L̃ and L̃′ on [0, end_time].
    start, end : float
        t̃ where L̃′ first crosses zero downwards (the deployer stops there) and
        where it would turn positive again (NaN if it does not before end_time).
    depth : float
        Most negative L̃′ inside [start, end].
    stop_length : float
        L̃ at ``start`` (the final length of the run).
    """

    time: np.ndarray
    length: np.ndarray
    length_rate: np.ndarray
    start: float
    end: float
    depth: float
    stop_length: float


def stop_window(lp0, tension, pitch_deg, roll_deg, end_time=6.0, samples=4001, max_step=0.002,
                initial_length=INITIAL_LENGTH):
    """Integrate past the stop with SciPy (DOP853, tight tolerances) and find the first window where L̃′ < 0.

    An independent check on :mod:`tetherlib.core.stepper`: the rotating-frame
    Cartesian equations (:func:`~tetherlib.core.equations.rhs_cartesian`) with no
    terminal event, so the run continues through L̃′ = 0 and shows whether the
    dip below zero is deep and long (a robust stop) or shallow and short (a
    grazing stop that a long step can jump over).

    Parameters
    ----------
    lp0, tension : float
        L̃′₀, T̃₀ (Eq. 7).
    pitch_deg, roll_deg : float
        The IP θ₀, φ₀, degrees.
    end_time : float
        t̃ to integrate to, > 0.
    samples : int
        Number of dense samples returned.
    max_step : float
        Largest step of the SciPy run, > 0.  SciPy, too, looks for sign changes
        only at step ends, so a window shorter than ``max_step`` can be missed.
    initial_length : float
        L̃(0).

    Returns
    -------
    StopWindow
        With ``start`` = NaN if L̃′ stays positive until ``end_time``.
    """
    lp0, tension = check_pair(lp0, tension)
    pitch_deg, roll_deg = check_attitude(pitch_deg, roll_deg)
    end_time = check_positive("end_time", end_time)
    samples = check_whole("samples", samples, 10, 10**7)
    max_step = check_positive("max_step", max_step)
    initial_length = check_number("initial_length", initial_length, 0.0, 1.0, low_open=True, high_open=True)
    state = cartesian_from_spherical((initial_length, lp0, math.radians(pitch_deg), 0.0,
                                      math.radians(roll_deg), 0.0))

    def rate(t, y):
        return (y[0] * y[3] + y[1] * y[4] + y[2] * y[5]) / math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)

    def falls(t, y):
        return rate(t, y)

    def rises(t, y):
        return rate(t, y)

    falls.direction = -1.0
    rises.direction = 1.0
    run = solve_ivp(lambda t, y: rhs_cartesian(tuple(y), tension, 0.0), (0.0, end_time), np.array(state),
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True, events=(falls, rises),
                    max_step=max_step)
    time = np.linspace(0.0, end_time, samples)
    dense = run.sol(time)
    length = np.sqrt(np.sum(dense[:3] ** 2, axis=0))
    length_rate = np.sum(dense[:3] * dense[3:], axis=0) / length
    if run.t_events[0].size == 0:
        return StopWindow(time, length, length_rate, math.nan, math.nan, math.nan, math.nan)
    start = float(run.t_events[0][0])
    later = run.t_events[1][run.t_events[1] > start]
    end = float(later[0]) if later.size else math.nan
    window = np.linspace(start, end if later.size else end_time, 2001)
    window_state = run.sol(window)
    window_rate = (np.sum(window_state[:3] * window_state[3:], axis=0)
                   / np.sqrt(np.sum(window_state[:3] ** 2, axis=0)))
    depth = float(min(np.min(window_rate), 0.0))
    stop_length = float(np.sqrt(np.sum(run.sol(start)[:3] ** 2)))
    return StopWindow(time, length, length_rate, start, end, depth, stop_length)


@dataclass(frozen=True)
class SampledStopGrid:
    """AD and PFD over an (L̃′₀, T̃₀) grid (Figs. 12–13), sampled stop detector (:func:`sampled_stop_grid`).

    Attributes
    ----------
    lp0, tension : ndarray
        Grid axes (columns, rows), as :class:`~tetherlib.Sweep`.
    samples : int
        Points per step of the detector.
    rtol, atol : float
    formulation : str
    average_deployment, full_deployment : ndarray, shape (n_tension, n_lp0)
        AD and PFD, %.
    count : int
        IPs per map.
    """

    lp0: np.ndarray
    tension: np.ndarray
    samples: int
    rtol: float
    atol: float
    formulation: str
    average_deployment: np.ndarray
    full_deployment: np.ndarray
    count: int


def sampled_stop_grid(lp0_values, tension_values, rtol, atol, samples=1, step_deg=5.0, formulation="cartesian",
                      cache=True):
    """:func:`sampled_stop_map` at every point of an (L̃′₀, T̃₀) grid (all maps in one parallel run, cached).

    Parameters
    ----------
    lp0_values, tension_values : array_like
        Grid axes (e.g. :data:`studies.paper.GRID_LP0`, :data:`~studies.paper.GRID_TENSION`).
    rtol, atol : float
        Integrator tolerances.
    samples : int
        Points per step at which the sign of L̃′ is checked (1: step ends).
    step_deg : float
        IP grid step.
    formulation : {"cartesian", "spherical"}
    cache : bool
        Read/write the on-disk cache (:mod:`tetherlib.cache`, keyed by every input and the library version).

    Returns
    -------
    SampledStopGrid
    """
    lp0_values = check_array("lp0_values", lp0_values, 0.0, math.inf, low_open=True, high_open=True)
    tension_values = check_array("tension_values", tension_values, 0.0, math.inf, high_open=True)
    options = Options(rtol=rtol, atol=atol, formulation=formulation, step_deg=step_deg)
    rtol, atol, step_deg = options.rtol, options.atol, options.step_deg
    samples = check_samples(samples)
    count = attitude_grid(step_deg).size ** 2
    key = disk_cache.cache_key("sampled_stop_grid", lp0=lp0_values, tension=tension_values, rtol=rtol, atol=atol,
                               samples=samples, step_deg=step_deg, formulation=formulation)
    stored = disk_cache.load(key) if cache else None
    if stored is None:
        tension_grid, lp0_grid = np.meshgrid(tension_values, lp0_values, indexing="ij")
        _, final, outcome, _ = _sampled_maps(lp0_grid.ravel(), tension_grid.ravel(), options, samples)
        stored = {"average_deployment": (100.0 * final.mean(axis=(1, 2))).reshape(tension_grid.shape),
                  "full_count": np.count_nonzero(outcome == FULL, axis=(1, 2)).reshape(tension_grid.shape)}
        if cache:
            disk_cache.store(key, **stored)
    return SampledStopGrid(lp0=lp0_values, tension=tension_values, samples=samples, rtol=rtol, atol=atol,
                           formulation=formulation, average_deployment=stored["average_deployment"],
                           full_deployment=100.0 * stored["full_count"] / count, count=count)


@dataclass(frozen=True)
class ClosestApproach:
    """How near one deployment comes to the other outcome (:func:`closest_approach`).

    Attributes
    ----------
    min_rate : float
        The smallest L̃′ of the run up to its end (L̃ = 1 or the first L̃′ = 0):
        ≤ 0 for a stop, and for a full deployment how near to a stop it came.
    depth : float
        The most negative L̃′ of the first dip below zero (NaN if L̃′ stays
        positive until ``end_time``); a grazing stop has a small depth.
    stop_length : float
        L̃ at the first L̃′ = 0 with the length limit ignored (> 1 for a full
        deployment: how far past L_f it would have run; NaN if no stop by ``end_time``).
    full : bool
        Whether L̃ reaches 1 before the first L̃′ = 0.
    final_length : float
        min(1, stop_length), the run's final length.
    """

    min_rate: float
    depth: float
    stop_length: float
    full: bool
    final_length: float


def closest_approach(lp0, tension, pitch_deg, roll_deg, end_time=100.0, max_step=0.005,
                     initial_length=INITIAL_LENGTH):
    """SciPy (DOP853, rtol 1e-12) run from an IP through its first L̃′ < 0 dip, ignoring the length limit.

    An independent measure of how *grazing* an IP is: one whose dip below
    L̃′ = 0 is shallow, or whose stop length is just above 1, lies near the
    boundary between the outcomes and can change its outcome (full ↔ stopped)
    when the tolerance changes, with any stop detector.  The run ends at the
    end of the first dip, at L̃ = 1.5 or at ``end_time``.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀, T̃₀ (Eq. 7).
    pitch_deg, roll_deg : float
        The IP θ₀, φ₀, degrees.
    end_time : float
        Longest t̃ integrated, > 0.
    max_step : float
        Largest SciPy step, > 0.  SciPy, too, looks for sign changes only at
        step ends, so a dip shorter than ``max_step`` can be missed (the
        default resolves dips deeper than about 1e-6).
    initial_length : float
        L̃(0).

    Returns
    -------
    ClosestApproach
    """
    lp0, tension = check_pair(lp0, tension)
    pitch_deg, roll_deg = check_attitude(pitch_deg, roll_deg)
    end_time = check_positive("end_time", end_time)
    max_step = check_positive("max_step", max_step)
    initial_length = check_number("initial_length", initial_length, 0.0, 1.0, low_open=True, high_open=True)
    state = cartesian_from_spherical((initial_length, lp0, math.radians(pitch_deg), 0.0,
                                      math.radians(roll_deg), 0.0))

    def length(y):
        return math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)

    def rate(t, y):
        return (y[0] * y[3] + y[1] * y[4] + y[2] * y[5]) / length(y)

    def far(t, y):
        return length(y) - 1.5

    def falls(t, y):
        return rate(t, y)

    def rises(t, y):
        return rate(t, y)

    far.terminal, far.direction = True, 1.0
    falls.direction = -1.0
    rises.terminal, rises.direction = True, 1.0
    run = solve_ivp(lambda t, y: rhs_cartesian(tuple(y), tension, 0.0), (0.0, end_time), np.array(state),
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True, events=(far, falls, rises),
                    max_step=max_step)
    t_stop = float(run.t_events[1][0]) if run.t_events[1].size else math.inf
    end = float(run.t[-1])

    def lowest(start, stop):
        """The smallest L̃′ on [start, stop]: dense samples, then a bounded refinement."""
        time = np.linspace(start, stop, 20001)
        dense = run.sol(time)
        rates = np.sum(dense[:3] * dense[3:], axis=0) / np.sqrt(np.sum(dense[:3] ** 2, axis=0))
        k = int(np.argmin(rates))
        best = float(rates[k])
        low, high = time[max(k - 1, 0)], time[min(k + 1, time.size - 1)]
        if high > low:
            refined = minimize_scalar(lambda t: rate(t, run.sol(t)), bounds=(low, high), method="bounded",
                                      options={"xatol": 1e-13})
            best = min(best, float(refined.fun))
        return best

    if math.isfinite(t_stop):
        stop_length = length(run.sol(t_stop))
        depth = lowest(t_stop, end)
        full = stop_length >= 1.0
    else:
        stop_length, depth = math.nan, math.nan
        full = length(run.y[:, -1]) >= 1.0
    if full:
        # the smallest L̃′ before L̃ = 1: L̃ grows monotonically until the first stop
        dense_time = np.linspace(0.0, min(t_stop, end), 20001)
        lengths = np.sqrt(np.sum(run.sol(dense_time)[:3] ** 2, axis=0))
        t_full = float(dense_time[int(np.argmax(lengths >= 1.0))])
        min_rate = lowest(0.0, t_full)
    else:
        min_rate = 0.0
    return ClosestApproach(min_rate=min_rate, depth=depth, stop_length=stop_length, full=bool(full),
                           final_length=1.0 if full else stop_length)
