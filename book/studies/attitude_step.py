"""The IP grid as a quadrature of the continuous attitude average (chapter 07).

The paper's AD is the plain mean over a 5° grid of θ₀, φ₀ ∈ [−90°, 90°]; its PFD the share of
fully deploying IPs.  The *continuous* answer is the mean over (θ₀, φ₀) uniform on the square:
:func:`grid_means` evaluates a sequence of grids, :func:`observed_order` and :func:`richardson`
extrapolate, and :func:`continuous_estimate` returns an estimate with an error bar.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherlib._validation import check_array, check_positive, check_step_deg, check_tolerances, check_whole
from tetherlib.core.stepper import FULL
from tetherlib.maps import (
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    deployment_map,
)
from .settings import check_configurations
from .stored import cached_study


def step_sequence(step_deg=5.0, fine_step_deg=1.0):
    """Three IP steps (coarse, middle, fine), each a divisor of 90°, for :func:`step_study`.

    The middle step is ``step_deg/2`` when that divides 90 and is larger than
    ``fine_step_deg`` (5° → 2.5°), otherwise the divisor of 90 strictly between the
    two that is nearest their geometric mean (30°, 15° → 22.5°).

    Parameters
    ----------
    step_deg : float
        The coarse step (paper: 5°).
    fine_step_deg : float
        The finest step, smaller than ``step_deg``.

    Returns
    -------
    tuple of float

    Raises
    ------
    ValueError
        If no divisor of 90 lies strictly between the two steps.
    """
    step_deg = check_step_deg(step_deg, "step_deg")
    fine_step_deg = check_step_deg(fine_step_deg, "fine_step_deg")
    if not fine_step_deg < step_deg:
        raise ValueError(f"fine_step_deg must be smaller than step_deg, got {fine_step_deg!r} and {step_deg!r}")
    n_coarse, n_fine = round(90.0 / step_deg), round(90.0 / fine_step_deg)
    if n_fine - n_coarse < 2:
        raise ValueError(f"no IP step (a divisor of 90) lies strictly between {step_deg!r} and {fine_step_deg!r}")
    if 2 * n_coarse < n_fine:
        middle = step_deg / 2.0
    else:
        target = math.sqrt(step_deg * fine_step_deg)
        middle = min((90.0 / n for n in range(n_coarse + 1, n_fine)), key=lambda s: abs(math.log(s / target)))
    return (step_deg, middle, fine_step_deg)


def trapezoid_weights(angles_deg):
    """Trapezoid-rule weights for equally spaced angles, normalised to sum 1 (half weight at both ends).

    Parameters
    ----------
    angles_deg : array_like
        Equally spaced grid angles, at least 2.

    Returns
    -------
    ndarray
    """
    angles = check_array("angles_deg", angles_deg)
    if angles.size < 2:
        raise ValueError(f"angles_deg must have at least 2 entries, got {angles.size}")
    spacing = np.diff(angles)
    if np.any(spacing <= 0) or np.ptp(spacing) > 1e-9 * abs(spacing[0]):
        raise ValueError("angles_deg must be equally spaced and increasing")
    weights = np.ones(angles.size)
    weights[0] = weights[-1] = 0.5
    return weights / weights.sum()


def grid_means(result):
    """AD and PFD of a map as a plain grid mean (the paper's) and as a trapezoid-rule quadrature.

    The continuous AD is the mean of the final length over the square
    [−90°, 90°]²; the paper's AD is the plain mean of the (2n + 1)² grid
    values, which gives the edge rows and columns (φ₀ = ±90°, and θ₀ = ±90°,
    which are the same attitude counted twice) full weight, an O(h) bias.  The
    trapezoid rule gives them half weight (a quarter at the corners).

    Parameters
    ----------
    result : DeploymentMap

    Returns
    -------
    ad_plain, ad_trapezoid, pfd_plain, pfd_trapezoid : float
        In %.
    """
    weights = np.outer(trapezoid_weights(result.pitch_deg), trapezoid_weights(result.roll_deg))
    full = (result.outcome == FULL).astype(float)
    return (100.0 * float(np.mean(result.final_length)), 100.0 * float(np.sum(weights * result.final_length)),
            100.0 * float(np.mean(full)), 100.0 * float(np.sum(weights * full)))


def observed_order(values, steps):
    """Observed convergence order p from three values at three steps, assuming v(h) = v₀ + C hᵖ.

    Solves (v₁ − v₂)/(v₂ − v₃) = (h₁ᵖ − h₂ᵖ)/(h₂ᵖ − h₃ᵖ) for p in [0.05, 8]
    (the steps need not have a constant ratio).

    Parameters
    ----------
    values : array_like, shape (3,)
        Values at the steps.
    steps : array_like, shape (3,)
        Strictly decreasing positive steps.

    Returns
    -------
    float
        p, or NaN when the two differences are zero or of opposite signs (no
        monotone power law fits) or p falls outside [0.05, 8].
    """
    values, steps = _three(values, steps)
    first, second = values[0] - values[1], values[1] - values[2]
    if first == 0.0 or second == 0.0 or (first > 0) != (second > 0):
        return math.nan
    ratio = first / second

    def mismatch(p):
        return (steps[0] ** p - steps[1] ** p) / (steps[1] ** p - steps[2] ** p) - ratio

    low, high = 0.05, 8.0
    if mismatch(low) * mismatch(high) > 0:
        return math.nan
    return float(brentq(mismatch, low, high, xtol=1e-12))


def richardson(values, steps, order):
    """Richardson extrapolation to h = 0 from the last two of the values, for v(h) = v₀ + C hᵖ.

    Parameters
    ----------
    values, steps : array_like
        At least two values and their strictly decreasing positive steps.
    order : float
        p > 0.

    Returns
    -------
    float
        v₀ = v₂ + (v₂ − v₁) h₂ᵖ / (h₁ᵖ − h₂ᵖ) with (h₁, v₁), (h₂, v₂) the last two.
    """
    values = check_array("values", values)
    steps = check_array("steps", steps, 0.0, math.inf, low_open=True, high_open=True)
    if values.size != steps.size or values.size < 2:
        raise ValueError(f"values and steps must have the same length >= 2, got {values.size} and {steps.size}")
    if np.any(np.diff(steps) >= 0):
        raise ValueError("steps must be strictly decreasing")
    order = check_positive("order", order)
    h1, h2 = steps[-2] ** order, steps[-1] ** order
    return float(values[-1] + (values[-1] - values[-2]) * h2 / (h1 - h2))


def _three(values, steps):
    values = check_array("values", values)
    steps = check_array("steps", steps, 0.0, math.inf, low_open=True, high_open=True)
    if values.size != 3 or steps.size != 3:
        raise ValueError(f"values and steps must have 3 entries each, got {values.size} and {steps.size}")
    if np.any(np.diff(steps) >= 0):
        raise ValueError("steps must be strictly decreasing")
    return values, steps


@dataclass(frozen=True)
class ContinuousEstimate:
    """An estimate of the continuous-attitude AD or PFD from three grids, with an error bar.

    Attributes
    ----------
    value : float
        The central estimate: the trapezoid-rule value on the finest grid, %.
    bar : float
        Half-width of the error bar, percentage points.
    order_plain, order_trapezoid : float
        Observed orders of the plain and trapezoid sequences (NaN: not monotone).
    estimates : dict
        Every estimate that went into the bar: ``"trapezoid"`` (finest grid),
        ``"richardson plain"`` (plain means, observed order, or 1 where it is
        undefined or outside [0.5, 4]), ``"richardson plain p=1"`` and
        ``"richardson trapezoid"`` (trapezoid values, observed order, or 1).
    last_change : float
        |trapezoid(finest) − trapezoid(middle)|, the floor of the bar.
    """

    value: float
    bar: float
    order_plain: float
    order_trapezoid: float
    estimates: dict
    last_change: float

    @property
    def low(self):
        return self.value - self.bar

    @property
    def high(self):
        return self.value + self.bar

    def contains(self, x):
        """Whether ``x`` lies within value ± bar."""
        return bool(self.low <= x <= self.high)


def _usable(order):
    return order if (math.isfinite(order) and 0.5 <= order <= 4.0) else 1.0


def continuous_estimate(plain, trapezoid, steps):
    """Estimate the continuous-attitude value from plain grid means and trapezoid values at three steps.

    The central value is the trapezoid value on the finest grid (it removes the
    plain mean's known O(h) edge bias).  Richardson extrapolations — of the
    plain means with their observed order (or 1), of the plain means with
    order 1, and of the trapezoid values with their observed order (or 1) — are
    the other estimates; the bar is the largest distance of any of them from
    the central value, and at least the last change of the trapezoid value.
    The full/stopped boundary (and the grazing stops) are discontinuities of the
    integrand, so no order is guaranteed and the bar is an estimate, not a bound.

    Parameters
    ----------
    plain, trapezoid : array_like, shape (3,)
        Plain grid means and trapezoid values (%, from :func:`grid_means`).
    steps : array_like, shape (3,)
        Their IP steps, strictly decreasing.

    Returns
    -------
    ContinuousEstimate
    """
    plain, steps = _three(plain, steps)
    trapezoid, _ = _three(trapezoid, steps)
    order_plain = observed_order(plain, steps)
    order_trapezoid = observed_order(trapezoid, steps)
    estimates = {
        "trapezoid": float(trapezoid[-1]),
        "richardson plain": richardson(plain, steps, _usable(order_plain)),
        "richardson plain p=1": richardson(plain, steps, 1.0),
        "richardson trapezoid": richardson(trapezoid, steps, _usable(order_trapezoid)),
    }
    value = estimates["trapezoid"]
    last_change = float(abs(trapezoid[-1] - trapezoid[-2]))
    bar = max(last_change, max(abs(e - value) for e in estimates.values()))
    return ContinuousEstimate(value=value, bar=float(bar), order_plain=order_plain,
                              order_trapezoid=order_trapezoid, estimates=estimates, last_change=last_change)


@dataclass(frozen=True)
class StepStudy:
    """AD and PFD of several configurations on a sequence of IP grids (:func:`step_study`).

    Arrays indexed ``[configuration, step]``.

    Attributes
    ----------
    lp0, tension : ndarray, shape (n_config,)
    steps_deg : ndarray, shape (n_step,)
        IP steps, decreasing.
    ad_plain, ad_trapezoid, pfd_plain, pfd_trapezoid : ndarray
        From :func:`grid_means`, %.
    rtol, atol : float
    """

    lp0: np.ndarray
    tension: np.ndarray
    steps_deg: np.ndarray
    ad_plain: np.ndarray
    ad_trapezoid: np.ndarray
    pfd_plain: np.ndarray
    pfd_trapezoid: np.ndarray
    rtol: float
    atol: float

    def estimate(self, configuration, quantity="AD", last=3):
        """:func:`continuous_estimate` for one configuration from steps ``[last-3:last]``.

        Parameters
        ----------
        configuration : int
            Row index.
        quantity : {"AD", "PFD"}
        last : int
            One past the finest step used (3: the first three steps).
        """
        if quantity not in ("AD", "PFD"):
            raise ValueError(f"quantity must be 'AD' or 'PFD', got {quantity!r}")
        last = check_whole("last", last, 3, self.steps_deg.size)
        pick = slice(last - 3, last)
        plain, trapezoid = ((self.ad_plain, self.ad_trapezoid) if quantity == "AD"
                            else (self.pfd_plain, self.pfd_trapezoid))
        return continuous_estimate(plain[configuration, pick], trapezoid[configuration, pick],
                                   self.steps_deg[pick])


def step_study(lp0, tension, steps_deg=(5.0, 2.5, 1.0), rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, cache=True):
    """AD and PFD, plain and trapezoid-weighted, on IP grids of decreasing step (paper: 5°).

    Parameters
    ----------
    lp0, tension : array_like, shape (n_config,)
        Configurations (L̃′₀, T̃₀), Eq. (7).
    steps_deg : sequence of float
        At least 3 strictly decreasing IP steps, each a divisor of 90°
        (a 1° grid is 181 × 181 IPs).
    rtol, atol : float
        Integrator tolerances.
    cache : bool
        Keep the result in the on-disk cache (:mod:`tetherlib.cache`; chapter 07 and its appendix
        share it).

    Returns
    -------
    StepStudy
    """
    lp0, tension = check_configurations(lp0, tension)
    steps = np.array([check_step_deg(s) for s in np.atleast_1d(np.asarray(steps_deg, dtype=float))])
    if steps.size < 3 or np.any(np.diff(steps) >= 0):
        raise ValueError(f"steps_deg must hold at least 3 strictly decreasing steps, got {tuple(steps_deg)!r}")
    rtol, atol = check_tolerances(rtol, atol)

    def compute():
        values = np.empty((4, lp0.size, steps.size))
        for c in range(lp0.size):
            for s, step in enumerate(steps):
                values[:, c, s] = grid_means(deployment_map(lp0[c], tension[c], step, rtol, atol))
        return StepStudy(lp0=lp0, tension=tension, steps_deg=steps, ad_plain=values[0], ad_trapezoid=values[1],
                         pfd_plain=values[2], pfd_trapezoid=values[3], rtol=rtol, atol=atol)

    return cached_study("step_study", StepStudy, compute, cache, lp0=lp0, tension=tension, steps_deg=steps,
                        rtol=rtol, atol=atol)
