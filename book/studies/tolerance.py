"""How AD and PFD depend on the integrator's error tolerances (chapter 07).

The paper states no tolerances (MATLAB ``ode45``'s defaults are RelTol 1e-3, AbsTol 1e-6).
:func:`tolerance_study` runs Table 1's configurations down a ladder of tolerances, from ``ode45``'s
defaults to 1e-11, with the library's event search and with a step-end detector;
:func:`grid_tolerance_study` does the same for a whole (L̃′₀, T̃₀) grid.
"""

import math
from dataclasses import dataclass

import numpy as np

from tetherlib._validation import check_array, check_number, check_step_deg, check_tolerances, check_whole
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import FULL
from tetherlib.maps import deployment_map
from tetherlib.options import FORMULATIONS
from .settings import ODE45_RTOL, TIGHTEST_ATOL, TIGHTEST_RTOL, check_configurations, check_formulations
from .stop_detection import check_samples, sampled_stop_map
from .stored import cached_study


def tolerance_ladder(points=17, loosest=ODE45_RTOL, tightest=TIGHTEST_RTOL, atol_ratio=1e-3,
                     atol_floor=TIGHTEST_ATOL):
    """Pairs (rtol, atol) from ``ode45``'s defaults down to (1e-11, 1e-13).

    Parameters
    ----------
    points : int
        Number of tolerance pairs (≥ 2); rtol is log-spaced from ``loosest`` to
        ``tightest`` (17 gives half-decade steps from 1e-3 to 1e-11).
    loosest, tightest : float
        End values of rtol, ``loosest > tightest`` (defaults: ode45's RelTol and 1e-11).
    atol_ratio, atol_floor : float
        atol = max(atol_ratio · rtol, atol_floor): with the defaults the loosest
        pair is ode45's (1e-3, 1e-6) and the tightest (1e-11, 1e-13).

    Returns
    -------
    rtol, atol : ndarray, shape (points,)
        Loosest first.
    """
    points = check_whole("points", points, 2, 200)
    loosest, _ = check_tolerances(loosest, 1e-10)
    tightest, _ = check_tolerances(tightest, 1e-10)
    if not tightest < loosest:
        raise ValueError(f"tightest must be smaller than loosest, got {tightest!r} and {loosest!r}")
    atol_ratio = check_number("atol_ratio", atol_ratio, 0.0, 1.0, low_open=True)
    atol_floor = check_number("atol_floor", atol_floor, 0.0, 0.1, low_open=True, high_open=True)
    rtol = np.logspace(math.log10(loosest), math.log10(tightest), points)
    rtol[0], rtol[-1] = loosest, tightest
    atol = np.maximum(atol_ratio * rtol, atol_floor)
    return rtol, atol


@dataclass(frozen=True)
class ToleranceStudy:
    """AD, PFD and the final-length maps' change along a tolerance ladder (see :func:`tolerance_study`).

    Arrays indexed ``[formulation, configuration, tolerance]``; the reference of
    every change is the same formulation's tightest (last) tolerance.

    Attributes
    ----------
    lp0, tension : ndarray, shape (n_config,)
        The configurations (L̃′₀, T̃₀), Eq. (7).
    formulations : tuple of str
        ``"cartesian"`` and/or ``"spherical"`` (the paper's Eqs. 4–6).
    rtol, atol : ndarray, shape (n_tol,)
        The ladder, loosest first.
    step_deg : float
        IP grid step.
    count : int
        IPs per map.
    average_deployment : ndarray
        AD, %.
    full_count : ndarray of int
        IPs reaching full deployment (PFD = 100 · full_count / count).
    max_length_change, median_length_change : ndarray
        max and median over the map of |L̃_final − L̃_final(reference)|.
    changed_outcomes : ndarray of int
        IPs whose outcome (full or stopped) differs from the reference.
    mean_steps : ndarray
        Accepted steps per trajectory, averaged over the map (cost).
    formulation_difference : ndarray, shape (n_config,)
        max |L̃_final(cartesian) − L̃_final(spherical)| at the tightest tolerance
        (NaN unless both formulations were run).
    """

    lp0: np.ndarray
    tension: np.ndarray
    formulations: tuple
    rtol: np.ndarray
    atol: np.ndarray
    step_deg: float
    count: int
    average_deployment: np.ndarray
    full_count: np.ndarray
    max_length_change: np.ndarray
    median_length_change: np.ndarray
    changed_outcomes: np.ndarray
    mean_steps: np.ndarray
    formulation_difference: np.ndarray

    @property
    def full_deployment(self):
        """PFD, %."""
        return 100.0 * self.full_count / self.count

    @property
    def ad_change(self):
        """|AD − AD(reference)|, percentage points."""
        return np.abs(self.average_deployment - self.average_deployment[..., -1:])

    @property
    def count_change(self):
        """|full_count − full_count(reference)|, IPs."""
        return np.abs(self.full_count - self.full_count[..., -1:])

    def converged_index(self, ad_pp=0.01, count=0):
        """Index of the loosest tolerance from which on the map has stopped changing.

        "Stopped changing" at index i: at i and every tighter tolerance, AD is
        within ``ad_pp`` percentage points (strictly less) of the reference's and
        the full count within ``count`` IPs of it.

        Returns
        -------
        ndarray of int, shape (n_formulations, n_config)
        """
        ad_pp = check_number("ad_pp", ad_pp, 0.0, math.inf, low_open=True, high_open=True)
        count = check_whole("count", count, 0, 10**9)
        good = (self.ad_change < ad_pp) & (self.count_change <= count)
        # good from i to the end  <=>  cumulative AND from the tight end
        tail = np.flip(np.logical_and.accumulate(np.flip(good, axis=-1), axis=-1), axis=-1)
        return np.argmax(tail, axis=-1)

    def converged_rtol(self, ad_pp=0.01, count=0):
        """rtol at :meth:`converged_index`, shape (n_formulations, n_config)."""
        return self.rtol[self.converged_index(ad_pp, count)]

    def overall_converged_rtol(self, ad_pp=0.01, count=0):
        """The loosest rtol at which every configuration and formulation has stopped changing."""
        return float(self.rtol[int(np.max(self.converged_index(ad_pp, count)))])


