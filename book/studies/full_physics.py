"""How far the two-number model holds: exact gravity, and an independent check with REBOUND.

The paper's model (Hill's linearised gravity about the circular orbit of the centre of mass)
makes deployment a function of (L̃′₀, T̃₀) alone.  With each end body in inverse-square gravity
two more numbers enter, ε = L_f/(R_e + h) and the mass fraction f = m_A/(m_A + m_B) of the body
A at the +e end (the end the attitude vector points to; with θ₀, φ₀ ∈ [−90°, 90°] it is the
upper body).  The library's ``gravity="exact"`` model keeps the centre of mass on its circular
orbit; :func:`rebound_deploy` keeps nothing fixed: the Earth as a point mass and the two end
bodies as particles in inertial space, integrated by REBOUND's IAS15 with the constant tension
as an additional force along their separation, the run ended at the same two events.  The centre
of mass may start on an ellipse (``eccentricity``, ``true_anomaly_deg``: chapter 14), which the
library's eccentric models keep it on and REBOUND does not.

The first-order term: expanding the end bodies' gravity about the centre of mass one order
beyond Hill's, the relative acceleration gains (:func:`tetherlib.core.equations.first_order_gravity`)

    δr″ = ε (1 − 2f) [3 x r − ½ (15 x² − 3 |r|²) x̂],        1 − 2f = (m_B − m_A)/M,

the gradient of the P₂ (quadrupole-type) part of the tidal potential, quadratic in r.  So at
first order one number enters, the product ε (m_B − m_A)/M; for equal bodies it vanishes and
the error is of order ε².  :func:`first_order_sensitivity` integrates the linear model with
c times the bracket (scipy ``solve_ivp``, its own event handling) and differentiates in c,
which predicts the error ≈ c · ∂L̃/∂c.

REBOUND is imported here only (studies may depend on it; the library does not).
"""

import math
import os

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from tetherlib import cache as disk_cache
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import FULL, STOPPED
from tetherlib._validation import check_pair
from tetherlib.maps import deploy_attitudes, deployment_map
from tetherlib.options import Options
from tetherlib.parameters import effective_mass
from tetherlib.parameters import length_ratio as length_ratio_of  # ε = L_f/(R_e + h)
from .settings import log_bisect, scan_threshold

CHECKPOINT = 0.05
"""Spacing in t̃ of the checkpoints at which the REBOUND run looks for the events."""
IAS15_EPSILON = 1e-9
"""IAS15's accuracy parameter (REBOUND's default)."""


FORCES = ("compiled", "python")
"""How the tether force reaches REBOUND: a compiled C function (:mod:`.rebound_force`, the default) or the
Python callback it replaces (the same arithmetic; kept to check the compiled one)."""


def _rebound_simulation(time, bodies, radius, tension, mass_fraction, force="compiled"):
    """A REBOUND simulation at ``time`` with the Earth at the origin and the two end bodies ``bodies``.

    Units: lengths in L_f, time in 1/Ω (1/n, n the mean motion, on an ellipse), G = 1, so the Earth's mass
    is μ = R³ (``radius`` R = 1/ε: the orbit's radius, or its semi-major axis a).
    The tension acts on A (index 1) towards B and on B (index 2) towards A, per unit mass
    T̃ m̄/m_A = T̃ (1 − f) and T̃ m̄/m_B = T̃ f.  IAS15 is REBOUND's default integrator.  The
    particles go in through ``reb_simulation_add`` directly (what ``sim.add`` ends in, without its
    keyword parsing: this is called ten times per deployment).
    """
    import ctypes

    import rebound
    from rebound import clibrebound

    sim = rebound.Simulation()
    sim.G = 1.0
    for mass, body in ((radius**3, (0.0,) * 6), (0.0, bodies[0]), (0.0, bodies[1])):
        particle = rebound.Particle.__new__(rebound.Particle)  # zeroed, without Particle.__init__'s parsing
        particle.m = mass
        particle.x, particle.y, particle.z, particle.vx, particle.vy, particle.vz = body
        clibrebound.reb_simulation_add(ctypes.byref(sim), particle)
    sim.N_active = 1
    sim.t = time
    sim.exact_finish_time = 1
    sim.force_is_velocity_dependent = 0
    pull_a, pull_b = tension * (1.0 - mass_fraction), tension * mass_fraction
    if force == "compiled":
        from .rebound_force import attach

        attach(sim, pull_a, pull_b)
        return sim

    def tether(_):
        a, b = sim.particles[1], sim.particles[2]
        dx, dy, dz = a.x - b.x, a.y - b.y, a.z - b.z
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / length, dy / length, dz / length
        a.ax -= pull_a * ux
        a.ay -= pull_a * uy
        a.az -= pull_a * uz
        b.ax += pull_b * ux
        b.ay += pull_b * uy
        b.az += pull_b * uz

    sim.additional_forces = tether
    return sim


