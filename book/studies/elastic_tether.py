"""An elastic, lumped-mass tether paid out of body A: the independent check of the straight massive tether.

The library's ``tether_mass_ratio`` model (:func:`tetherlib.core.equations.rhs_massive`) keeps the
deployed tether a straight, inextensible rod.  Here the tether is what a GTOSS-class tool makes of it:
N segments of unstretched length ℓ = L_f/N, each a spring–damper of axial stiffness EA that pulls
but never pushes, joining point masses ρℓ; the end bodies B (the far end) and A (the deployer,
holding the stowed tether) are point masses too; every mass moves in the same rotating orbital
frame with the same linear (Hill) gravity, x″ = 2y′ + 3x, y″ = −2x′, z″ = −z, plus the forces.

**Payout.**  The segment between the last node and A's exit (the *exit segment*) is a slider while
tether pays out: the friction T̃ = T̃₀ + k̃ṡ² of the straight model pulls the last node and A towards
each other.  The tether in the exit segment, μs_e (s_e its unstretched length), rides on the last node
and is taken from A's stowed tether: paid-out tether (μṡ per unit time) leaves A's spool with A's
velocity and joins the last node, whose momentum equation gets μṡ(v_A − v_last), the momentum flux
of the straight model (μṡ² along the line); A, losing mass at its own velocity, feels no thrust.
Momentum is conserved exactly.  ṡ is the exit segment's rate of lengthening over 1 + ε_e,
ε_e = (T̃ + μṡ²)/κ its strain, and s = (n − 1)ℓ + |p_A − p_last|/(1 + ε_e).  The full segments are
lumped trapezoidally (half of each on either end node).  When the exit segment holds (1 + β)ℓ a new
node is created ℓ(1 + ε_e) from the last one along it with the last node's velocity (the tether it
takes from the last node moved with it: momentum and mass unchanged).  Payout stops when ṡ falls to 0
(outcome stopped, final length s) or the tether is out, s = L_f (full); then the exit segment is a
spring–damper fastened to A, and the end stop is an elastic impact.

A first version left the exit segment's tether in A and put the flux μṡ² on the last node: an O(1)
error in the momentum balance between node creations, which showed as convergence of order 0.7–0.8
in N.  Carried on the last node the error falls faster than 1/N (tests/test_elastic_tether.py).

**Units** as the library's: lengths in L_f, time in 1/Ω, masses in m̄ of the dry bodies; μ = ρL_f/m̄,
κ = EA/(m̄ L_f Ω²), f = m_A/(m_A + m_B) (m_A = 1/(1 − f), m_B = 1/f).  Each segment's damper is
ζ of the critical damping of one node on one segment, c = 2ζ√(κμ) (independent of ℓ).

**Solver.**  The axial modes make the system stiff (frequencies up to ~2N√(κ/μ) against the orbit's 1).
It is integrated by SciPy's LSODA, whose BDF branch takes over when the stiffness appears (with the
Jacobian by compiled finite differences, :func:`_jacobian`), between node creations; Radau IIA
(``method="Radau"``, L-stable) gives the same final lengths to ~1e-7 at several times the cost.
Events (the stop, the next node, the full length) are found as ``solve_ivp`` finds terminal events,
by :func:`_until_event`.  A deployment of a paper mission at N = 8 takes a fraction of a second, so
the elastic maps are cached on disk.
"""

import math

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from tetherlib import cache as disk_cache
from tetherlib._validation import check_number, check_positive, check_whole
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.equations import cartesian_from_spherical
from tetherlib.core.stepper import FULL, STOPPED

CREATE_AT = 1.5
"""A node is created when the exit segment holds this many segment lengths of tether (1 + β)."""
MODEL_REVISION = 2
"""Enters every cache key of the lumped model: 2 carries the exit segment's tether on the last node
(revision 1 left it in A, an O(1) error in the momentum flux, first-order convergence at best)."""
DEFAULT_DAMPING = 0.2
"""ζ: each segment's damper as a fraction of the critical damping of one node on one segment."""

