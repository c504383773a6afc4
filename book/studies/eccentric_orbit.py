"""How far the circular orbit holds: the paper's missions released from an eccentric orbit (chapter 14).

The library's eccentric models (``eccentricity``, ``true_anomaly_deg``; :mod:`tetherlib.orbit`) keep the
centre of mass on a Keplerian ellipse and measure (L̃′₀, T̃₀) and time in units of the mean motion n.  The
paper's missions keep their semi-major axis, a = R_e + 1200 km, so their pairs are the paper's and e alone
changes; the perigee then limits e (:func:`eccentricity_limit`).  REBOUND (:mod:`studies.full_physics`) is the
independent check, with the centre of mass free.  Everything here is a generator of the chapter's numbers; the
chapter only calls and shows.

The full-deployment rule.  Along the orbit normal the tether stays on it (x = y = 0 is invariant), and
z̈ = −(a/R)³ z − T̃₀ with (a/R)³ = ((1 + e cos ν)/(1 − e²))³ = 1 + 3e cos ν + O(e²).  Its energy
E = ½ż² + ½(a/R)³z² + T̃₀z changes at the rate ½ d(a/R)³/dt z², so to first order in e, along the circular
orbit's limiting run z₀(t) = (1 + T̃₀) cos(t − t_f) − T̃₀ (cos t_f = T̃₀/(1 + T̃₀), z₀(t_f) = 1 with ż₀ = 0),
the least speed that reaches z = 1 is

    L̃′₀² = 1 + 2T̃₀ + 3e g(ν₀),   g = cos(ν₀ + t_f) + ∫₀^{t_f} sin(ν₀ + t) z₀² dt = C cos ν₀ + S sin ν₀,

that is L̃′₀ ≈ √(1 + 2T̃₀) [1 + (3e/2) g(ν₀)/(1 + 2T̃₀)] (:func:`rule_coefficients`, :func:`rule_shift`).
"""

import math

import numpy as np

from tetherlib import cache as disk_cache
from tetherlib.core.constants import EARTH_RADIUS_M
from tetherlib.core.stepper import FULL
from tetherlib.maps import deployment_map
from tetherlib.orbit import PERIGEE_ALTITUDE_MIN_M
from tetherlib.trajectory import trajectory
from . import full_physics
from .full_physics import PAPER_ALTITUDE_M, PAPER_LENGTH_M, paper_missions, placements
from .settings import least_passing, scan_threshold

ECCENTRICITIES = (0.0, 0.01, 0.03, 0.1)
"""The chapter's ladder of eccentricities."""
REBOUND_ECCENTRICITIES = (0.01, 0.05, 0.1)
"""The eccentricities of the REBOUND check."""
REBOUND_ANOMALIES_DEG = (0.0, 90.0, 180.0)
"""The release anomalies of the REBOUND check: perigee, a quarter orbit later, apogee."""
THRESHOLD_ANOMALIES_DEG = (0.0, 90.0, 180.0, 270.0)
"""The release anomalies at which the chapter's thresholds in e are sought."""
THRESHOLD_LOW = 1e-4
"""The least e of the threshold scans (:func:`eccentricity_thresholds`)."""
AD_THRESHOLD_PP = 0.1
"""The change of AD, percentage points, that counts as the chart moving (:func:`eccentricity_thresholds`)."""
SCAN_ECCENTRICITIES = (0.03, 0.1)
"""The eccentricities of the chapter's scans over the release's true anomaly (:func:`anomaly_scan`)."""
RULE_TENSIONS = (0.5, 2.0)
"""The tensions T̃₀ at which the chapter measures the full-deployment speed on the ellipse (:func:`rule_study`)."""
RULE_ECCENTRICITIES = (0.01, 0.03, 0.1)
"""The eccentricities of that measurement."""
LIBRATION_ECCENTRICITY = 0.1
"""The orbit of the chapter's libration check (:func:`libration`)."""
LIBRATION_TURNS = 3
"""The orbits it spans."""


