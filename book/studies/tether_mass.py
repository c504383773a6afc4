"""How far the massless rod holds: the paper's missions with a tether of mass (chapter 13).

The straight massive tether is the library's (``tether_mass_ratio`` μ = ρL_f/m̄,
:func:`tetherlib.core.equations.rhs_massive`); the independent check is the elastic lumped-mass
tether of :mod:`studies.elastic_tether`.  Everything here is a generator of the chapter's
numbers; the chapter only calls and shows.

Bodies: the paper gives m̄ and M = 70 kg; for unequal bodies the heavier one is taken as the
deployer A (a SEDS-like deployer on the larger spacecraft), :func:`deployer_fraction`.
"""

import math

import numpy as np

from tetherlib import cache as disk_cache
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import FULL
from tetherlib.integration import integrate_reduced
from tetherlib.maps import deployment_map
from tetherlib.options import Options
from . import elastic_tether
from .full_physics import AD_THRESHOLD_PP, PAPER_ALTITUDE_M, PAPER_LENGTH_M, paper_body_masses, paper_missions
from .settings import least_passing, scan_threshold

MASS_LADDER = (0.0, 0.01, 0.03, 0.1, 0.3)
"""μ values of the chapter's maps: 0, 1 %, 3 %, 10 %, 30 % of m̄."""


def deployer_fraction(mass_kg):
    """f = m_A/(m_A + m_B) with the heavier of the paper's two bodies (M = 70 kg, m̄ = ``mass_kg``) deploying."""
    light, heavy = paper_body_masses(mass_kg)
    return heavy / (light + heavy)


def missions():
    """The distinct Table 1 configurations with their (L̃′₀, T̃₀) and deployer fraction f."""
    rows = []
    for configuration in paper_missions():
        lp0, tension = configuration.nondimensional
        rows.append(dict(configuration=configuration, label=configuration.figure, lp0=lp0, tension=tension,
                         mass_fraction=deployer_fraction(configuration.mass_kg), mass_kg=configuration.mass_kg))
    return rows


def mass_maps(mission, step_deg, masses=MASS_LADDER):
    """The mission's deployment maps, one per μ of ``masses``."""
    return [deployment_map(mission["lp0"], mission["tension"], step_deg, tether_mass_ratio=mu,
                           mass_fraction=mission["mass_fraction"] if mu else None) for mu in masses]


def _change(mission, mu, step_deg, plain):
    heavy = deployment_map(mission["lp0"], mission["tension"], step_deg, tether_mass_ratio=mu,
                           mass_fraction=mission["mass_fraction"])
    return (heavy.average_deployment - plain.average_deployment,
            int(np.count_nonzero(heavy.outcome != plain.outcome)))


def mass_thresholds(step_deg, refinements=6, low=1e-4, high=1.0, scan=13):
    """Per mission, the smallest μ at which AD moves by :data:`AD_THRESHOLD_PP` and at which some IP changes outcome.

    Scan ``scan`` log-spaced μ in [low, high], then bisect (in log μ) the first bracket ``refinements``
    times.  NaN where the change does not happen below ``high``.  Returns a list of dicts with ``ad_mu``,
    ``pfd_mu``, the tether masses they mean (kg, on the mission's m̄) and the AD change per unit μ at the
    smallest μ of the scan (its first-order slope, pp).
    """
    grid = np.geomspace(low, high, scan)
    rows = []
    for mission in missions():
        plain = deployment_map(mission["lp0"], mission["tension"], step_deg)
        changes = [_change(mission, mu, step_deg, plain) for mu in grid]
        found = {}
        for name, crossed in (("ad_mu", lambda c: abs(c[0]) >= AD_THRESHOLD_PP), ("pfd_mu", lambda c: c[1] >= 1)):
            found[name] = scan_threshold(grid, changes, crossed,
                                         lambda mu: _change(mission, mu, step_deg, plain), refinements)
        rows.append(dict(label=mission["label"], mass_kg=mission["mass_kg"], **found,
                         ad_kg=found["ad_mu"] * mission["mass_kg"], pfd_kg=found["pfd_mu"] * mission["mass_kg"],
                         ad_slope=changes[0][0] / grid[0]))
    return rows


def arrival_speed_map(mission, step_deg, tether_mass_ratio=0.0):
    """L̃′ at full deployment per IP (NaN where the run stops), rows θ₀, columns φ₀."""
    mu = float(tether_mass_ratio)
    options = Options(rtol=1e-10, atol=1e-12, initial_length=INITIAL_LENGTH, max_steps=100_000, step_deg=step_deg,
                      tether_mass_ratio=mu, mass_fraction=mission["mass_fraction"] if mu else None)
    reduced = options.reduced_grid()
    run = integrate_reduced(np.array([mission["lp0"]]), np.array([mission["tension"]]), reduced, options)
    state = run.end_state[0]
    rate = np.einsum("ij,ij->i", state[:, :3], state[:, 3:]) / np.linalg.norm(state[:, :3], axis=1)
    rate = np.where(run.outcome[0] == FULL, rate, np.nan)
    return rate[reduced.source]