# The stated tether of chapter 13: a Dyneema SK75-class line (DSM Dyneema fact sheet: tensile modulus
# 109–132 GPa; UHMWPE, lighter than water: density 970 kg/m³), taken as solid fibre of the diameter.
LINE_MODULUS_PA = 109e9
"""E of the stated line, Pa (the low end of the fact sheet's SK75 range)."""
LINE_DENSITY_KGPM3 = 970.0
"""Density of the stated line's fibre, kg/m³."""
LINE_DIAMETERS_M = (0.5e-3, 1.0e-3)
"""The two diameters of chapter 13, m."""


def line_properties(diameter_m, modulus_pa=LINE_MODULUS_PA, density_kgpm3=LINE_DENSITY_KGPM3):
    """(EA in N, ρ in kg/m) of a solid round line of ``diameter_m``."""
    diameter_m = check_positive("diameter_m", diameter_m)
    area = math.pi * diameter_m**2 / 4.0
    return modulus_pa * area, density_kgpm3 * area


def nondimensional_line(diameter_m, altitude_m, length_m, mass_kg):
    """(μ = ρL_f/m̄, κ = EA/(m̄ L_f Ω²)) of the stated line on a mission."""
    from tetherlib.parameters import orbital_rate

    stiffness_n, density = line_properties(diameter_m)
    omega = orbital_rate(altitude_m)
    return density * length_m / mass_kg, stiffness_n / (mass_kg * length_m * omega**2)