def _orbit(eccentricity, anomaly_deg):
    """The map options of an orbit: none for the circle (its ν₀ means nothing there)."""
    return dict(eccentricity=eccentricity, true_anomaly_deg=anomaly_deg) if eccentricity else {}


def eccentricity_limit(altitude_m=PAPER_ALTITUDE_M, lowest_altitude_m=PERIGEE_ALTITUDE_MIN_M):
    """The largest e of an orbit of semi-major axis R_e + ``altitude_m`` whose perigee clears ``lowest_altitude_m``:
    r_p = a(1 − e) ≥ R_e + h_min."""
    return 1.0 - (EARTH_RADIUS_M + lowest_altitude_m) / (EARTH_RADIUS_M + altitude_m)


def missions():
    """The distinct Table 1 configurations, each with its (L̃′₀, T̃₀) (mean motion of a = R_e + 1200 km)."""
    return [dict(label=c.figure, configuration=c, lp0=c.nondimensional[0], tension=c.nondimensional[1],
                 mass_kg=c.mass_kg) for c in paper_missions()]


def mission_maps(step_deg, eccentricities=ECCENTRICITIES, anomalies_deg=(0.0, 180.0)):
    """AD, PFD and the median and longest durations (t̃) of every mission's map, per e and ν₀.

    Returns a dict of arrays of shape (missions, eccentricities, anomalies): ``ad``, ``pfd``, ``median_duration``,
    ``max_duration``, with ``eccentricities``, ``anomalies_deg`` and ``labels``.
    """
    shape = (len(missions()), len(eccentricities), len(anomalies_deg))
    out = {name: np.empty(shape) for name in ("ad", "pfd", "median_duration", "max_duration")}
    for i, mission in enumerate(missions()):
        for j, e in enumerate(eccentricities):
            for k, nu in enumerate(anomalies_deg):
                result = deployment_map(mission["lp0"], mission["tension"], step_deg, **_orbit(e, nu))
                out["ad"][i, j, k] = result.average_deployment
                out["pfd"][i, j, k] = result.full_deployment
                out["median_duration"][i, j, k] = float(np.median(result.duration))
                out["max_duration"][i, j, k] = float(np.max(result.duration))
    return dict(out, eccentricities=np.array(eccentricities), anomalies_deg=np.array(anomalies_deg),
                labels=[m["label"] for m in missions()])


def anomaly_scan(step_deg, eccentricities, anomaly_step_deg):
    """AD and PFD of every mission against ν₀ in [0°, 360°] (step ``anomaly_step_deg``), per e; and the circle's.

    Returns ``anomalies_deg`` (n,), ``ad``, ``pfd`` of shape (missions, eccentricities, n) and ``ad_circle``,
    ``pfd_circle`` (missions,).
    """
    anomalies = np.arange(0.0, 360.0 + 0.5 * anomaly_step_deg, anomaly_step_deg)
    ad = np.empty((len(missions()), len(eccentricities), anomalies.size))
    pfd = np.empty_like(ad)
    circle_ad, circle_pfd = [], []
    for i, mission in enumerate(missions()):
        circle = deployment_map(mission["lp0"], mission["tension"], step_deg)
        circle_ad.append(circle.average_deployment)
        circle_pfd.append(circle.full_deployment)
        for j, e in enumerate(eccentricities):
            for k, nu in enumerate(anomalies):
                result = deployment_map(mission["lp0"], mission["tension"], step_deg, **_orbit(e, nu))
                ad[i, j, k], pfd[i, j, k] = result.average_deployment, result.full_deployment
    return dict(anomalies_deg=anomalies, ad=ad, pfd=pfd, ad_circle=np.array(circle_ad),
                pfd_circle=np.array(circle_pfd), eccentricities=np.array(eccentricities))


def _change(mission, e, nu, step_deg, circle):
    result = deployment_map(mission["lp0"], mission["tension"], step_deg, **_orbit(e, nu))
    return result.average_deployment - circle.average_deployment, int(np.count_nonzero(result.outcome != circle.outcome))