def _advance(sim, time):
    """``sim.integrate(time)`` (exact finish time, set once at creation) without its per-call Python work."""
    import ctypes

    from rebound import clibrebound

    status = clibrebound.reb_simulation_integrate(ctypes.byref(sim), ctypes.c_double(time))
    if status not in (0, 5):
        sim.integrate(time)  # raises REBOUND's own exception for this status


def _bodies(sim):
    particles = sim._particles
    return [(p.x, p.y, p.z, p.vx, p.vy, p.vz) for p in (particles[1], particles[2])]


def _relative(bodies):
    """r, r′ = state of A − state of B (six floats)."""
    a, b = bodies
    return tuple(a[k] - b[k] for k in range(6))


def _rate_slope(bodies, radius, tension):
    """d(r·r′)/dt = |r′|² + r·r″ for inertial end-body states (gravity of μ = R³ plus the tension)."""
    r = _relative(bodies)
    mu = radius**3
    acceleration = [0.0, 0.0, 0.0]
    for sign, body in ((1.0, bodies[0]), (-1.0, bodies[1])):
        scale = -sign * mu / math.hypot(body[0], body[1], body[2]) ** 3
        for k in range(3):
            acceleration[k] += scale * body[k]
    length = math.hypot(r[0], r[1], r[2])
    return sum(r[3 + k] * r[3 + k] + r[k] * (acceleration[k] - tension * r[k] / length) for k in range(3))


def rebound_deploy(lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, *,
                   initial_length=INITIAL_LENGTH, max_time=200.0, checkpoint=CHECKPOINT, xtol=1e-13,
                   force="compiled", eccentricity=0.0, true_anomaly_deg=0.0):
    """One deployment integrated by REBOUND (IAS15) in inertial space, to the first terminal event.

    At t = 0 the rotating orbital frame and the inertial frame coincide; the centre of mass is at
    R x̂ on a circular orbit of speed R (Ω = 1); body A at R x̂ + (1 − f) r, B at R x̂ − f r, with
    r = L̃(0) e(θ₀, φ₀), r′ = L̃′₀ e at rest in the rotating frame (inertial velocity adds ẑ × p).
    On an ellipse (``eccentricity`` e > 0, the release at true anomaly ν₀ = ``true_anomaly_deg``) the
    centre of mass starts at R₀ = p/(1 + e cos ν₀) (p = a(1 − e²), a = 1/ε: ``length_ratio`` is L_f/a)
    with the velocity √(μ/p) (e sin ν₀, 1 + e cos ν₀, 0), the frame turning at ν̇₀ = √(μp)/R₀², time in
    units of the mean motion; from there nothing but gravity and the tether acts.
    The events are those of :func:`tetherlib.core.stepper.deploy` — |r|·d|r|/dt = r·r′ crossing 0
    (stopped) or |r| = 1 (full) — both invariant under the frame's rotation.  They are bracketed
    between checkpoints ``checkpoint`` apart (a dip of r·r′ below 0 between two checkpoints is
    caught where its slope turns from − to +), and located by Brent's method on fresh REBOUND runs
    from the left checkpoint, to ``xtol`` in t̃.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ and T̃₀ (Eq. 7).
    pitch_deg, roll_deg : float
        Initial position θ₀, φ₀ in degrees.
    length_ratio, mass_fraction : float
        ε = L_f/(R_e + h) in (0, 0.5) (L_f/a on an ellipse, below (1 − e)/2) and m_A/(m_A + m_B) in (0, 1).
    eccentricity, true_anomaly_deg : float
        The centre of mass's orbit and where on it the release is, as for :func:`tetherlib.deployment_map`.
    force : {"compiled", "python"}
        The tether force as a compiled C function (:mod:`studies.rebound_force`, fast) or as a
        Python callback (the same arithmetic, much slower: kept to check the compiled one).

    Returns
    -------
    final_length : float
        L̃ at the event (1 for full deployment; NaN if no event before ``max_time``).
    outcome : int
        :data:`~tetherlib.core.stepper.STOPPED` or ``FULL`` (``FAILED`` if no event).
    final_time : float
        t̃ at the event.
    """
    lp0, tension, length_ratio, mass_fraction, orbit = _checked(lp0, tension, length_ratio, mass_fraction, force,
                                                                eccentricity, true_anomaly_deg)
    return _deploy(lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, initial_length=initial_length,
                   max_time=max_time, checkpoint=checkpoint, xtol=xtol, force=force, **orbit)


def _checked(lp0, tension, length_ratio, mass_fraction, force, eccentricity=0.0, true_anomaly_deg=0.0):
    lp0, tension = check_pair(lp0, tension)
    model = Options(gravity="exact", length_ratio=length_ratio, mass_fraction=mass_fraction, step_deg=None,
                    eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg)
    length_ratio, mass_fraction = model.length_ratio, model.mass_fraction
    if force not in FORCES:
        raise ValueError(f"force must be one of {', '.join(FORCES)}, got {force!r}")
    orbit = dict(eccentricity=model.eccentricity, true_anomaly_deg=model.true_anomaly_deg) if model.eccentric else {}
    return lp0, tension, length_ratio, mass_fraction, orbit