@njit(cache=True)
def _accelerations(y, n, masses, seg, tension, drag, tether_mass, stiffness, damper, attached, orbital, out):
    """d/dt of the interleaved node states y = [p_0, v_0, p_1, v_1, …, p_n, v_n] (0 = B, n = A).

    ``masses`` are the node masses without the exit segment's tether: the exit segment's μs_e (s_e its
    unstretched length) is carried by the last node and taken from A's stowed tether.
    Returns the exit segment's (tension, paid-out rate ṡ, strain, s_e).
    """
    # the exit segment first: its unstretched length sets the masses of its two ends
    b0, b1 = 6 * (n - 1), 6 * n
    ex, ey, ez = y[b1] - y[b0], y[b1 + 1] - y[b0 + 1], y[b1 + 2] - y[b0 + 2]
    exit_span = math.sqrt(ex * ex + ey * ey + ez * ez)
    ex, ey, ez = ex / exit_span, ey / exit_span, ez / exit_span
    wx, wy, wz = y[b1 + 3] - y[b0 + 3], y[b1 + 4] - y[b0 + 4], y[b1 + 5] - y[b0 + 5]
    exit_rate = ex * wx + ey * wy + ez * wz
    payout = 0.0
    if attached:
        exit_length = seg
        strain = exit_span / seg - 1.0
    else:
        strain = (tension + (drag + tether_mass) * exit_rate * exit_rate) / stiffness
        payout = exit_rate / (1.0 + strain)
        exit_length = exit_span / (1.0 + strain)
    mass_last = masses[n - 1] + tether_mass * exit_length
    mass_a = masses[n] - tether_mass * exit_length
    for j in range(n + 1):
        b = 6 * j
        out[b], out[b + 1], out[b + 2] = y[b + 3], y[b + 4], y[b + 5]
        if orbital:
            out[b + 3] = 2.0 * y[b + 4] + 3.0 * y[b]
            out[b + 4] = -2.0 * y[b + 3]
            out[b + 5] = -y[b + 2]
        else:
            out[b + 3] = 0.0
            out[b + 4] = 0.0
            out[b + 5] = 0.0
    for i in range(n - 1):  # the full segments: segment i joins node i and node i + 1
        c0, c1 = 6 * i, 6 * (i + 1)
        dx, dy, dz = y[c1] - y[c0], y[c1 + 1] - y[c0 + 1], y[c1 + 2] - y[c0 + 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx / length, dy / length, dz / length
        rate = ux * (y[c1 + 3] - y[c0 + 3]) + uy * (y[c1 + 4] - y[c0 + 4]) + uz * (y[c1 + 5] - y[c0 + 5])
        force = stiffness * (length / seg - 1.0) + damper * rate
        if length <= seg or force < 0.0:
            force = 0.0
        mass_0 = masses[i]
        mass_1 = mass_last if i + 1 == n - 1 else masses[i + 1]
        out[c0 + 3] += force * ux / mass_0
        out[c0 + 4] += force * uy / mass_0
        out[c0 + 5] += force * uz / mass_0
        out[c1 + 3] -= force * ux / mass_1
        out[c1 + 4] -= force * uy / mass_1
        out[c1 + 5] -= force * uz / mass_1
    if attached:
        force = stiffness * strain + damper * exit_rate
        if strain <= 0.0 or force < 0.0:
            force = 0.0
        pull_last, pull_a, flux = force, force, 0.0
        exit_tension = force
    else:
        # the friction pulls both ends; the paid-out tether (μṡ per unit time) joins the last node
        # with A's velocity, so its momentum μṡ (v_A − v_last) goes to the last node
        friction = tension + drag * payout * payout
        pull_last, pull_a, flux = friction, friction, tether_mass * payout
        exit_tension = friction + tether_mass * payout * payout
    out[b0 + 3] += (pull_last * ex + flux * wx) / mass_last
    out[b0 + 4] += (pull_last * ey + flux * wy) / mass_last
    out[b0 + 5] += (pull_last * ez + flux * wz) / mass_last
    out[b1 + 3] -= pull_a * ex / mass_a
    out[b1 + 4] -= pull_a * ey / mass_a
    out[b1 + 5] -= pull_a * ez / mass_a
    return exit_tension, payout, strain, exit_length


@njit(cache=True)
def _jacobian(y, n, masses, seg, tension, drag, tether_mass, stiffness, damper, attached, orbital):
    """∂f/∂y of :func:`_accelerations` by forward differences, compiled (6(n + 1) evaluations, no Python)."""
    size = 6 * (n + 1)
    base = np.empty(size)
    shifted = np.empty(size)
    jac = np.zeros((size, size))
    _accelerations(y, n, masses, seg, tension, drag, tether_mass, stiffness, damper, attached, orbital, base)
    z = y.copy()
    for k in range(size):
        h = 1.5e-8 * max(abs(y[k]), 1e-3)
        z[k] = y[k] + h
        _accelerations(z, n, masses, seg, tension, drag, tether_mass, stiffness, damper, attached, orbital, shifted)
        z[k] = y[k]
        for i in range(size):
            jac[i, k] = (shifted[i] - base[i]) / h
    return jac


def deploy_elastic(lp0, tension, pitch_deg, roll_deg, *, tether_mass, stiffness, segments, mass_fraction=0.5,
                   drag=0.0, damping=DEFAULT_DAMPING, initial_length=INITIAL_LENGTH, rtol=1e-6, atol=1e-8,
                   after_full=0.0, orbital=True, max_time=200.0, samples=400, method="LSODA"):
    """One deployment of the lumped-mass tether from the IP (θ₀, φ₀), to the stop or through the end stop.

    Parameters
    ----------
    lp0, tension, drag : float
        L̃′₀, T̃₀ and k̃ (Eq. 7; T̃ = T̃₀ + k̃ṡ²).
    pitch_deg, roll_deg : float
        Initial position θ₀, φ₀, degrees.
    tether_mass, stiffness : float
        μ = ρL_f/m̄ (> 0) and κ = EA/(m̄ L_f Ω²) (> 0).
    segments : int
        N, the number of segments of the whole tether (nodes are created as it pays out).
    mass_fraction : float
        f = m_A/(m_A + m_B) of the dry bodies, A the deployer at the +e end.
    damping : float
        ζ of each segment's damper.
    after_full : float
        How long (in t̃) to go on after a full deployment, through the elastic end stop (0: stop there).
    orbital : bool
        False drops the orbital terms (free space: for the closed-form impact test).
    samples : int
        Points of the recorded history after the full deployment.
    method : str
        SciPy's stiff integrator: "LSODA" (default) or "Radau" (the cross-check).

    Returns
    -------
    dict
        ``final_length`` (paid-out length at the event over L_f), ``outcome`` (STOPPED or FULL),
        ``final_time``, ``arrival_speed`` (ṡ at full deployment, NaN if stopped), ``peak_tension``
        (largest exit-segment tension after full, NaN if none), ``exit_tension`` (T̃_e at the event),
        and after a full deployment the history ``time``, ``separation`` (|p_A − p_B|), ``tension``.
    """
    tension = check_number("tension", tension, 0.0, math.inf, high_open=True)
    lp0 = check_positive("lp0", lp0)
    tether_mass = check_positive("tether_mass", tether_mass)
    stiffness = check_positive("stiffness", stiffness)
    segments = check_whole("segments", segments, 1, 4096)
    if method not in ("LSODA", "Radau"):
        raise ValueError(f"method must be 'LSODA' or 'Radau', got {method!r}")
    mass_fraction = check_number("mass_fraction", mass_fraction, 0.0, 1.0, low_open=True, high_open=True)
    seg = 1.0 / segments
    mass_a0, mass_b = 1.0 / (1.0 - mass_fraction), 1.0 / mass_fraction
    damper = 2.0 * damping * math.sqrt(stiffness * tether_mass)
    start = cartesian_from_spherical.py_func((initial_length, lp0, math.radians(pitch_deg), 0.0,
                                              math.radians(roll_deg), 0.0))
    r, v = np.array(start[:3]), np.array(start[3:])
    share_a = mass_b / (mass_a0 + tether_mass + mass_b)  # A's share of r about the centre of mass
    y = np.concatenate([-(1 - share_a) * r, -(1 - share_a) * v, share_a * r, share_a * v])
    # node masses without the exit segment's tether (trapezoidal: half of each full segment on each
    # end); A's entry is its dry mass and the tether not yet in full segments
    masses = [mass_b, mass_a0 + tether_mass]
    n, t, attached = 1, 0.0, False
    result = {}

    while True:
        arguments = (n, np.array(masses), seg, tension, drag, tether_mass, stiffness, damper, attached, orbital)
        work = np.empty(6 * (n + 1))

        def rhs(_, state, arguments=arguments, work=work):
            _accelerations(state, *arguments, work)
            return work.copy()

        def jacobian(_, state, arguments=arguments):
            return _jacobian(state, *arguments)

        def exit_state(state, arguments=arguments):
            return _accelerations(state, *arguments, np.empty(6 * (arguments[0] + 1)))

        def paid_out(state, n=n):
            return (n - 1) * seg + exit_state(state)[3]

        if not attached:
            target = 1.0 if n == segments else (n - 1 + CREATE_AT) * seg

            def events(state, n=n, target=target):
                """(ṡ, s − target): the stop (ṡ falls through 0) and the next node or the full length."""
                _, payout, _, exit_length = exit_state(state)
                return payout, (n - 1) * seg + exit_length - target

            t, y, which = _until_event(rhs, jacobian, t, y, max_time, method, rtol, atol, events, (-1, 1))
            if which == 0:
                return dict(final_length=paid_out(y), outcome=STOPPED, final_time=t, arrival_speed=math.nan,
                            peak_tension=math.nan, exit_tension=exit_state(y)[0], segments_out=n)
            if n == segments:
                result = dict(final_length=1.0, outcome=FULL, final_time=t, arrival_speed=exit_state(y)[1],
                              peak_tension=math.nan, exit_tension=exit_state(y)[0], segments_out=n)
                if after_full <= 0.0:
                    return result
                attached = True
                continue
            y, masses = _create_node(y, n, masses, seg, exit_state(y)[2], tether_mass)
            n += 1
            continue
        end = t + after_full
        sol = solve_ivp(rhs, (t, end), y, method=method, rtol=rtol, atol=atol, jac=jacobian, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"elastic tether integration failed: {sol.message}")
        # the end stop: half the samples on the first 5 % of the window, where the impact is
        split = t + 0.05 * (end - t)
        times = np.concatenate([np.linspace(t, split, samples // 2, endpoint=False),
                                np.linspace(split, end, samples - samples // 2)])
        history = sol.sol(times)
        separation = np.linalg.norm(history[6 * n:6 * n + 3] - history[0:3], axis=0)
        tensions = np.array([exit_state(history[:, k])[0] for k in range(samples)])
        # the peak, refined on the dense output around the largest sample
        k = int(np.argmax(tensions))
        fine = np.linspace(times[max(k - 1, 0)], times[min(k + 1, samples - 1)], 201)
        peak = max(float(tensions.max()), max(exit_state(sol.sol(tt))[0] for tt in fine))
        result.update(time=times, separation=separation, tension=tensions, peak_tension=peak)
        return result


def _until_event(rhs, jacobian, t, y, end, method, rtol, atol, events, directions):
    """Integrate from (t, y) to the first zero of a component of ``events(y)`` crossed in its direction.

    What :func:`scipy.integrate.solve_ivp` does with terminal events (a sign change between two steps,
    then Brent's method on the step's interpolant to 4 ulp), with all the event functions in one
    compiled call per step.  Returns (t, y, index of the event).
    """
    from scipy.integrate import LSODA, Radau
    from scipy.optimize import brentq

    solver = (LSODA if method == "LSODA" else Radau)(rhs, t, y, end, rtol=rtol, atol=atol, jac=jacobian)
    values = events(y)
    eps = 4.0 * np.finfo(float).eps
    while solver.status == "running":
        message = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"elastic tether integration failed: {message}")
        new = events(solver.y)
        hits = [k for k, direction in enumerate(directions)
                if (values[k] <= 0.0 <= new[k] if direction > 0 else values[k] >= 0.0 >= new[k])]
        if hits:
            dense = solver.dense_output()
            roots = [(brentq(lambda time, k=k: events(dense(time))[k], solver.t_old, solver.t, xtol=eps, rtol=eps), k)
                     for k in hits]
            time, k = min(roots)
            return time, dense(time), k
        values = new
    raise RuntimeError("elastic tether deployment reached max_time without a terminal event")


def _create_node(y, n, masses, seg, strain, tether_mass):
    """A new node ℓ of tether beyond the last one, on the exit segment: states and masses after it.

    Its position is ℓ(1 + ε_e) along the exit segment, its velocity the last node's (the exit segment's
    tether moved with the last node), so the momentum and the mass are unchanged: the last node's
    μ(1 + β)ℓ becomes μℓ/2 (its half of the new full segment) and the new node's μℓ/2 + μs_e.
    """
    last, a = y[6 * (n - 1):6 * n], y[6 * n:6 * n + 6]
    d = a[:3] - last[:3]
    q = seg * (1.0 + strain) / float(np.sqrt(d @ d))
    node = np.concatenate([last[:3] + q * d, last[3:]])
    masses = masses[:-1] + [0.5 * tether_mass * seg, masses[-1] - tether_mass * seg]
    masses[-3] += 0.5 * tether_mass * seg
    return np.concatenate([y[:6 * n], node, a]), masses


def straight_final_length(lp0, tension, pitch_deg, roll_deg, *, tether_mass, mass_fraction=0.5, drag=0.0,
                          rtol=1e-10, atol=1e-12):
    """The straight massive tether's final length at one IP (the library's model), for comparisons."""
    from tetherlib.trajectory import trajectory

    run = trajectory(lp0, tension, pitch_deg, roll_deg, rtol, atol, drag=drag, tether_mass_ratio=tether_mass,
                     mass_fraction=mass_fraction)
    return run.final_length, run.outcome


def impact_closed_form(arrival_speed, exit_tension, stiffness, reduced_mass):
    """Peak tension of an undamped mass on a spring stopped at speed v with pre-tension T_e: √(T_e² + m k v²).

    The relative motion of two free bodies (reduced mass m) on a spring of stiffness k = EA/L_f that
    holds T_e when the end stop is reached: m x″ = −(T_e + k x), x(0) = 0, x′(0) = v; for v√(km) ≫ T_e
    it is the light-tether law T_peak ≈ v√(EA m̄/L_f).
    """
    return math.sqrt(exit_tension**2 + reduced_mass * stiffness * arrival_speed**2)


def _one(job):
    lp0, tension, pitch, roll, options = job
    run = deploy_elastic(lp0, tension, pitch, roll, **options)
    return {name: run[name] for name in ("final_length", "outcome", "arrival_speed", "peak_tension")}


_POOL = None
PARALLEL_FROM = 32
"""Fewer jobs run in this process: a spawned worker's start (imports, compiled kernels from the cache)
costs as much as many deployments at N ≤ 16, and where another process (a chapter beside this one)
holds the other core, workers only add that cost."""


def _ignore_interrupts():
    """Workers leave Ctrl-C (and a notebook kernel's shutdown interrupt) to the parent, which ends them."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_all(jobs):
    """:func:`_one` for every job: on worker processes (spawned, one per core) when there are several."""
    global _POOL
    import os

    workers = os.cpu_count() or 1
    if workers > 1 and len(jobs) >= PARALLEL_FROM and _POOL is not False:
        from concurrent.futures.process import BrokenProcessPool

        try:
            if _POOL is None:
                import atexit
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                _POOL = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_ignore_interrupts)
                atexit.register(_POOL.shutdown)
            return list(_POOL.map(_one, jobs))
        except BrokenProcessPool:  # a main script without an ``if __name__ == "__main__":`` guard
            _POOL = False
    return [_one(job) for job in jobs]


def elastic_map(lp0, tension, step_deg, *, tether_mass, stiffness, segments, mass_fraction=0.5,
                damping=DEFAULT_DAMPING, after_full=0.0, rtol=1e-5, atol=1e-7, cache=True):
    """:func:`deploy_elastic` over the IP grid (φ₀ mirror and θ₀ fold: both hold), cached on disk.

    The tolerances are looser than :func:`deploy_elastic`'s: on the paper's missions at N = 8 they move
    no final length by more than ~3e-6 and are markedly cheaper.

    Returns a dict of grids (rows θ₀, columns φ₀): ``final_length``, ``outcome``, ``arrival_speed``,
    ``peak_tension``.
    """
    from tetherlib.core.grid import reduce_grid
    from tetherlib.maps import attitude_grid

    angles = attitude_grid(step_deg)
    key = disk_cache.cache_key("elastic_map", lp0=float(lp0), tension=float(tension), step_deg=float(step_deg),
                               tether_mass=float(tether_mass), stiffness=float(stiffness), segments=int(segments),
                               mass_fraction=float(mass_fraction), damping=float(damping),
                               after_full=float(after_full), create_at=CREATE_AT,
                               model=MODEL_REVISION, rtol=float(rtol), atol=float(atol))
    names = ("final_length", "outcome", "arrival_speed", "peak_tension")
    stored = disk_cache.load(key) if cache else None
    if stored is None:
        reduced = reduce_grid(angles, angles)
        options = dict(tether_mass=tether_mass, stiffness=stiffness, segments=segments, mass_fraction=mass_fraction,
                       damping=damping, after_full=after_full, samples=50, rtol=rtol, atol=atol)
        jobs = [(lp0, tension, p, r, options) for p, r in zip(reduced.task_pitch_deg, reduced.task_roll_deg)]
        runs = _run_all(jobs)
        stored = {name: np.array([run[name] for run in runs])[reduced.source] for name in names}
        if cache:
            disk_cache.store(key, **stored)
    return {name: stored[name] for name in names}