def speed_for_full_deployment(tension, tether_mass_ratio, mass_fraction=0.5, step_deg=15.0, low=0.2, high=20.0,
                              xtol=1e-4):
    """The least L̃′₀ with PFD = 100 % on the IP grid (bisection; PFD grows with L̃′₀)."""
    def full(lp0):
        result = deployment_map(lp0, tension, step_deg, 1e-9, 1e-11, tether_mass_ratio=tether_mass_ratio,
                                mass_fraction=mass_fraction if tether_mass_ratio else None)
        return result.full_count == result.count

    while not full(high):
        high *= 2.0
    return least_passing(full, low, high, lambda a, b: b - a <= xtol * b)


def speed_margin(tensions, masses, mass_fraction=0.5, step_deg=15.0):
    """Required L̃′₀ for PFD = 100 % at each T̃₀ × μ, and its relative growth per unit μ (least squares).

    Returns ``speed`` (n_tension, n_mass), ``relative`` (speed / speed at μ = 0 − 1) and ``per_mu``
    (the fitted slope of ``relative`` against μ, one per T̃₀, over μ ≤ 0.1).
    """
    masses = np.asarray(masses, dtype=float)
    key = disk_cache.cache_key("speed_margin", tensions=np.asarray(tensions, float), masses=masses,
                               mass_fraction=float(mass_fraction), step_deg=float(step_deg))
    stored = disk_cache.load(key)
    if stored is None:
        speed = np.array([[speed_for_full_deployment(t, mu, mass_fraction, step_deg) for mu in masses]
                          for t in tensions])
        stored = dict(speed=speed)
        disk_cache.store(key, **stored)
    speed = stored["speed"]
    relative = speed / speed[:, :1] - 1.0
    small = masses <= 0.1 + 1e-12
    per_mu = np.array([np.polyfit(masses[small], row[small], 1)[0] for row in relative])
    return dict(speed=speed, relative=relative, per_mu=per_mu, masses=masses, tensions=np.asarray(tensions))


def stated_line(mission, diameter_m):
    """(μ, κ) of the chapter's Dyneema-class line of ``diameter_m`` on the mission (h, L_f of Table 1)."""
    return elastic_tether.nondimensional_line(diameter_m, PAPER_ALTITUDE_M, PAPER_LENGTH_M, mission["mass_kg"])


def lumped_check(mission, step_deg, segments, stiffness, tether_mass_ratio):
    """Per-IP final length of the elastic lumped-mass tether (N = ``segments``) against the straight massive one.

    Returns ``straight`` (the map), ``elastic`` (the lumped-mass map), ``max_error`` (largest per-IP
    |ΔL̃|) and ``outcome_changes`` (IPs stopping in one model and deploying fully in the other).
    """
    elastic = elastic_tether.elastic_map(mission["lp0"], mission["tension"], step_deg, tether_mass=tether_mass_ratio,
                                         stiffness=stiffness, segments=segments, mass_fraction=mission["mass_fraction"])
    straight = deployment_map(mission["lp0"], mission["tension"], step_deg, 1e-10, 1e-12,
                              tether_mass_ratio=tether_mass_ratio, mass_fraction=mission["mass_fraction"])
    return dict(elastic=elastic, straight=straight,
                max_error=float(np.max(np.abs(elastic["final_length"] - straight.final_length))),
                outcome_changes=int(np.count_nonzero(elastic["outcome"] != straight.outcome)))


