"""Section IV: Table 1, the maps of Figs. 3–11 and the one-at-a-time design trends (chapter 02).

* :func:`table_1_rows` recomputes Table 1 and the maps of Figs. 3–11 from the
  dimensional inputs, for any mission parameters (h, L_f);
* :func:`design_trend` gives AD and PFD along one design parameter
  (T₀, m̄ or L̇₀) with the other two held, as Section IV varies them "one at a
  time" (:data:`SECTION_IV_TRENDS` holds the paper's three studies);
  :func:`full_deployment_speed_mps` finds where PFD reaches 100 %.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from tetherlib._validation import check_array, check_number, check_positive, check_whole
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, deployment_map
from tetherlib.parameters import to_nondimensional
from .paper import SECTION_IV_ALTITUDE_M, SECTION_IV_LENGTH_M, TABLE_1, TableRow
from .settings import least_passing


def section_iv_configurations(altitude_m=SECTION_IV_ALTITUDE_M, length_m=SECTION_IV_LENGTH_M):
    """The nine rows of Table 1 with the mission parameters (h, L_f) replaced.

    The paper uses h = 1200 km, L_f = 2.85 km; other values give the same
    design study for another mission (AD/PFD then differ from Table 1).
    """
    altitude_m = check_number("altitude_m", altitude_m, 0.0, math.inf, high_open=True)
    length_m = check_positive("length_m", length_m)
    return tuple(dataclasses.replace(row, altitude_m=altitude_m, length_m=length_m) for row in TABLE_1)


def table_1_rows(step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, altitude_m=SECTION_IV_ALTITUDE_M,
                 length_m=SECTION_IV_LENGTH_M):
    """Table 1 and the maps of Figs. 3–11, recomputed from the dimensional inputs.

    Each configuration goes through Eq. (7) to (L̃′₀, T̃₀) and one
    :func:`~tetherlib.deployment_map`.

    Returns
    -------
    list of :class:`studies.paper.TableRow`
        In Table 1's order, each with ``.configuration`` (paper values), ``.lp0``,
        ``.tension``, ``.result`` (the map), ``.ad`` and ``.pfd``.
    """
    rows = []
    for configuration in section_iv_configurations(altitude_m, length_m):
        lp0, tension = configuration.nondimensional
        rows.append(TableRow(configuration, lp0, tension, deployment_map(lp0, tension, step_deg, rtol, atol)))
    return rows


DESIGN_PARAMETERS = {
    "mass_kg": ("effective mass", r"$\bar m$", "kg"),
    "tension_N": ("tether tension", r"$T_0$", "N"),
    "speed_mps": ("separation speed", r"$\dot L_0$", "m/s"),
}
"""The three design parameters: name → (words, symbol, SI unit)."""


SECTION_IV_TRENDS = {
    "mass_kg": dict(values=(10.0, 17.5), tension_N=0.100, speed_mps=5.0, figures=("Fig. 3", "Fig. 4", "Fig. 5")),
    "tension_N": dict(values=(0.050, 0.200), mass_kg=17.5, speed_mps=4.0, figures=("Fig. 6", "Fig. 8", "Fig. 7")),
    "speed_mps": dict(values=(3.0, 6.0), tension_N=0.050, mass_kg=17.5, figures=("Fig. 9", "Fig. 10", "Fig. 11")),
}
"""Section IV's three one-at-a-time studies: the range of the varied parameter (its operating range)
and the values held (Sections IV.A, B, C); ``figures`` are the paper figures on each curve."""


@dataclass(frozen=True)
class Trend:
    """AD and PFD along one design parameter, the others held.

    Attributes
    ----------
    parameter : str
        ``"mass_kg"``, ``"tension_N"`` or ``"speed_mps"``.
    values : ndarray
        The varied parameter, SI units.
    lp0, tension : ndarray
        L̃′₀ and T̃₀ of each point (Eq. 7).
    average_deployment, full_deployment : ndarray
        AD and PFD, %.
    held : dict
        The fixed design and mission parameters (SI).
    """

    parameter: str
    values: np.ndarray
    lp0: np.ndarray
    tension: np.ndarray
    average_deployment: np.ndarray
    full_deployment: np.ndarray
    held: dict


def _configuration_values(parameter, value, held):
    values = dict(held)
    values[parameter] = value
    return values


def design_trend(parameter, values, *, tension_N=0.1, mass_kg=17.5, speed_mps=5.0,
                 altitude_m=SECTION_IV_ALTITUDE_M, length_m=SECTION_IV_LENGTH_M, step_deg=5.0,
                 rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """AD and PFD as functions of one design parameter (Section IV, "varied one at a time").

    Parameters
    ----------
    parameter : {"mass_kg", "tension_N", "speed_mps"}
        The design parameter to vary (m̄, T₀ or L̇₀).
    values : array_like
        Its values, SI units (kg, N, m/s).
    tension_N, mass_kg, speed_mps : float
        The held design parameters (the varied one's entry is ignored).
    altitude_m, length_m : float
        Mission parameters h and L_f (Section IV: 1200 km, 2.85 km).
    step_deg, rtol, atol : float
        As for :func:`~tetherlib.deployment_map`.

    Returns
    -------
    Trend
    """
    if parameter not in DESIGN_PARAMETERS:
        raise ValueError(f"parameter must be one of {', '.join(DESIGN_PARAMETERS)}, got {parameter!r}")
    # T₀ may be 0 (no friction); m̄ and L̇₀ must be positive.
    values = check_array("values", values, 0.0, math.inf, low_open=parameter != "tension_N", high_open=True)
    held = dict(tension_N=tension_N, mass_kg=mass_kg, speed_mps=speed_mps)
    lp0s, tensions, ads, pfds = [], [], [], []
    for value in values:
        point = _configuration_values(parameter, float(value), held)
        lp0, tension = to_nondimensional(altitude_m, length_m, point["tension_N"], point["mass_kg"],
                                         point["speed_mps"])
        result = deployment_map(lp0, tension, step_deg, rtol, atol)
        lp0s.append(lp0)
        tensions.append(tension)
        ads.append(result.average_deployment)
        pfds.append(result.full_deployment)
    held = {name: value for name, value in held.items() if name != parameter}
    held.update(altitude_m=altitude_m, length_m=length_m)
    return Trend(parameter=parameter, values=values, lp0=np.array(lp0s), tension=np.array(tensions),
                 average_deployment=np.array(ads), full_deployment=np.array(pfds), held=held)


def section_iv_trend(parameter, points=16, *, altitude_m=SECTION_IV_ALTITUDE_M, length_m=SECTION_IV_LENGTH_M,
                     step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """One of the paper's three studies (:data:`SECTION_IV_TRENDS`) on ``points`` equally spaced values.

    The values always include the paper's own (the Table 1 points), so the
    curve passes through them.
    """
    points = check_whole("points", points, 2, 10_000)
    study = SECTION_IV_TRENDS[parameter]
    low, high = study["values"]
    paper_values = [getattr(row, parameter) for row in TABLE_1 if row.figure in study["figures"]]
    values = np.union1d(np.linspace(low, high, points), paper_values)
    held = {name: study[name] for name in DESIGN_PARAMETERS if name != parameter}
    return design_trend(parameter, values, altitude_m=altitude_m, length_m=length_m, step_deg=step_deg,
                        rtol=rtol, atol=atol, **held)


def full_deployment_speed_mps(tension_N=0.050, mass_kg=17.5, low_mps=3.0, high_mps=6.0, *,
                          altitude_m=SECTION_IV_ALTITUDE_M, length_m=SECTION_IV_LENGTH_M, step_deg=5.0,
                          rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, resolution_mps=1e-4):
    """The smallest separation speed L̇₀ in [low, high] at which every IP deploys fully (PFD = 100 %).

    Bisection on "PFD = 100 %", which assumes that, once reached, full
    deployment persists at higher speeds (Section IV.C's assumption; the
    chapter checks it on a grid up to 6 m/s).

    Returns
    -------
    float
        The threshold speed in m/s (to ``resolution_mps``), or NaN if ``high_mps``
        does not give PFD = 100 %; ``low_mps`` if it already does.
    """
    low_mps = check_positive("low_mps", low_mps)
    high_mps = check_number("high_mps", high_mps, low_mps, math.inf, low_open=True, high_open=True)
    resolution_mps = check_positive("resolution_mps", resolution_mps)

    def full(speed):
        lp0, tension = to_nondimensional(altitude_m, length_m, tension_N, mass_kg, speed)
        return deployment_map(lp0, tension, step_deg, rtol, atol).full_deployment >= 100.0

    if not full(high_mps):
        return math.nan
    if full(low_mps):
        return low_mps
    return least_passing(full, low_mps, high_mps, lambda low, high: high - low <= resolution_mps)