def _centre_of_mass(radius, eccentricity, true_anomaly_deg):
    """(position, velocity, frame rate) of the centre of mass at the release: on the circle of radius R = a at
    speed R and rate 1, or on the ellipse of semi-major axis a = ``radius`` (μ = a³, mean motion 1) at ν₀."""
    if not eccentricity:
        return (radius, 0.0, 0.0), (0.0, radius, 0.0), 1.0
    anomaly = math.radians(true_anomaly_deg)
    semi_latus = radius * (1.0 - eccentricity) * (1.0 + eccentricity)
    k = 1.0 + eccentricity * math.cos(anomaly)
    distance = semi_latus / k
    speed = math.sqrt(radius**3 / semi_latus)  # √(μ/p)
    angular_momentum = math.sqrt(radius**3 * semi_latus)
    return ((distance, 0.0, 0.0), (speed * eccentricity * math.sin(anomaly), speed * k, 0.0),
            angular_momentum / (distance * distance))


def _deploy(lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, *, initial_length=INITIAL_LENGTH,
            max_time=200.0, checkpoint=CHECKPOINT, xtol=1e-13, force="compiled", eccentricity=0.0,
            true_anomaly_deg=0.0):
    """:func:`rebound_deploy` on inputs already checked."""
    radius = 1.0 / length_ratio
    pitch, roll = math.radians(pitch_deg), math.radians(roll_deg)
    e = (math.cos(pitch) * math.cos(roll), math.sin(pitch) * math.cos(roll), math.sin(roll))
    r, v = [initial_length * c for c in e], [lp0 * c for c in e]
    centre, centre_velocity, rate = _centre_of_mass(radius, eccentricity, true_anomaly_deg)
    spin = (-rate * r[1], rate * r[0], 0.0)  # ν̇₀ ẑ × r
    bodies = []
    for share in (1.0 - mass_fraction, -mass_fraction):
        p = tuple(centre[k] + share * r[k] for k in range(3))
        velocity = tuple(base + share * (v[k] + spin[k]) for k, base in enumerate(centre_velocity))
        bodies.append(p + velocity)

    found = {}  # states on fresh runs from the current left checkpoint, by time

    def state_at(left_time, left_bodies, time):
        if time == left_time:
            return left_bodies
        if (left_time, time) not in found:
            sim = _rebound_simulation(left_time, left_bodies, radius, tension, mass_fraction, force)
            _advance(sim, time)
            found[left_time, time] = _bodies(sim)
        return found[left_time, time]

    def rate(b):
        rel = _relative(b)
        return rel[0] * rel[3] + rel[1] * rel[4] + rel[2] * rel[5]

    def excess(b):
        rel = _relative(b)
        return math.hypot(rel[0], rel[1], rel[2]) - 1.0

    sim = _rebound_simulation(0.0, bodies, radius, tension, mass_fraction, force)
    left_time, left_bodies = 0.0, bodies
    left_slope = _rate_slope(bodies, radius, tension)
    steps = int(math.ceil(max_time / checkpoint))
    for k in range(1, steps + 1):
        time = k * checkpoint
        _advance(sim, time)
        now = _bodies(sim)
        rate_now, excess_now = rate(now), excess(now)
        slope_now = _rate_slope(now, radius, tension)
        stop_end = None
        if rate_now <= 0.0:
            stop_end = time
        elif excess_now < 0.0 and left_slope < 0.0 < slope_now:  # a dip that may cross 0 and recover
            lowest = minimize_scalar(lambda t: rate(state_at(left_time, left_bodies, t)),
                                     bounds=(left_time, time), method="bounded", options={"xatol": xtol})
            if lowest.fun <= 0.0:
                stop_end = lowest.x
        if stop_end is not None:
            stop = brentq(lambda t: rate(state_at(left_time, left_bodies, t)), left_time, stop_end, xtol=xtol)
            at_stop = state_at(left_time, left_bodies, stop)
            if excess(at_stop) < 0.0:
                return math.hypot(*_relative(at_stop)[:3]), STOPPED, stop
            full_end = stop
        elif excess_now >= 0.0:
            full_end = time
        else:
            left_time, left_bodies, left_slope = time, now, slope_now
            continue
        full = brentq(lambda t: excess(state_at(left_time, left_bodies, t)), left_time, full_end, xtol=xtol)
        return 1.0, FULL, full
    from tetherlib.core.stepper import FAILED

    return math.nan, FAILED, max_time


_POOL = None


