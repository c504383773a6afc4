"""Why the book's AD sits 0.08–0.13 pp above Table 1's: the hypotheses tested (chapter 02).

:func:`ad_offset_study` collects them: (a) tolerances, (b) the unit of L(0), (c) which point
is recorded as the final length, (d) other constants, Eq. (6)'s misprint and weighted averages.
:func:`matching_tension_scale` and :func:`recording_scan` are scans behind two of them.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tetherlib._validation import check_array
from tetherlib.core.grid import reduce_grid
from tetherlib.core.stepper import FULL
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, attitude_grid, deployment_map
from tetherlib.parameters import to_nondimensional
from tetherlib.trajectory import trajectory
from .ode45 import RECORDINGS, ode45_map


def last_step_map(lp0, tension, step_deg=5.0, rtol=1e-3, atol=1e-6, formulation="cartesian"):
    """Final lengths recorded at the last accepted step before the L̃′ = 0 event (library integrator).

    Emulates a program that keeps the last step it took rather than the
    located event (hypothesis (c) of the book); full runs count as 1.

    Returns
    -------
    ndarray, shape (n, n)
        L̃ per IP (rows θ₀, columns φ₀).
    """
    angles = attitude_grid(step_deg)
    reduced = reduce_grid(angles, angles)
    values = np.empty(reduced.task_pitch_deg.size)
    for k, (pitch, roll) in enumerate(zip(reduced.task_pitch_deg, reduced.task_roll_deg)):
        run = trajectory(lp0, tension, float(pitch), float(roll), rtol, atol, formulation=formulation)
        values[k] = 1.0 if run.outcome == FULL else run.length[-2]
    return values[reduced.source]


@dataclass(frozen=True)
class Hypothesis:
    """One candidate explanation of the AD offset and what it gives for each Table 1 row.

    Attributes
    ----------
    label : str
        Short tag, e.g. ``"(a) ode45 defaults"``.
    description : str
        What was changed.
    average_deployment, full_deployment : ndarray
        AD and PFD (%) per configuration, in the order passed to :func:`ad_offset_study`.
    """

    label: str
    description: str
    average_deployment: np.ndarray
    full_deployment: np.ndarray


SHORT_SPAN_S = 3000.0
"""The second time span tried for the ode45 re-implementation (hypothesis (a)), s: the paper does not give one."""


def ad_offset_study(configurations, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """AD and PFD of each configuration under every hypothesis the book tests for the AD offset.

    The hypotheses (each changes one thing from the book's setting):

    * ``book`` — the library's defaults (reference);
    * ``(a)`` tolerances: the library's integrator at ode45's default RelTol 1e-3, AbsTol 1e-6;
      :func:`ode45_map` (MATLAB's algorithm on the dimensional equations) at the defaults, time span one
      orbit, and a time span of 3000 s (MaxStep 300 s);
    * ``(b)`` L(0) = 1e-5 m instead of 1e-5 L_f;
    * ``(c)`` the final length recorded at the last accepted step before the event (library at
      ode45 tolerances; library on the spherical Eqs. (4)–(6) at the book's tolerances; ode45 clone),
      or at the last ``Refine = 4`` output point (ode45 clone);
    * ``(d)`` other: Ω from the nomenclature's G M_e; Eq. (3) with Eq. (6)'s misprint 3cos²φ;
      averages weighted differently (trapezoid rule over the grid, cos φ₀ area weights).

    Parameters
    ----------
    configurations : sequence of Configuration
        Dimensional configurations (e.g. :data:`studies.paper.TABLE_1`).
    step_deg : float
        IP grid step for every hypothesis.
    rtol, atol : float
        The book's tolerances (reference and (b), (d)).

    Returns
    -------
    list of Hypothesis
        The first is the reference (``"book"``).  Hypotheses that change only how the library's
        runs are recorded or averaged report the book's PFD; the ode45-clone ones report their own.
    """
    from tetherlib.core.constants import EARTH_MASS_PAPER_KG, NEWTON_G_PAPER

    loose = dict(rtol=1e-3, atol=1e-6)
    results = {}

    def record(label, description, pairs):
        ad, pfd = zip(*pairs)
        results[label] = Hypothesis(label, description, np.array(ad, dtype=float), np.array(pfd, dtype=float))

    maps = [deployment_map(*c.nondimensional, step_deg, rtol, atol) for c in configurations]
    record("book", f"library, rtol {rtol:g}, atol {atol:g}, L(0) = 1e-5 L_f, located event",
           [(m.average_deployment, m.full_deployment) for m in maps])
    pairs = []
    for c in configurations:
        m = deployment_map(*c.nondimensional, step_deg, **loose)
        pairs.append((m.average_deployment, m.full_deployment))
    record("(a) library, ode45 tolerances", "library integrator at RelTol 1e-3, AbsTol 1e-6", pairs)
    clones = [ode45_map(c, step_deg, **loose) for c in configurations]
    record("(a) ode45, span 1 orbit", "MATLAB ode45 algorithm, dimensional Eqs. (1)-(3), defaults, "
           "t in [0, one orbit]", [(m.average_deployment("event"), m.full_deployment) for m in clones])
    short = [ode45_map(c, step_deg, final_time_s=SHORT_SPAN_S, **loose) for c in configurations]
    record("(a) ode45, span 3000 s", "as above, t in [0, 3000 s] (MaxStep 300 s)",
           [(m.average_deployment("event"), m.full_deployment) for m in short])
    pairs = []
    for c in configurations:
        lp0, tension = c.nondimensional
        m = deployment_map(lp0, tension, step_deg, rtol, atol, initial_length=1e-5 / c.length_m)
        pairs.append((m.average_deployment, m.full_deployment))
    record("(b) L(0) = 1e-5 m", "initial length 1e-5 m instead of 1e-5 L_f", pairs)
    pairs = []
    for c, m in zip(configurations, maps):
        values = last_step_map(*c.nondimensional, step_deg, **loose)
        pairs.append((100.0 * values.mean(), m.full_deployment))
    record("(c) last step, library", "length at the last accepted step before L' = 0, library at ode45 "
           "tolerances", pairs)
    pairs = []
    for c, m in zip(configurations, maps):
        values = last_step_map(*c.nondimensional, step_deg, rtol, atol, formulation="spherical")
        pairs.append((100.0 * values.mean(), m.full_deployment))
    record("(c) last step, Eqs. (4)-(6), tight", "length at the last accepted step before L' = 0, library "
           "integrator on the spherical Eqs. (4)-(6) at the book's tolerances", pairs)
    record("(c) last step, ode45", "length at the last accepted step before L' = 0, ode45 clone, defaults",
           [(m.average_deployment("last_step"), m.full_deployment) for m in clones])
    record("(c) last output, ode45", "length at the last Refine = 4 output before the event, ode45 clone, "
           "defaults", [(m.average_deployment("last_output"), m.full_deployment) for m in clones])
    pairs = []
    mu = NEWTON_G_PAPER * EARTH_MASS_PAPER_KG
    for c in configurations:
        lp0, tension = to_nondimensional(c.altitude_m, c.length_m, c.tension_N, c.mass_kg, c.speed_mps, mu_m3ps2=mu)
        m = deployment_map(lp0, tension, step_deg, rtol, atol)
        pairs.append((m.average_deployment, m.full_deployment))
    record("(d) $\\Omega$ from $G M_e$", "Omega from the nomenclature's G = 6.6742e-11, M_e = 5.98e24 kg", pairs)
    misprinted = [ode45_map(c, step_deg, rtol, atol, misprint=True) for c in configurations]
    record("(d) misprinted Eq. (6)", "Eq. (3) with 3cos^2(phi) (the misprint of Eq. (6)), ode45 clone at the "
           "book's tolerances", [(m.average_deployment("event"), m.full_deployment) for m in misprinted])
    weights = np.ones(maps[0].pitch_deg.size)
    weights[[0, -1]] = 0.5
    trapezoid = np.outer(weights, weights)
    area = np.outer(np.ones(weights.size), np.cos(np.deg2rad(maps[0].roll_deg)))
    for label, description, w in (("(d) trapezoid average", "AD as a trapezoid-rule mean over the grid", trapezoid),
                                  ("(d) area-weighted average", "AD weighted by cos(phi0) (area on the sphere)",
                                   area)):
        record(label, description, [(100.0 * float(np.sum(w * m.final_length) / np.sum(w)), m.full_deployment)
                                    for m in maps])
    return list(results.values())


def matching_tension_scale(configuration, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, bracket=(0.98, 1.02)):
    """The factor on T̃₀ (equivalently on T₀/m̄) that makes the book's AD equal the paper's.

    If one error in a parameter (a constant, a mass) caused the offset, this
    factor would be the same for every Table 1 row.

    Returns
    -------
    float
        The factor, or NaN if the paper's AD is not reached inside ``bracket``.
    """
    lp0, tension = configuration.nondimensional

    def offset(scale):
        return deployment_map(lp0, tension * scale, step_deg, rtol, atol).average_deployment - configuration.paper_ad

    low, high = bracket
    if offset(low) * offset(high) > 0:
        return math.nan
    return brentq(offset, low, high, xtol=1e-7)


@dataclass(frozen=True)
class RecordingScan:
    """AD offsets of the "recorded at the wrong point" hypothesis (c) over ode45 tolerances.

    Attributes
    ----------
    rtol : ndarray
        ode45 RelTol values (AbsTol = RelTol/1000, ode45's default ratio).
    average_deployment : dict of ndarray, shape (n_rtol, n_configurations)
        AD (%) for each of :data:`RECORDINGS`.
    full_deployment : ndarray, shape (n_rtol, n_configurations)
        PFD (%) of the same runs.
    """

    rtol: np.ndarray
    average_deployment: dict
    full_deployment: np.ndarray


def recording_scan(configurations, rtol_values=(1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10), step_deg=5.0):
    """Hypothesis (c) at every step size: ode45 maps over a range of RelTol, all recordings.

    How far the last step (or last output point) lies before the L̇ = 0 event
    depends on the step size, so a recording offset could be any size; this
    scans the tolerance to see whether some step size makes it match every
    Table 1 row at once.

    Returns
    -------
    RecordingScan
    """
    rtol_values = check_array("rtol_values", rtol_values, 1e-13, 0.1, high_open=True)
    ads = {name: np.empty((rtol_values.size, len(configurations))) for name in RECORDINGS}
    pfds = np.empty((rtol_values.size, len(configurations)))
    for i, rtol in enumerate(rtol_values):
        for j, configuration in enumerate(configurations):
            result = ode45_map(configuration, step_deg, float(rtol), float(rtol) * 1e-3)
            for name in RECORDINGS:
                ads[name][i, j] = result.average_deployment(name)
            pfds[i, j] = result.full_deployment
    return RecordingScan(rtol=rtol_values, average_deployment=ads, full_deployment=pfds)
