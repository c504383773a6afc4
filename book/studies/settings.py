"""Settings and input checks shared by the numerical studies (tolerance, stop detection, IP step, L(0)).

The paper used MATLAB's ``ode45`` and states no tolerances; its defaults and the tightest
tolerances of the book's ladder are named here once.
"""

import math

from tetherlib._validation import check_array, check_same_length
from tetherlib.options import FORMULATIONS

ODE45_RTOL = 1e-3
"""MATLAB ``ode45``'s default relative tolerance (RelTol)."""


ODE45_ATOL = 1e-6
"""MATLAB ``ode45``'s default absolute tolerance (AbsTol)."""


ODE45_REFINE = 4
"""MATLAB ``ode45``'s default Refine: output points per step (the step end and 3 interpolated points)."""


TIGHTEST_RTOL = 1e-11
"""Tightest relative tolerance of the default ladder (the reference of :func:`tolerance_study`)."""


TIGHTEST_ATOL = 1e-13
"""Absolute tolerance paired with :data:`TIGHTEST_RTOL` (the floor of the ladder's absolute tolerances)."""


TRANSITION_POINTS = ((0.2, 0.1), (1.1, 0.8), (2.0, 2.0), (10.0, 50.0))
"""(L̃′₀, T̃₀) points of the book's 30 × 30 grid (Figs. 12–13) inside the transition (0 < PFD < 100 %),
from its low-left to its high-right end."""


def check_formulations(formulations):
    """A non-empty tuple of :data:`tetherlib.maps.FORMULATIONS` names (one name alone is a tuple of one)."""
    if isinstance(formulations, str):
        formulations = (formulations,)
    formulations = tuple(formulations)
    if not formulations or any(f not in FORMULATIONS for f in formulations):
        raise ValueError(f"formulations must be a non-empty sequence of {', '.join(FORMULATIONS)}, "
                         f"got {formulations!r}")
    return formulations


def check_configurations(lp0, tension):
    """``lp0`` (finite, > 0) and ``tension`` (finite, >= 0) as float arrays of the same length."""
    lp0 = check_array("lp0", lp0, 0.0, math.inf, low_open=True, high_open=True)
    tension = check_array("tension", tension, 0.0, math.inf, high_open=True)
    return check_same_length(("lp0", "tension"), lp0, tension)


def least_passing(passes, low, high, close_enough):
    """The least value in (``low``, ``high``] at which ``passes`` holds, by bisection, to within the bracket
    ``close_enough(low, high)`` accepts; ``passes`` must be monotone (False below a threshold, True above)
    and True at ``high``, False at ``low``. Returns the upper end of the last bracket (a value that passes).
    """
    while not close_enough(low, high):
        middle = 0.5 * (low + high)
        if passes(middle):
            high = middle
        else:
            low = middle
    return high


def log_bisect(holds, low, high, refinements):
    """The least value in [low, high] where ``holds`` (False at ``low``, True at ``high``): ``refinements``
    bisections in log, returning the upper end of the last bracket."""
    a, b = math.log(low), math.log(high)
    for _ in range(refinements):
        middle = 0.5 * (a + b)
        if holds(math.exp(middle)):
            b = middle
        else:
            a = middle
    return math.exp(b)


def scan_threshold(points, scanned, holds, change, refinements):
    """The first of the increasing ``points`` where ``holds(scanned[k])``, refined by :func:`log_bisect` of
    ``holds(change(x))`` against the point before it; ``points[0]`` if it holds there, NaN if nowhere."""
    first = next((k for k, value in enumerate(scanned) if holds(value)), None)
    if first is None:
        return math.nan
    if first == 0:
        return float(points[0])
    return log_bisect(lambda x: holds(change(x)), points[first - 1], points[first], refinements)