def convergence(mission, ips, segment_ladder, stiffness_ladder, tether_mass_ratio, stiffness, segments):
    """The elastic model's final lengths at a few stopping IPs as N grows (at ``stiffness``) and as κ grows
    (at ``segments``), against the straight massive model; cached.

    Returns ``straight`` (per IP), ``by_segments`` (n_N, n_ip), ``by_stiffness`` (n_κ, n_ip), the observed
    order in N (from the last three N, Richardson) and the error's slope in κ.
    """
    ips = [tuple(map(float, ip)) for ip in ips]
    key = disk_cache.cache_key("elastic_convergence", lp0=mission["lp0"], tension=mission["tension"], ips=ips,
                               segment_ladder=list(segment_ladder), stiffness_ladder=list(stiffness_ladder),
                               mu=float(tether_mass_ratio), stiffness=float(stiffness), segments=int(segments),
                               f=mission["mass_fraction"], create_at=elastic_tether.CREATE_AT,
                               model=elastic_tether.MODEL_REVISION)
    stored = disk_cache.load(key)
    if stored is None:
        options = dict(tether_mass=tether_mass_ratio, mass_fraction=mission["mass_fraction"])
        ladder = [(n, stiffness) for n in segment_ladder] + [(segments, kappa) for kappa in stiffness_ladder]
        jobs = [(mission["lp0"], mission["tension"], p, r, dict(options, segments=n, stiffness=kappa))
                for n, kappa in ladder for p, r in ips]
        finals = np.array([run["final_length"] for run in elastic_tether._run_all(jobs)]).reshape(len(ladder), len(ips))
        straight = [elastic_tether.straight_final_length(mission["lp0"], mission["tension"], p, r,
                                                         tether_mass=tether_mass_ratio,
                                                         mass_fraction=mission["mass_fraction"])[0] for p, r in ips]
        stored = dict(straight=np.array(straight), by_segments=finals[:len(segment_ladder)],
                      by_stiffness=finals[len(segment_ladder):])
        disk_cache.store(key, **stored)
    by_n = stored["by_segments"]
    d1, d2 = np.abs(by_n[-3] - by_n[-2]), np.abs(by_n[-2] - by_n[-1])
    ratio = segment_ladder[-1] / segment_ladder[-2]
    order = np.log(d1 / d2) / math.log(ratio)
    stiffness_error = np.max(np.abs(stored["by_stiffness"] - stored["straight"]), axis=1)
    slope = float(np.polyfit(np.log(stiffness_ladder), np.log(stiffness_error), 1)[0])
    return dict(straight=stored["straight"], by_segments=by_n, by_stiffness=stored["by_stiffness"],
                order=order, stiffness_slope=slope, segment_ladder=np.asarray(segment_ladder),
                stiffness_ladder=np.asarray(stiffness_ladder))


def impact(mission, diameter_m, pitch_deg=0.0, roll_deg=0.0, segments=8, window=0.4, samples=800):
    """The end stop of one fully deploying IP with the stated line: tension and separation after it; cached.

    Returns the :func:`~studies.elastic_tether.deploy_elastic` result plus ``law`` (L̃′_arrival
    √(κ m̄), m̄ = 1), ``restitution`` (rebound speed over arrival speed, from the separation when the
    tether first goes slack), the line's ``tether_mass`` and ``stiffness``.
    """
    mu, kappa = stated_line(mission, diameter_m)
    key = disk_cache.cache_key("elastic_impact", lp0=mission["lp0"], tension=mission["tension"], mu=mu,
                               kappa=kappa, f=mission["mass_fraction"], pitch=float(pitch_deg), roll=float(roll_deg),
                               segments=int(segments), window=float(window), samples=int(samples),
                               model=elastic_tether.MODEL_REVISION)
    stored = disk_cache.load(key)
    if stored is None:
        run = elastic_tether.deploy_elastic(mission["lp0"], mission["tension"], pitch_deg, roll_deg,
                                            tether_mass=mu, stiffness=kappa, segments=segments,
                                            mass_fraction=mission["mass_fraction"], after_full=window,
                                            samples=samples)
        stored = {name: np.asarray(run[name]) for name in ("time", "separation", "tension", "peak_tension",
                                                           "arrival_speed", "final_time", "exit_tension")}
        disk_cache.store(key, **stored)
    result = {name: (value.item() if value.ndim == 0 else value) for name, value in stored.items()}
    peak = int(np.argmax(result["tension"]))
    slack = peak + int(np.argmax(result["tension"][peak:] <= 0.0))
    rate = np.gradient(result["separation"], result["time"])
    result.update(law=result["arrival_speed"] * math.sqrt(kappa), tether_mass=mu, stiffness=kappa,
                  restitution=float(-rate[slack] / result["arrival_speed"]) if slack > peak else math.nan)
    return result


def peak_tension_map(mission, diameter_m, step_deg, segments=8):
    """Elastic peak tension over the IP grid (NaN where the run stops) with the stated line, and the law's."""
    mu, kappa = stated_line(mission, diameter_m)
    elastic = elastic_tether.elastic_map(mission["lp0"], mission["tension"], step_deg, tether_mass=mu,
                                         stiffness=kappa, segments=segments, mass_fraction=mission["mass_fraction"],
                                         after_full=0.02)
    return dict(peak=elastic["peak_tension"], law=elastic["arrival_speed"] * math.sqrt(kappa),
                arrival=elastic["arrival_speed"], tether_mass=mu, stiffness=kappa)


def tension_unit_n(mission):
    """N per unit of nondimensional tension on the mission: m̄ L_f Ω²."""
    from tetherlib.parameters import orbital_rate

    return mission["mass_kg"] * PAPER_LENGTH_M * orbital_rate(PAPER_ALTITUDE_M) ** 2


def speed_unit_mps():
    """m/s per unit of nondimensional speed on the paper's missions: Ω L_f."""
    from tetherlib.parameters import orbital_rate

    return orbital_rate(PAPER_ALTITUDE_M) * PAPER_LENGTH_M