def _rebound_many(args):
    lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, options = args
    options = dict(options)
    lp0, tension, length_ratio, mass_fraction, orbit = _checked(
        lp0, tension, length_ratio, mass_fraction, options.get("force", "compiled"),
        options.pop("eccentricity", 0.0), options.pop("true_anomaly_deg", 0.0))
    return [_deploy(lp0, tension, p, r, length_ratio, mass_fraction, **options, **orbit)
            for p, r in zip(pitch_deg, roll_deg)]


def _pool():
    """Worker processes for REBOUND maps (spawned: the parent's numba threads are never forked)."""
    global _POOL
    if _POOL is None:
        import atexit
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        _POOL = ProcessPoolExecutor(max_workers=os.cpu_count() or 1,
                                    mp_context=multiprocessing.get_context("spawn"))
        atexit.register(_POOL.shutdown)
    return _POOL


def rebound_attitudes(lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, **options):
    """:func:`rebound_deploy` for each IP of two equal-length arrays: (final_length, outcome, final_time).

    Each IP is one independent REBOUND run; more than a few go to worker processes, one per core.
    """
    global _POOL
    pitch_deg, roll_deg = np.atleast_1d(pitch_deg), np.atleast_1d(roll_deg)
    workers = os.cpu_count() or 1
    runs = None
    if workers > 1 and pitch_deg.size >= 32 and _POOL is not False:
        from concurrent.futures.process import BrokenProcessPool

        parts = np.array_split(np.arange(pitch_deg.size), 4 * workers)
        jobs = [(lp0, tension, pitch_deg[i], roll_deg[i], length_ratio, mass_fraction, options) for i in parts]
        try:
            runs = [run for chunk in _pool().map(_rebound_many, jobs) for run in chunk]
        except BrokenProcessPool:
            # Spawned workers re-import the main script; one without an ``if __name__ == "__main__":``
            # guard cannot start them.  Run in this process from now on.
            _POOL = False
    if runs is None:
        runs = _rebound_many((lp0, tension, pitch_deg, roll_deg, length_ratio, mass_fraction, options))
    final_length, outcome, final_time = (np.array(column) for column in zip(*runs))
    return final_length, outcome.astype(np.int8), final_time


def rebound_map(lp0, tension, step_deg, length_ratio, mass_fraction, cache=True, eccentricity=0.0,
                true_anomaly_deg=0.0):
    """REBOUND's final length over the IP grid (rows θ₀, columns φ₀), filled by the symmetries that hold.

    The φ₀ → −φ₀ mirror holds in full gravity (on an ellipse too); θ₀ = −90° ≡ +90° only for equal bodies.
    Cached on disk (:mod:`tetherlib.cache`; the orbit in the key only when eccentric).  Returns (final_length,
    outcome), each of the grid's shape.
    """
    from tetherlib.core.grid import reduce_grid
    from tetherlib.maps import attitude_grid
    from tetherlib.options import fold_holds

    angles = attitude_grid(step_deg)
    key = disk_cache.cache_key("rebound_map", lp0=float(lp0), tension=float(tension), step_deg=float(step_deg),
                               length_ratio=float(length_ratio), mass_fraction=float(mass_fraction),
                               checkpoint=CHECKPOINT, **_orbit_key(eccentricity, true_anomaly_deg))
    stored = disk_cache.load(key) if cache else None
    if stored is None:
        reduced = reduce_grid(angles, angles, fold=fold_holds(length_ratio, mass_fraction))
        orbit = dict(eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg) if eccentricity else {}
        final_length, outcome, _ = rebound_attitudes(lp0, tension, reduced.task_pitch_deg, reduced.task_roll_deg,
                                                     length_ratio, mass_fraction, **orbit)
        stored = dict(final_length=final_length[reduced.source], outcome=outcome[reduced.source])
        if cache:
            disk_cache.store(key, **stored)
    return stored["final_length"], stored["outcome"]


def _orbit_key(eccentricity, true_anomaly_deg):
    """The orbit's part of a cache key: nothing on the circle (the keys made before the ellipse stay valid)."""
    if not eccentricity:
        return {}
    return dict(eccentricity=float(eccentricity), true_anomaly_deg=float(true_anomaly_deg))