def tolerance_study(lp0, tension, rtol=None, atol=None, step_deg=5.0, formulations=FORMULATIONS,
                    initial_length=INITIAL_LENGTH, samples=None, cache=True):
    """Deployment maps of several configurations along a ladder of tolerances (Table 1 vs ``ode45``).

    Parameters
    ----------
    lp0, tension : array_like, shape (n_config,)
        Configurations (L̃′₀ > 0, T̃₀ ≥ 0), Eq. (7).
    rtol, atol : array_like, optional
        The ladder, loosest first, tightest last (the reference); default
        :func:`tolerance_ladder` ``()``.
    step_deg : float
        IP grid step (paper: 5°).
    formulations : sequence of str
        Which forms of the model to integrate: ``"cartesian"`` (the library's
        default) and/or ``"spherical"`` (Eqs. 4–6 verbatim, what ``ode45``
        integrated in the paper).
    initial_length : float
        L̃(0).
    samples : int, optional
        ``None`` (default): the library's maps (:func:`tetherlib.deployment_map`).
        A whole number ≥ 1: the maps of :func:`sampled_stop_map` with that many
        sign checks of L̃′ per step (1: step ends only, the library before
        version 0.2 and ``ode45``), reference included.
    cache : bool
        Keep the result in the on-disk cache (:mod:`tetherlib.cache`; chapter 07 and its appendix
        share it).

    Returns
    -------
    ToleranceStudy
    """
    lp0, tension = check_configurations(lp0, tension)
    if rtol is None and atol is None:
        rtol, atol = tolerance_ladder()
    elif rtol is None or atol is None:
        raise ValueError("rtol and atol must be given together")
    rtol = check_array("rtol", rtol, 1e-13, 0.1, high_open=True)
    atol = check_array("atol", atol, 0.0, 0.1, low_open=True, high_open=True)
    if rtol.size != atol.size or rtol.size < 2:
        raise ValueError(f"rtol and atol must have the same length >= 2, got {rtol.size} and {atol.size}")
    step_deg = check_step_deg(step_deg)
    formulations = check_formulations(formulations)
    if samples is None:
        def one_map(a, b, r, t, formulation):
            return deployment_map(a, b, step_deg, r, t, initial_length=initial_length, formulation=formulation)
    else:
        samples = check_samples(samples)

        def one_map(a, b, r, t, formulation):
            return sampled_stop_map(a, b, step_deg, r, t, samples, formulation, initial_length)

    def compute():
        shape = (len(formulations), lp0.size, rtol.size)
        ad = np.empty(shape)
        full = np.empty(shape, dtype=np.int64)
        max_change = np.empty(shape)
        median_change = np.empty(shape)
        changed = np.empty(shape, dtype=np.int64)
        steps = np.empty(shape)
        tightest = {}
        count = 0
        for f, formulation in enumerate(formulations):
            for c in range(lp0.size):
                maps = [one_map(lp0[c], tension[c], r, a, formulation) for r, a in zip(rtol, atol)]
                reference = maps[-1]
                tightest[formulation, c] = reference.final_length
                count = reference.count
                for k, result in enumerate(maps):
                    change = np.abs(result.final_length - reference.final_length)
                    ad[f, c, k] = result.average_deployment
                    full[f, c, k] = result.full_count
                    max_change[f, c, k] = np.max(change)
                    median_change[f, c, k] = np.median(change)
                    changed[f, c, k] = np.count_nonzero((result.outcome == FULL) != (reference.outcome == FULL))
                    steps[f, c, k] = np.mean(result.steps)
        difference = np.full(lp0.size, np.nan)
        if set(FORMULATIONS) <= set(formulations):
            difference = np.array([np.max(np.abs(tightest["cartesian", c] - tightest["spherical", c]))
                                   for c in range(lp0.size)])
        return ToleranceStudy(lp0=lp0, tension=tension, formulations=formulations, rtol=rtol, atol=atol,
                              step_deg=step_deg, count=count, average_deployment=ad, full_count=full,
                              max_length_change=max_change, median_length_change=median_change,
                              changed_outcomes=changed, mean_steps=steps, formulation_difference=difference)

    return cached_study("tolerance_study", ToleranceStudy, compute, cache, lp0=lp0, tension=tension, rtol=rtol,
                        atol=atol, step_deg=step_deg, formulations=list(formulations),
                        initial_length=float(initial_length), samples=samples)