def eccentricity_thresholds(step_deg, anomalies_deg=THRESHOLD_ANOMALIES_DEG, refinements=6, low=THRESHOLD_LOW,
                            high=None, scan=13, ad_pp=AD_THRESHOLD_PP):
    """Per mission and ν₀, the smallest e at which one IP changes outcome and at which AD moves by ``ad_pp``.

    ``scan`` log-spaced e in [``low``, ``high``] (default: up to :func:`eccentricity_limit`, the perigee at
    100 km), then ``refinements`` bisections in log e.  NaN where the change does not happen below ``high``.

    Returns
    -------
    dict
        ``pfd_e`` and ``ad_e`` of shape (missions, anomalies); ``labels``, ``anomalies_deg``, ``high``.
    """
    high = eccentricity_limit() if high is None else high
    grid = np.geomspace(low, high, scan)
    pfd_e = np.full((len(missions()), len(anomalies_deg)), math.nan)
    ad_e = np.full_like(pfd_e, math.nan)
    for i, mission in enumerate(missions()):
        circle = deployment_map(mission["lp0"], mission["tension"], step_deg)
        for k, nu in enumerate(anomalies_deg):
            changes = [_change(mission, e, nu, step_deg, circle) for e in grid]

            def change(e, nu=nu):
                return _change(mission, e, nu, step_deg, circle)

            pfd_e[i, k] = scan_threshold(grid, changes, lambda c: c[1] >= 1, change, refinements)
            ad_e[i, k] = scan_threshold(grid, changes, lambda c: abs(c[0]) > ad_pp, change, refinements)
    return dict(pfd_e=pfd_e, ad_e=ad_e, labels=[m["label"] for m in missions()],
                anomalies_deg=np.array(anomalies_deg), high=high)


def rule_coefficients(tension):
    """(C, S, t_f) of the first-order rule g(ν₀) = C cos ν₀ + S sin ν₀ (module docstring), in closed form.

    With A = 1 + T̃₀, c = cos t_f = T̃₀/A, s = sin t_f = √(1 + 2T̃₀)/A and u = t − t_f ∈ [−t_f, 0], z₀ = A cos u − T̃₀:
    J_s = ∫ sin u z₀² du = −A²(1 − c³)/3 + AT̃₀(1 − c²) − T̃₀²(1 − c),
    J_c = ∫ cos u z₀² du = A²(s − s³/3) − AT̃₀(t_f + sc) + T̃₀² s, and sin t = c sin u + s cos u,
    cos t = c cos u − s sin u give C = c + c J_s + s J_c, S = −s + c J_c − s J_s.
    """
    a = 1.0 + tension
    c, s = tension / a, math.sqrt(1.0 + 2.0 * tension) / a
    t_f = math.atan2(s, c)
    j_s = -a * a * (1.0 - c**3) / 3.0 + a * tension * (1.0 - c * c) - tension * tension * (1.0 - c)
    j_c = a * a * (s - s**3 / 3.0) - a * tension * (t_f + s * c) + tension * tension * s
    return c + c * j_s + s * j_c, -s + c * j_c - s * j_s, t_f


def rule_shift(tension, eccentricity, anomaly_deg):
    """The first-order relative shift of the full-deployment speed, (3e/2) g(ν₀)/(1 + 2T̃₀) (arrays welcome)."""
    big_c, big_s, _ = rule_coefficients(tension)
    nu = np.radians(anomaly_deg)
    return 1.5 * eccentricity * (big_c * np.cos(nu) + big_s * np.sin(nu)) / (1.0 + 2.0 * tension)


def rule_margin(tension):
    """The largest first-order shift over ν₀ per unit e: (3/2) √(C² + S²)/(1 + 2T̃₀), and the ν₀ (°) of the least
    (the best place to release: where g is most negative)."""
    big_c, big_s, _ = rule_coefficients(tension)
    best = math.degrees(math.atan2(-big_s, -big_c)) % 360.0
    return 1.5 * math.hypot(big_c, big_s) / (1.0 + 2.0 * tension), best