def fit_slope(x, y):
    """Slope of the least-squares line through (log x, log y)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def error_scaling(lp0, tension, pitch_deg, roll_deg, lengths_m, altitude_m, mass_fractions, rtol=1e-12,
                  atol=1e-14):
    """Largest per-IP |L̃_final − L̃_final(REBOUND)| of each library model, tether by tether.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀, T̃₀, held fixed (the paper's claim is that they alone decide the deployment).
    pitch_deg, roll_deg : array_like
        The IPs compared (pick ones whose runs stop: a full deployment's final length is 1 in every model).
    lengths_m, altitude_m : array_like, float
        Tether lengths L_f and the altitude h giving ε = L_f/(R_e + h).
    mass_fractions : array_like
        m_A/(m_A + m_B) values.

    Returns
    -------
    dict
        ``length_ratio`` (n_lengths,), ``linear_error`` and ``exact_error`` (n_fractions, n_lengths),
        and ``slope_linear``, ``slope_exact`` (n_fractions,): log-log slopes against ε.
    """
    pitch_deg, roll_deg = np.atleast_1d(pitch_deg).astype(float), np.atleast_1d(roll_deg).astype(float)
    epsilon = np.array([length_ratio_of(altitude_m, length) for length in np.atleast_1d(lengths_m)])
    fractions = np.atleast_1d(mass_fractions).astype(float)
    linear, _ = deploy_attitudes(lp0, tension, pitch_deg, roll_deg, rtol, atol)
    linear_error = np.empty((fractions.size, epsilon.size))
    exact_error = np.empty_like(linear_error)
    for i, fraction in enumerate(fractions):
        for j, eps in enumerate(epsilon):
            reference, _, _ = rebound_attitudes(lp0, tension, pitch_deg, roll_deg, eps, fraction)
            exact, _ = deploy_attitudes(lp0, tension, pitch_deg, roll_deg, rtol, atol, gravity="exact",
                                        length_ratio=eps, mass_fraction=fraction)
            linear_error[i, j] = np.max(np.abs(linear - reference))
            exact_error[i, j] = np.max(np.abs(exact - reference))
    return dict(length_ratio=epsilon, mass_fraction=fractions, linear_error=linear_error, exact_error=exact_error,
                slope_linear=np.array([fit_slope(epsilon, row) for row in linear_error]),
                slope_exact=np.array([fit_slope(epsilon, row) for row in exact_error]))


def paper_body_masses(mass_kg, total_kg=None):
    """(lighter, heavier) end-body masses with effective mass m̄ = ``mass_kg`` and total M (paper: 70 kg).

    m_A m_B/M = m̄ and m_A + m_B = M give m = M/2 ∓ √(M²/4 − m̄ M).
    """
    from tetherlib.core.constants import TOTAL_MASS_PAPER_KG

    total = TOTAL_MASS_PAPER_KG if total_kg is None else float(total_kg)
    root = math.sqrt(max(total * total / 4.0 - mass_kg * total, 0.0))
    light, heavy = total / 2.0 - root, total / 2.0 + root
    if not math.isclose(effective_mass(light, heavy), mass_kg, rel_tol=1e-9):
        raise ValueError(f"mass_kg must be at most total_kg/4 = {total / 4:g}, got {mass_kg!r}")
    return light, heavy


def placements(mass_kg):
    """The mass fractions f = m_A/M of the two placements: heavy body up (A, the upper end) and down.

    Equal bodies have one placement, f = ½.
    """
    light, heavy = paper_body_masses(mass_kg)
    if math.isclose(light, heavy):
        return {"equal bodies": 0.5}
    total = light + heavy
    return {"heavy body up": heavy / total, "heavy body down": light / total}


PAPER_ALTITUDE_M = 1200e3
"""Section IV's altitude (Table 1)."""
PAPER_LENGTH_M = 2850.0
"""Section IV's tether length (Table 1)."""
AD_THRESHOLD_PP = 0.1
"""A tether-length threshold is where AD moves by more than this many percentage points (or PFD by one IP)."""


def paper_missions():
    """The distinct configurations of Table 1 (the paper lists one twice), in the paper's order."""
    from .paper import TABLE_1

    seen, missions = set(), []
    for configuration in TABLE_1:
        key = (configuration.tension_N, configuration.mass_kg, configuration.speed_mps)
        if key not in seen:
            seen.add(key)
            missions.append(configuration)
    return missions


def _maps(lp0, tension, step_deg, eps, fraction):
    linear = deployment_map(lp0, tension, step_deg)
    exact = deployment_map(lp0, tension, step_deg, gravity="exact", length_ratio=eps, mass_fraction=fraction)
    return linear, exact


def mission_accuracy(step_deg=5.0, altitude_m=PAPER_ALTITUDE_M, length_m=PAPER_LENGTH_M):
    """The paper's model, and the exact-gravity model, against REBOUND at the paper's own missions.

    For each distinct Table 1 configuration and each placement of its end bodies (total 70 kg:
    heavy body up or down; one placement for equal bodies), over the IP grid: AD and PFD of the
    three, the largest per-IP |ΔL̃| of each library model against REBOUND, and the IPs whose outcome
    (stopped or full) differs from REBOUND's.

    Returns
    -------
    list of dict
        One row per (configuration, placement).
    """
    eps = length_ratio_of(altitude_m, length_m)
    rows = []
    for configuration in paper_missions():
        lp0, tension = configuration.nondimensional
        for placement, fraction in placements(configuration.mass_kg).items():
            reference, reference_outcome = rebound_map(lp0, tension, step_deg, eps, fraction)
            linear, exact = _maps(lp0, tension, step_deg, eps, fraction)
            count = reference.size
            rows.append(dict(
                label=configuration.label, figure=configuration.figure, placement=placement,
                mass_fraction=fraction, length_ratio=eps,
                ad_linear=linear.average_deployment, ad_exact=exact.average_deployment,
                ad_rebound=100.0 * float(np.mean(reference)),
                pfd_linear=linear.full_deployment, pfd_exact=exact.full_deployment,
                pfd_rebound=100.0 * np.count_nonzero(reference_outcome == FULL) / count,
                linear_error=float(np.max(np.abs(linear.final_length - reference))),
                exact_error=float(np.max(np.abs(exact.final_length - reference))),
                linear_outcome_changes=int(np.count_nonzero(linear.outcome != reference_outcome)),
                exact_outcome_changes=int(np.count_nonzero(exact.outcome != reference_outcome))))
    return rows


def map_change(lp0, tension, step_deg, eps, fraction, linear=None):
    """(ΔAD in pp, number of IPs whose outcome changes) of exact gravity against the paper's model.

    ``linear``: the paper's model's map for (lp0, tension, step_deg), if already computed.
    """
    if linear is None:
        linear = deployment_map(lp0, tension, step_deg)
    exact = deployment_map(lp0, tension, step_deg, gravity="exact", length_ratio=eps, mass_fraction=fraction)
    return (exact.average_deployment - linear.average_deployment,
            int(np.count_nonzero(exact.outcome != linear.outcome)))


def length_threshold(lp0, tension, fraction, step_deg=5.0, altitude_m=PAPER_ALTITUDE_M, ad_pp=AD_THRESHOLD_PP,
                     lengths_m=None, refinements=8):
    """Shortest tether (L̃′₀, T̃₀ held) at which exact gravity moves AD by more than ``ad_pp`` or PFD by one IP.

    A scan over ``lengths_m`` (default 25 log-spaced from 1 km to 3000 km at ``altitude_m``) finds the
    first length where each criterion holds; ``refinements`` bisections (in log L_f) against the
    scan point before it locate it.  The length is in metres (NaN if no scanned length reaches it).

    Returns
    -------
    dict
        ``ad_length_m``, ``pfd_length_m``: the two thresholds; ``lengths_m``, ``ad_change``,
        ``outcome_changes``: the scan.
    """
    lengths_m = np.geomspace(1e3, 3000e3, 25) if lengths_m is None else np.asarray(lengths_m, dtype=float)

    linear = deployment_map(lp0, tension, step_deg)

    def change(length):
        return map_change(lp0, tension, step_deg, length_ratio_of(altitude_m, length), fraction, linear)

    scan = [change(length) for length in lengths_m]
    ad_change = np.array([c[0] for c in scan])
    outcome_changes = np.array([c[1] for c in scan])
    tests = {"ad_length_m": lambda c: abs(c[0]) > ad_pp, "pfd_length_m": lambda c: c[1] >= 1}
    result = dict(lengths_m=lengths_m, ad_change=ad_change, outcome_changes=outcome_changes)
    for name, holds in tests.items():
        result[name] = scan_threshold(lengths_m, scan, holds, change, refinements)
    return result


DEFAULT_LENGTHS_M = (1e3, 3000e3, 25)
"""The tether-length scan of :func:`length_threshold` when none is given: 25 log-spaced, 1 km to 3000 km."""


def longest_tether_m(altitude_m, mass_fraction, lowest_altitude_m):
    """The longest tether whose end bodies both stay above ``lowest_altitude_m`` when it hangs along the local
    vertical with its centre of mass at ``altitude_m``: the lower body B is f L_f below the centre of mass
    (f = m_A/M), so L_f ≤ (h − h_min)/f."""
    if not 0.0 <= lowest_altitude_m < altitude_m:
        raise ValueError(f"lowest_altitude_m must be in [0, altitude_m = {altitude_m:g}), got {lowest_altitude_m!r}")
    return (altitude_m - lowest_altitude_m) / mass_fraction


def mission_thresholds(step_deg=5.0, altitude_m=PAPER_ALTITUDE_M, lengths_m=None, refinements=8, cache=True,
                       lowest_altitude_m=None):
    """:func:`length_threshold` for every distinct Table 1 configuration and placement (cached on disk).

    ``lengths_m``: the scan, ascending (default :data:`DEFAULT_LENGTHS_M`).  ``lowest_altitude_m``: if given,
    each placement's scan stops at :func:`longest_tether_m` if that is shorter than the scan's end (the
    default scan then runs from 1 km to that length, a given one is cut there), so only geometries with both
    bodies above that altitude are searched.  Each
    row holds ``longest_m``, the longest tether scanned.
    """
    key = disk_cache.cache_key("gravity_thresholds", step_deg=float(step_deg), altitude_m=float(altitude_m),
                               lengths_m=None if lengths_m is None else np.asarray(lengths_m, dtype=float),
                               refinements=int(refinements), lowest_altitude_m=lowest_altitude_m)
    stored = disk_cache.load(key) if cache else None
    labels = [(c.label, c.figure, p, f) for c in paper_missions() for p, f in placements(c.mass_kg).items()]

    def scan(fraction):
        lengths = np.geomspace(*DEFAULT_LENGTHS_M) if lengths_m is None else np.asarray(lengths_m, dtype=float)
        if lowest_altitude_m is None:
            return lengths
        longest = min(longest_tether_m(altitude_m, fraction, lowest_altitude_m), lengths[-1])
        if lengths_m is None:
            return np.geomspace(DEFAULT_LENGTHS_M[0], longest, DEFAULT_LENGTHS_M[2])
        return lengths[lengths <= longest]

    if stored is None:
        ad, pfd = [], []
        for configuration in paper_missions():
            lp0, tension = configuration.nondimensional
            for fraction in placements(configuration.mass_kg).values():
                found = length_threshold(lp0, tension, fraction, step_deg, altitude_m, lengths_m=scan(fraction),
                                         refinements=refinements)
                ad.append(found["ad_length_m"])
                pfd.append(found["pfd_length_m"])
        stored = dict(ad_length_m=np.array(ad), pfd_length_m=np.array(pfd))
        if cache:
            disk_cache.store(key, **stored)
    return [dict(label=label, figure=figure, placement=placement, mass_fraction=fraction,
                 ad_length_m=float(stored["ad_length_m"][k]), pfd_length_m=float(stored["pfd_length_m"][k]),
                 longest_m=float(scan(fraction)[-1]))
            for k, (label, figure, placement, fraction) in enumerate(labels)]


def terminal_events():
    """The two terminal events of a deployment in Cartesian state ``(x, y, z, x′, y′, z′, …)`` as ``solve_ivp``
    events: (stop, where r·r′ falls through 0; full, where |r| rises through 1)."""
    def stop(_, y):
        return y[0] * y[3] + y[1] * y[4] + y[2] * y[5]

    def full(_, y):
        return math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - 1.0

    stop.terminal, stop.direction = True, -1
    full.terminal, full.direction = True, 1
    return stop, full


def released_state(lp0, pitch_deg, roll_deg, initial_length=INITIAL_LENGTH):
    """The Cartesian state at release: length ``initial_length`` and speed ``lp0`` along the attitude (θ₀, φ₀)."""
    pitch, roll = math.radians(pitch_deg), math.radians(roll_deg)
    e = np.array([math.cos(pitch) * math.cos(roll), math.sin(pitch) * math.cos(roll), math.sin(roll)])
    return np.concatenate([initial_length * e, lp0 * e])


def _first_order_run(lp0, tension, pitch_deg, roll_deg, coefficient, initial_length, rtol, atol):
    """Final length of the linear model plus ``coefficient`` × the P₂ term, by scipy's ``solve_ivp``."""
    from scipy.integrate import solve_ivp

    from tetherlib.core.equations import first_order_gravity, rhs_cartesian

    def rhs(_, y):
        state = tuple(y)
        derivative = rhs_cartesian(state, tension, 0.0)
        extra = first_order_gravity(state, coefficient, 0.0)  # f = 0: 1 − 2f = 1
        return (derivative[0], derivative[1], derivative[2], derivative[3] + extra[0], derivative[4] + extra[1],
                derivative[5] + extra[2])

    run = solve_ivp(rhs, (0.0, 200.0), released_state(lp0, pitch_deg, roll_deg, initial_length), method="DOP853",
                    rtol=rtol, atol=atol, events=terminal_events(), max_step=0.05)
    if run.t_events[1].size:
        return 1.0
    return float(np.linalg.norm(run.y_events[0][0][:3]))


def first_order_sensitivity(lp0, tension, pitch_deg, roll_deg, delta=1e-4, initial_length=INITIAL_LENGTH,
                            rtol=1e-12, atol=1e-14):
    """∂L̃_final/∂c at c = 0 per IP, for the linear model plus c × the P₂ bracket (c = ε (1 − 2f)).

    Central difference of two scipy ``solve_ivp`` (DOP853) runs with c = ±``delta``: independent of the
    library's stepper and of its exact-gravity kernel.  The first-order prediction of the paper's
    model's error is then L̃_linear − L̃_true ≈ −ε (1 − 2f) ∂L̃/∂c (0 at IPs that deploy fully).
    """
    return np.array([(_first_order_run(lp0, tension, p, r, delta, initial_length, rtol, atol)
                      - _first_order_run(lp0, tension, p, r, -delta, initial_length, rtol, atol)) / (2 * delta)
                     for p, r in zip(np.atleast_1d(pitch_deg), np.atleast_1d(roll_deg))])


def first_order_comparison(lp0, tension, fraction, step_deg, lengths_m, altitude_m=PAPER_ALTITUDE_M, cache=True):
    """The first-order prediction of the paper's model's error against the error measured with REBOUND.

    Over the IP grid (distinct IPs under the mirror φ₀ → −φ₀), for each tether length: the measured
    error L̃_linear − L̃_REBOUND per IP, the prediction −ε (1 − 2f) ∂L̃/∂c of
    :func:`first_order_sensitivity`, and the same for AD (weights of the reduced grid).  Cached.

    Returns
    -------
    dict
        ``length_ratio`` (n,), ``measured`` and ``predicted`` (n, n_ips), ``both_stop`` (n, n_ips): the
        IPs that stop in both the paper's model and REBOUND, ``ad_measured`` and ``ad_predicted`` (n,)
        in pp, ``weight`` (n_ips,).
    """
    from tetherlib.core.grid import reduce_grid
    from tetherlib.maps import attitude_grid

    lengths_m = np.atleast_1d(np.asarray(lengths_m, dtype=float))
    key = disk_cache.cache_key("gravity_first_order", lp0=float(lp0), tension=float(tension),
                               fraction=float(fraction), step_deg=float(step_deg), lengths_m=lengths_m,
                               altitude_m=float(altitude_m), checkpoint=CHECKPOINT, layout=2)
    stored = disk_cache.load(key) if cache else None
    if stored is None:
        angles = attitude_grid(step_deg)
        reduced = reduce_grid(angles, angles, fold=False)
        pitch, roll = reduced.task_pitch_deg, reduced.task_roll_deg
        linear, linear_outcome = deploy_attitudes(lp0, tension, pitch, roll, 1e-12, 1e-14)
        sensitivity = first_order_sensitivity(lp0, tension, pitch, roll)
        epsilon = np.array([length_ratio_of(altitude_m, length) for length in lengths_m])
        references = [rebound_attitudes(lp0, tension, pitch, roll, eps, fraction) for eps in epsilon]
        measured = np.array([linear - reference[0] for reference in references])
        # IPs that stop in both: the final length is smooth in ε there (elsewhere it is 1, or jumps)
        both_stop = np.array([(linear_outcome == STOPPED) & (reference[1] == STOPPED) for reference in references])
        predicted = -np.outer(epsilon * (1.0 - 2.0 * fraction), sensitivity)
        weight = reduced.weight / reduced.weight.sum()
        stored = dict(length_ratio=epsilon, measured=measured, predicted=predicted, weight=weight,
                      both_stop=both_stop, ad_measured=100.0 * measured @ weight,
                      ad_predicted=100.0 * predicted @ weight)
        if cache:
            disk_cache.store(key, **stored)
    return stored



def rebound_thresholds(thresholds, step_deg=5.0, altitude_m=PAPER_ALTITUDE_M, ad_pp=AD_THRESHOLD_PP, refinements=6,
                       longest_m=3000e3, shortest_m=1e3, lowest_altitude_m=None):
    """The thresholds of :func:`mission_thresholds` measured with full N-body maps (:func:`rebound_map`).

    The exact-gravity model keeps the centre of mass on its circle; for equal bodies the error it leaves
    is of the same order, ε², as the one it measures, so each threshold is searched again with REBOUND:
    starting at the exact-gravity length (or ``longest_m``), halving or doubling until the criterion
    changes, then ``refinements`` bisections in log L_f, within [``shortest_m``, ``longest_m``] — and, if
    ``lowest_altitude_m`` is given, no longer than :func:`longest_tether_m` for the row's placement.
    NaN: the criterion does not hold at the longest length searched.
    Every REBOUND map is cached on disk.  Returns one dict per row: ``ad_length_m``, ``pfd_length_m``.
    """
    by_label = {c.label: c for c in paper_missions()}
    found = []
    for row in thresholds:
        lp0, tension = by_label[row["label"]].nondimensional
        linear = deployment_map(lp0, tension, step_deg)
        longest = longest_m
        if lowest_altitude_m is not None:
            longest = min(longest_m, longest_tether_m(altitude_m, row["mass_fraction"], lowest_altitude_m))

        def change(length):
            final, outcome = rebound_map(lp0, tension, step_deg, length_ratio_of(altitude_m, length),
                                         row["mass_fraction"])
            return 100.0 * float(np.mean(final)) - linear.average_deployment, int(np.count_nonzero(
                outcome != linear.outcome))

        tests = {"ad_length_m": lambda c: abs(c[0]) > ad_pp, "pfd_length_m": lambda c: c[1] >= 1}
        entry = {}
        for name, holds in tests.items():
            start = row[name] if math.isfinite(row[name]) else longest
            low, high = None, None
            length = min(start, longest)
            for _ in range(12):
                if holds(change(length)):
                    high = length
                    if low is not None or length <= shortest_m:
                        break
                    length /= 2.0
                else:
                    low = length
                    if high is not None or length >= longest:
                        break
                    length = min(2.0 * length, longest)
            if high is None:
                entry[name] = math.nan
                continue
            if low is None:
                entry[name] = high
                continue
            entry[name] = log_bisect(lambda length: holds(change(length)), low, high, refinements)
        found.append(entry)
    return found