@dataclass(frozen=True)
class GridToleranceStudy:
    """AD and PFD over a grid of (L̃′₀, T̃₀) (Figs. 12–13) at several integrator settings.

    Arrays indexed ``[setting, tension row, lp0 column]``; the last setting is the reference.

    Attributes
    ----------
    lp0, tension : ndarray
        Grid axes (columns, rows), as :class:`~tetherlib.Sweep`.
    rtol, atol : ndarray, shape (n_setting,)
    formulations : tuple of str
    average_deployment, full_deployment : ndarray
        AD and PFD, %.
    count : int
        IPs per map.
    """

    lp0: np.ndarray
    tension: np.ndarray
    rtol: np.ndarray
    atol: np.ndarray
    formulations: tuple
    average_deployment: np.ndarray
    full_deployment: np.ndarray
    count: int

    @property
    def ad_change(self):
        """|AD − AD(reference)|, percentage points."""
        return np.abs(self.average_deployment - self.average_deployment[-1:])

    @property
    def count_change(self):
        """|full count − full count(reference)|, IPs."""
        counts = np.rint(self.full_deployment * self.count / 100.0)
        return np.abs(counts - counts[-1:]).astype(np.int64)

    def shade_changes(self):
        """Cells whose shade in the paper-style AD grid (Fig. 12) or PFD grid (Fig. 13) differs from the reference.

        Uses the book's shade bins (:mod:`tetherlib.plotting`).

        Returns
        -------
        ad, pfd : ndarray of int, shape (n_setting,)
        """
        from tetherlib.plotting import deployment_shade, pfd_shade

        ad = deployment_shade(self.average_deployment, self.full_deployment >= 100.0)
        pfd = pfd_shade(self.full_deployment)
        return (np.sum(ad != ad[-1:], axis=(1, 2)), np.sum(pfd != pfd[-1:], axis=(1, 2)))


def grid_tolerance_study(lp0_values, tension_values, settings, step_deg=5.0, progress=False):
    """Sweeps of the (L̃′₀, T̃₀) grid at several integrator settings, last = reference (cached).

    Parameters
    ----------
    lp0_values, tension_values : array_like
        Grid axes (e.g. :data:`studies.paper.GRID_LP0`, :data:`~studies.paper.GRID_TENSION`).
    settings : sequence of (rtol, atol, formulation)
        At least two; the last is the reference.
    step_deg : float
        IP grid step.
    progress : bool
        Show tqdm progress bars.

    Returns
    -------
    GridToleranceStudy
    """
    from tetherlib.sweeps import sweep

    settings = list(settings)
    if len(settings) < 2:
        raise ValueError(f"settings must hold at least 2 (rtol, atol, formulation) triples, got {len(settings)}")
    checked = []
    for entry in settings:
        try:
            r, a, form = entry
        except (TypeError, ValueError):
            raise ValueError(f"each setting must be (rtol, atol, formulation), got {entry!r}") from None
        r, a = check_tolerances(r, a)
        checked.append((r, a, check_formulations(form)[0]))
    step_deg = check_step_deg(step_deg)
    sweeps = [sweep(lp0_values, tension_values, step_deg, r, a, formulation=form, progress=progress)
              for r, a, form in checked]
    count = round(90.0 / step_deg) * 2 + 1
    return GridToleranceStudy(lp0=sweeps[0].lp0, tension=sweeps[0].tension,
                              rtol=np.array([c[0] for c in checked]), atol=np.array([c[1] for c in checked]),
                              formulations=tuple(c[2] for c in checked),
                              average_deployment=np.array([s.average_deployment for s in sweeps]),
                              full_deployment=np.array([s.full_deployment for s in sweeps]),
                              count=count * count)