def full_speed(tension, eccentricity, anomaly_deg, step_deg=None, rtol_speed=1e-6):
    """The least L̃′₀ that deploys fully: from every IP of the ``step_deg`` grid, or (``step_deg`` None) from the
    orbit-normal IP (θ₀, φ₀) = (0°, 90°) alone; bisection to a relative ``rtol_speed``."""
    orbit = _orbit(eccentricity, anomaly_deg)

    def full(lp0):
        if step_deg is None:
            return trajectory(lp0, tension, 0.0, 90.0, **orbit).outcome == FULL
        result = deployment_map(lp0, tension, step_deg, **orbit)
        return result.full_count == result.count

    rule = math.sqrt(1.0 + 2.0 * tension)
    return least_passing(full, 0.5 * rule, 2.0 * rule, lambda a, b: b - a <= rtol_speed * b)


def rule_study(tensions, eccentricities, anomalies_deg, step_deg, cache=True):
    """The full-deployment speed on the ellipse against the circular rule √(1 + 2T̃₀), measured and predicted.

    Returns
    -------
    dict
        ``grid`` and ``normal`` (tensions, eccentricities, anomalies): the measured least speed for PFD = 100 % on
        the ``step_deg`` grid and for the orbit-normal IP alone, each over the circle's (its own bisection: the
        initial length moves it off √(1 + 2T̃₀) by ~L₀); ``predicted``, the first-order shift
        (:func:`rule_shift`); the axes.
    """
    key = disk_cache.cache_key("eccentric_rule", tensions=np.asarray(tensions, float),
                               eccentricities=np.asarray(eccentricities, float),
                               anomalies_deg=np.asarray(anomalies_deg, float), step_deg=float(step_deg))
    stored = disk_cache.load(key) if cache else None
    if stored is None:
        shape = (len(tensions), len(eccentricities), len(anomalies_deg))
        grid, normal, predicted = np.empty(shape), np.empty(shape), np.empty(shape)
        for i, tension in enumerate(tensions):
            circle = full_speed(tension, 0.0, 0.0)
            for j, e in enumerate(eccentricities):
                for k, nu in enumerate(anomalies_deg):
                    normal[i, j, k] = full_speed(tension, e, nu) / circle - 1.0
                    grid[i, j, k] = full_speed(tension, e, nu, step_deg) / circle - 1.0
                    predicted[i, j, k] = rule_shift(tension, e, nu)
        stored = dict(grid=grid, normal=normal, predicted=predicted)
        if cache:
            disk_cache.store(key, **stored)
    return dict(stored, tensions=np.asarray(tensions, float), eccentricities=np.asarray(eccentricities, float),
                anomalies_deg=np.asarray(anomalies_deg, float))


def rebound_accuracy(step_deg, eccentricities=REBOUND_ECCENTRICITIES, anomalies_deg=REBOUND_ANOMALIES_DEG,
                     length_m=PAPER_LENGTH_M, altitude_m=PAPER_ALTITUDE_M):
    """The linear and the exact-gravity eccentric models against REBOUND at the paper's missions, per orbit.

    For each (e, ν₀) and each distinct Table 1 configuration and placement of its bodies (as chapter 11), over
    the ``step_deg`` IP grid (REBOUND maps cached on disk): the largest per-IP |ΔL̃| of each model against
    REBOUND, the IPs whose outcome differs, and the AD of the three.  ε = L_f/a, a = R_e + ``altitude_m``.

    Returns
    -------
    list of dict
        One row per (e, ν₀, configuration, placement).
    """
    eps = length_m / (EARTH_RADIUS_M + altitude_m)
    rows = []
    for e in eccentricities:
        for nu in anomalies_deg:
            orbit = _orbit(e, nu)
            for mission in missions():
                for placement, fraction in placements(mission["mass_kg"]).items():
                    reference, reference_outcome = full_physics.rebound_map(mission["lp0"], mission["tension"],
                                                                            step_deg, eps, fraction, **orbit)
                    linear = deployment_map(mission["lp0"], mission["tension"], step_deg, **orbit)
                    exact = deployment_map(mission["lp0"], mission["tension"], step_deg, gravity="exact",
                                           length_ratio=eps, mass_fraction=fraction, **orbit)
                    rows.append(dict(
                        eccentricity=e, anomaly_deg=nu, label=mission["label"], placement=placement,
                        mass_fraction=fraction, length_ratio=eps,
                        ad_rebound=100.0 * float(np.mean(reference)), ad_linear=linear.average_deployment,
                        ad_exact=exact.average_deployment,
                        linear_error=float(np.max(np.abs(linear.final_length - reference))),
                        exact_error=float(np.max(np.abs(exact.final_length - reference))),
                        linear_outcome_changes=int(np.count_nonzero(linear.outcome != reference_outcome)),
                        exact_outcome_changes=int(np.count_nonzero(exact.outcome != reference_outcome))))
    return rows


def circle_accuracy(step_deg, length_m=PAPER_LENGTH_M, altitude_m=PAPER_ALTITUDE_M):
    """The same comparison on the circle (chapter 11's, on this chapter's grid): the largest per-IP |ΔL̃| of the
    linear and the exact-gravity model against REBOUND over the missions and placements."""
    eps = length_m / (EARTH_RADIUS_M + altitude_m)
    linear_error, exact_error = 0.0, 0.0
    for mission in missions():
        for fraction in placements(mission["mass_kg"]).values():
            reference, _ = full_physics.rebound_map(mission["lp0"], mission["tension"], step_deg, eps, fraction)
            linear = deployment_map(mission["lp0"], mission["tension"], step_deg)
            exact = deployment_map(mission["lp0"], mission["tension"], step_deg, gravity="exact", length_ratio=eps,
                                   mass_fraction=fraction)
            linear_error = max(linear_error, float(np.max(np.abs(linear.final_length - reference))))
            exact_error = max(exact_error, float(np.max(np.abs(exact.final_length - reference))))
    return dict(linear_error=linear_error, exact_error=exact_error)


def libration(eccentricity, pitch0, pitch_rate0, anomaly0_rad, turns, samples=600, length=0.5):
    """The model's pitch with the payout held fixed against the classical libration equation, over ``turns`` orbits.

    The held-fixed model: the tension is whatever keeps L = ``length``, L′ = 0 in the orbit plane; it acts along
    the tether, so θ″ = e_θ·r″/L with r″ the acceleration of :func:`tetherlib.core.equations.rhs_eccentric`
    without it.  The classical equation: (1 + e cos ν) θ″ − 2e sin ν (1 + θ′) + 3 sin θ cos θ = 0.  Both by
    SciPy (DOP853, rtol 1e-12).  Returns ``anomaly`` (rad), ``model``, ``classical`` (θ, rad).
    """
    from scipy.integrate import solve_ivp

    from tetherlib.core.equations import rhs_eccentric

    def model(nu, y):
        c, s = math.cos(y[0]), math.sin(y[0])
        state = (length * c, length * s, 0.0, -length * s * y[1], length * c * y[1], 0.0)
        d = rhs_eccentric(state, math.cos(nu), math.sin(nu), 0.0, 0.0, eccentricity)
        return [y[1], (-s * d[3] + c * d[4]) / length]

    def classical(nu, y):
        return [y[1], (2.0 * eccentricity * math.sin(nu) * (1.0 + y[1]) - 3.0 * math.sin(y[0]) * math.cos(y[0]))
                / (1.0 + eccentricity * math.cos(nu))]

    span = (anomaly0_rad, anomaly0_rad + 2.0 * math.pi * turns)
    grid = np.linspace(*span, samples)
    runs = [solve_ivp(f, span, [pitch0, pitch_rate0], t_eval=grid, method="DOP853", rtol=1e-12, atol=1e-14)
            for f in (model, classical)]
    return dict(anomaly=grid, model=runs[0].y[0], classical=runs[1].y[0])
