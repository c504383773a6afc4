"""Deployment from an eccentric orbit: its equations against their definition and SciPy, the rigid dumbbell's
libration in an elliptic orbit, e = 0 bit for bit, the checks of bad values, the CLI, and REBOUND."""

import json
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import tetherlib
from conftest import assert_every_entry_point_refuses, cli_in_this_process
from studies import full_physics
from tetherlib import orbit
from tetherlib._validation import kernel_limits
from tetherlib.cache import cache_key
from tetherlib.core.equations import rhs_cartesian, rhs_eccentric, rhs_eccentric_exact, rhs_exact
from tetherlib.options import Options
from tetherlib.sweeps import sweep
from tetherlib.trajectory import trajectory

STATES = [(0.3, -0.5, 0.4, 0.1, 0.2, -0.3), (0.9, 0.1, -0.2, -0.4, 0.05, 0.6), (-0.2, 0.7, 0.6, 0.3, -0.1, 0.2)]
STOPPING = (1.833, 3.83)  # Fig. 3's (L̃′₀, T̃₀): every IP stops, so final lengths carry any error
TIGHT = dict(rtol=1e-12, atol=1e-14)


def phase(anomaly):
    """(cos ν, sin ν): what the eccentric right-hand sides take."""
    return math.cos(anomaly), math.sin(anomaly)


# ---------------------------------------------------------------- the equations from first principles

def centre_of_mass(eccentricity, anomaly, semi_major=1.0):
    """(R, Ṙ, ν̇, ν̈, μ) of the centre of mass at true anomaly ``anomaly`` on a Keplerian ellipse with mean
    motion 1 (μ = a³), from R = p/(1 + e cos ν) and h = √(μp) = R²ν̇ alone."""
    mu = semi_major**3
    semi_latus = semi_major * (1.0 - eccentricity**2)
    radius = semi_latus / (1.0 + eccentricity * math.cos(anomaly))
    momentum = math.sqrt(mu * semi_latus)
    rate = momentum / radius**2
    radial_speed = mu / momentum * eccentricity * math.sin(anomaly)
    return radius, radial_speed, rate, -2.0 * rate * radial_speed / radius, mu


def time_domain(position, velocity, anomaly, eccentricity, tension, drag, exact=None):
    """d²r/dt̃² in the frame turning with the centre of mass's radius vector, written from its definition:
    inertial gravity (Hill's tidal term, or each end body's inverse-square pull: ``exact`` = (ε, f)), the
    tension, and the frame's Coriolis, Euler and centrifugal terms."""
    r, v = np.asarray(position, float), np.asarray(velocity, float)
    semi_major = 1.0 / exact[0] if exact else 1.0
    radius, _, rate, rate_dot, mu = centre_of_mass(eccentricity, anomaly, semi_major)
    length = np.linalg.norm(r)
    pull = (tension + drag * (r @ v / length) ** 2) * r / length
    if exact is None:
        gravity = mu / radius**3 * np.array([2.0 * r[0], -r[1], -r[2]])
    else:
        f = exact[1]
        centre = np.array([radius, 0.0, 0.0])

        def g(p):
            return -mu * p / np.linalg.norm(p) ** 3

        gravity = g(centre + (1.0 - f) * r) - g(centre - f * r)
    frame = (2.0 * rate * np.array([v[1], -v[0], 0.0]) + rate_dot * np.array([r[1], -r[0], 0.0])
             + rate * rate * np.array([r[0], r[1], 0.0]))
    return gravity - pull + frame


@pytest.mark.parametrize("eccentricity, anomaly", [(0.1, 0.4), (0.3, 2.5), (0.7, -1.2), (0.05, math.pi)])
@pytest.mark.parametrize("exact", [None, (0.02, 0.3), (0.01, 0.5)])
def test_rhs_is_the_time_domain_model_in_the_true_anomaly(eccentricity, anomaly, exact):
    """r″ (′ = d/dν) of the kernels is (d²r/dt̃² − ν̈ r′)/ν̇², with dr/dt̃ = ν̇ r′."""
    for state in STATES:
        _, _, rate, rate_dot, _ = centre_of_mass(eccentricity, anomaly, 1.0 / exact[0] if exact else 1.0)
        r, prime = np.array(state[:3]), np.array(state[3:])
        acceleration = time_domain(r, rate * prime, anomaly, eccentricity, 1.3, 0.4, exact)
        want = (acceleration - rate_dot * prime) / rate**2
        if exact is None:
            got = rhs_eccentric(state, *phase(anomaly), 1.3, 0.4, eccentricity)
        else:
            got = rhs_eccentric_exact(state, *phase(anomaly), 1.3, 0.4, eccentricity, *exact)
        np.testing.assert_array_equal(got[:3], state[3:])
        np.testing.assert_allclose(got[3:], want, rtol=1e-10, atol=1e-10)


def test_circular_limit_of_the_equations():
    """e = 0 gives the circular models' right-hand sides (to rounding), at any anomaly."""
    for state in STATES:
        for anomaly in (0.0, 1.0, 4.0):
            np.testing.assert_allclose(rhs_eccentric(state, *phase(anomaly), 1.3, 0.2, 0.0), rhs_cartesian(state, 1.3, 0.2),
                                       rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(rhs_eccentric_exact(state, *phase(anomaly), 1.3, 0.2, 0.0, 0.02, 0.3),
                                       rhs_exact(state, 1.3, 0.2, 0.02, 0.3), rtol=1e-12, atol=1e-12)


def test_kepler_conversions():
    e = 0.3
    # a whole turn of ν is a whole orbit of mean anomaly, from anywhere
    for start in (0.0, 1.0, -2.0, 7.0):
        assert orbit.elapsed_time(e, start, 2 * math.pi) == pytest.approx(2 * math.pi, abs=1e-12)
    # M(ν) against Kepler's equation solved for ν by root finding
    for mean in (0.3, 2.0, 3.1, 5.5):
        def residual(nu):
            return float(orbit.mean_anomaly(e, nu)) - mean
        nu = brentq(residual, 0.0, 2 * math.pi)
        eccentric = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(nu / 2))
        assert eccentric - e * math.sin(eccentric) == pytest.approx(mean if mean < math.pi else mean - 2 * math.pi,
                                                                    abs=1e-12)
    # dν/dt̃ against a difference quotient of M(ν)
    nu, h = 1.1, 1e-6
    slope = (orbit.mean_anomaly(e, nu + h) - orbit.mean_anomaly(e, nu - h)) / (2 * h)
    assert 1.0 / slope == pytest.approx(orbit.anomaly_rate(e, nu), rel=1e-8)


# ---------------------------------------------------------------- SciPy on the same model, in time

def scipy_deploy(lp0, tension, pitch_deg, roll_deg, eccentricity, anomaly_deg, drag=0.0, exact=None):
    """One deployment integrated by SciPy (DOP853) in t̃ with ν as a seventh state (ν̇ from h = R²ν̇): the model
    of :func:`time_domain`, released at rest in the turning frame apart from the payout; its own events."""
    def rhs(_, y):
        acceleration = time_domain(y[:3], y[3:6], y[6], eccentricity, tension, drag, exact)
        rate = centre_of_mass(eccentricity, y[6], 1.0 / exact[0] if exact else 1.0)[2]
        return np.concatenate([y[3:6], acceleration, [rate]])

    y0 = np.concatenate([full_physics.released_state(lp0, pitch_deg, roll_deg), [math.radians(anomaly_deg)]])
    run = solve_ivp(rhs, (0.0, 50.0), y0, method="DOP853", events=full_physics.terminal_events(), max_step=0.02,
                    **TIGHT)
    if run.t_events[1].size:
        return 1.0, tetherlib.FULL, run.t_events[1][0], run.y_events[1][0]
    return float(np.linalg.norm(run.y_events[0][0][:3])), tetherlib.STOPPED, run.t_events[0][0], run.y_events[0][0]


CASES = [  # (L̃′₀, T̃₀, θ₀, φ₀, e, ν₀, drag, exact)
    (*STOPPING, 30.0, 20.0, 0.1, 90.0, 0.0, None),
    (*STOPPING, -60.0, 45.0, 0.3, 200.0, 0.0, None),
    (2.0, 1.4, 0.0, 10.0, 0.05, 0.0, 0.0, None),       # deploys fully
    (1.2, 0.3, 45.0, -30.0, 0.1, 300.0, 0.5, None),    # quadratic friction
    (*STOPPING, 30.0, 20.0, 0.1, 45.0, 0.0, (0.02, 0.3)),
    (2.0, 1.4, -20.0, 0.0, 0.2, 120.0, 0.0, (0.01, 0.5)),
]


@pytest.mark.parametrize("case", CASES)
def test_library_agrees_with_scipy_in_time(case):
    """Final length, outcome, duration (t̃ through Kepler's equation) and the end state (rates per t̃)."""
    lp0, tension, pitch, roll, e, nu, drag, exact = case
    want_length, want_outcome, want_time, want_state = scipy_deploy(lp0, tension, pitch, roll, e, nu, drag, exact)
    gravity = dict(gravity="exact", length_ratio=exact[0], mass_fraction=exact[1]) if exact else {}
    run = trajectory(lp0, tension, pitch, roll, drag=drag, eccentricity=e, true_anomaly_deg=nu, **gravity, **TIGHT)
    assert run.outcome == want_outcome
    assert run.final_length == pytest.approx(want_length, abs=1e-8)
    assert run.time[-1] == pytest.approx(want_time, abs=1e-8)
    np.testing.assert_allclose(run.state[-1], want_state[:6], atol=1e-7)
    assert run.true_anomaly[-1] == pytest.approx(want_state[6], abs=1e-8)
    # the batch kernel (maps, attitudes) gives the same run
    final, outcome = tetherlib.deploy_attitudes(lp0, tension, [pitch], [roll], drag=drag, eccentricity=e,
                                                true_anomaly_deg=nu, **gravity, **TIGHT)
    assert outcome[0] == want_outcome and final[0] == pytest.approx(want_length, abs=1e-8)


def test_map_duration_and_end_rates_are_in_mean_motion_time():
    """A map's durations and end rates are the trajectories', per unit t̃ (the mean anomaly), not per ν."""
    options = dict(eccentricity=0.2, true_anomaly_deg=60.0, **TIGHT)
    result = tetherlib.deployment_map(*STOPPING, step_deg=45, **options)
    for i, pitch in enumerate(result.pitch_deg[1:4], start=1):
        for j, roll in enumerate(result.roll_deg[1:3], start=1):
            run = trajectory(*STOPPING, pitch, roll, **options)
            assert result.duration[i, j] == pytest.approx(run.time[-1], abs=1e-12)
            assert result.end_pitch_rate[i, j] == pytest.approx(run.pitch_rate[-1], abs=1e-9)
            assert result.end_roll_rate[i, j] == pytest.approx(run.roll_rate[-1], abs=1e-9)


@pytest.mark.parametrize("gravity", [{}, dict(gravity="exact", length_ratio=0.03, mass_fraction=0.5)])
def test_map_symmetries_hold_on_the_ellipse(gravity):
    """φ₀ → −φ₀ (the orbit plane is a mirror) and, for linear gravity or equal bodies, θ₀ = −90° ≡ +90°."""
    options = dict(step_deg=30, eccentricity=0.2, true_anomaly_deg=135.0, **gravity)
    reduced = tetherlib.deployment_map(*STOPPING, **options)
    full = tetherlib.deployment_map(*STOPPING, use_symmetry=False, **options)
    for name in ("final_length", "outcome", "duration", "end_roll_deg", "end_pitch_rate", "end_roll_rate"):
        np.testing.assert_allclose(getattr(reduced, name), getattr(full, name), rtol=1e-9, atol=1e-9, equal_nan=True)


# ---------------------------------------------------------------- the rigid dumbbell's libration

def classical_pitch(eccentricity, anomaly, pitch, pitch_rate):
    """θ″ of (1 + e cos ν) θ″ − 2e sin ν (1 + θ′) + 3 sin θ cos θ = 0 (′ = d/dν): the planar pitch libration of
    a rigid dumbbell in an elliptic orbit."""
    return ((2.0 * eccentricity * math.sin(anomaly) * (1.0 + pitch_rate) - 3.0 * math.sin(pitch) * math.cos(pitch))
            / (1.0 + eccentricity * math.cos(anomaly)))


def held_pitch(kernel, length, eccentricity, anomaly, pitch, pitch_rate, *extra):
    """θ″ of the deployment model with the payout held fixed (L = ``length``, L′ = 0, in the orbit plane): the
    tension is then whatever keeps L″ = 0; it acts along the tether, so θ″ = e_θ·r″/L with r″ the kernel's
    acceleration without it."""
    c, s = math.cos(pitch), math.sin(pitch)
    state = (length * c, length * s, 0.0, -length * s * pitch_rate, length * c * pitch_rate, 0.0)
    derivative = kernel(state, *phase(anomaly), 0.0, 0.0, eccentricity, *extra)
    return (-s * derivative[3] + c * derivative[4]) / length


@pytest.mark.parametrize("eccentricity, pitch0, anomaly0", [(0.1, 0.3, 0.0), (0.3, -0.8, 2.0), (0.05, 1.2, 4.0)])
def test_payout_held_fixed_is_the_classical_libration(eccentricity, pitch0, anomaly0):
    """Over three orbits the model's pitch with the length held fixed follows the classical equation."""
    def model(nu, y):
        return [y[1], held_pitch(rhs_eccentric, 0.4, eccentricity, nu, y[0], y[1])]

    def classical(nu, y):
        return [y[1], classical_pitch(eccentricity, nu, y[0], y[1])]

    span = (anomaly0, anomaly0 + 6 * math.pi)
    grid = np.linspace(*span, 200)
    runs = [solve_ivp(f, span, [pitch0, 0.2], t_eval=grid, method="DOP853", **TIGHT) for f in (model, classical)]
    assert np.ptp(runs[1].y[0]) > 0.5  # it librates
    np.testing.assert_allclose(runs[0].y, runs[1].y, atol=1e-9)


def test_libration_limit_near_the_local_vertical():
    """Linearised about θ = 0 the classical equation is θ″ + 3θ = 2e sin ν to first order in e, whose forced
    solution is θ = e sin ν: the model, payout held fixed and started on it, follows it to O(e²)."""
    e = 1e-3

    def model(nu, y):
        return [y[1], held_pitch(rhs_eccentric, 1.0, e, nu, y[0], y[1])]

    grid = np.linspace(0.0, 4 * math.pi, 400)
    run = solve_ivp(model, (0.0, 4 * math.pi), [0.0, e], t_eval=grid, method="DOP853", **TIGHT)  # θ′(0) = e cos 0
    np.testing.assert_allclose(run.y[0], e * np.sin(grid), atol=5 * e * e)


def test_exact_gravity_libration_tends_to_the_classical_one():
    """With exact gravity the held-fixed pitch differs from the classical one by O(ε): 10× less for 10× less ε."""
    state = (0.8, 0.6)
    differences = []
    for eps in (1e-2, 1e-3):
        held = held_pitch(rhs_eccentric_exact, 0.5, 0.2, 1.0, *state, eps, 0.3)
        differences.append(abs(held - classical_pitch(0.2, 1.0, *state)))
    assert differences[1] == pytest.approx(differences[0] / 10, rel=0.05)


# ---------------------------------------------------------------- e = 0: today's model, bit for bit

def test_circular_orbit_bit_for_bit():
    default = tetherlib.deployment_map(*STOPPING, step_deg=15)
    explicit = tetherlib.deployment_map(*STOPPING, step_deg=15, eccentricity=0.0, true_anomaly_deg=0.0)
    for name in ("final_length", "outcome", "steps", "duration", "end_pitch_rate", "end_roll_rate"):
        np.testing.assert_array_equal(getattr(explicit, name), getattr(default, name), strict=True)
    a = trajectory(2.0, 1.4, 30.0, -20.0)
    b = trajectory(2.0, 1.4, 30.0, -20.0, eccentricity=0.0)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.time, b.time)
    assert b.true_anomaly is None
    # the cache key of a circular sweep does not change; an eccentric one has its own
    assert Options().settings == Options(eccentricity=0.0, true_anomaly_deg=0.0).settings
    assert "eccentricity" not in Options().settings
    eccentric = Options(eccentricity=0.1, true_anomaly_deg=90.0).settings
    assert eccentric["eccentricity"] == 0.1 and eccentric["true_anomaly_deg"] == 90.0
    assert cache_key("sweep-chunk", **Options().settings) != cache_key("sweep-chunk", **eccentric)


def test_small_eccentricity_tends_to_the_circular_map():
    circular = tetherlib.deployment_map(*STOPPING, step_deg=30)
    for e in (1e-9, 1e-6):
        nearly = tetherlib.deployment_map(*STOPPING, step_deg=30, eccentricity=e, true_anomaly_deg=70.0)
        assert np.max(np.abs(nearly.final_length - circular.final_length)) < 50 * e + 1e-10
        assert np.max(np.abs(nearly.duration - circular.duration)) < 50 * e + 1e-9
    assert np.max(np.abs(tetherlib.deployment_map(*STOPPING, step_deg=30, eccentricity=0.01).final_length
                         - circular.final_length)) > 1e-4


def test_true_anomaly_is_an_angle():
    """ν₀ is kept in [0°, 360°): 360° is the perigee, −90° is 270°, and so is their cache key."""
    assert Options(eccentricity=0.1, true_anomaly_deg=360.0).true_anomaly_deg == 0.0
    assert Options(eccentricity=0.1, true_anomaly_deg=-90.0).true_anomaly_deg == 270.0
    a = tetherlib.deployment_map(*STOPPING, step_deg=45, eccentricity=0.1, true_anomaly_deg=-90.0)
    b = tetherlib.deployment_map(*STOPPING, step_deg=45, eccentricity=0.1, true_anomaly_deg=270.0)
    np.testing.assert_array_equal(a.final_length, b.final_length)
    assert a.true_anomaly_deg == 270.0


def test_eccentric_sweep_matches_maps_and_has_its_own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    lp0, tension = np.array([0.6, 1.5]), np.array([0.4])
    options = dict(eccentricity=0.1, true_anomaly_deg=180.0)
    circular = sweep(lp0, tension, step_deg=30, progress=False)
    eccentric = sweep(lp0, tension, step_deg=30, progress=False, **options)
    again = sweep(lp0, tension, step_deg=30, progress=False, **options)
    assert again.chunks_reused == 1 and eccentric.chunks_computed == 1
    for j, speed in enumerate(lp0):
        one = tetherlib.deployment_map(speed, 0.4, step_deg=30, **options)
        assert eccentric.average_deployment[0, j] == pytest.approx(one.average_deployment, abs=1e-12)
    assert np.max(np.abs(eccentric.average_deployment - circular.average_deployment)) > 1e-3
    np.testing.assert_array_equal(again.average_deployment, eccentric.average_deployment)
    assert eccentric.settings["eccentricity"] == 0.1 and "eccentricity" not in circular.settings


# ---------------------------------------------------------------- bad values

@pytest.mark.parametrize("call", ["map", "trajectory", "sweep", "attitudes"])
@pytest.mark.parametrize("options, message", [
    (dict(eccentricity=-0.1), r"eccentricity must be in \[0, 1\)"),
    (dict(eccentricity=1.0), r"eccentricity must be in \[0, 1\)"),
    (dict(eccentricity=math.nan), "eccentricity must be a finite number"),
    (dict(eccentricity="0.1"), "eccentricity must be a real number"),
    (dict(eccentricity=0.1, true_anomaly_deg=math.inf), "true_anomaly_deg must be a finite number"),
    (dict(eccentricity=0.1, true_anomaly_deg=400.0), r"true_anomaly_deg must be in \[-360, 360\]"),
    (dict(true_anomaly_deg=90.0), "true_anomaly_deg applies only to an eccentric orbit"),
    (dict(eccentricity=0.1, formulation="spherical"), "eccentricity > 0 needs formulation='cartesian'"),
    (dict(eccentricity=0.1, tether_mass_ratio=0.1), "eccentricity > 0 needs a massless tether"),
    (dict(eccentricity=0.5, gravity="exact", length_ratio=0.3, mass_fraction=0.5),
     r"length_ratio must be in \(0, 0.25\) at eccentricity=0.5"),
])
def test_validation(call, options, message):
    assert_every_entry_point_refuses(call, options, message)


def test_kernel_range_on_the_ellipse():
    """The integrator's range is checked for the release speed and tension it is given in ν: at apogee of e = 0.9
    dL̃/dν is 1/ν̇ ≈ 8 times L̃′₀, so the bound on L̃′₀ is that much lower than on the circle."""
    limit = kernel_limits(1e-10)["lp0"]
    Options().check_kernel_range(0.9 * limit, 1.0)
    with pytest.raises(ValueError, match="lp0 must be in") as error:
        Options(eccentricity=0.9, true_anomaly_deg=180.0).check_kernel_range(0.9 * limit, 1.0)
    assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match="atol must be at least"):
        Options(eccentricity=0.99, true_anomaly_deg=180.0, gravity="exact", length_ratio=1e-3, mass_fraction=0.5,
                atol=1e-151).check_kernel_range(1.0, 0.0)


# ---------------------------------------------------------------- the command line

ORBIT = ("--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "17.5", "--speed-mps", "5", "--step-deg", "30",
         "--json")


def test_cli_map_and_predict_on_an_ellipse(capsys):
    status, out, err = cli_in_this_process(["map", "--lp0", "1.8332", "--tension", "2.1891", "--step-deg", "30",
                                            "--eccentricity", "0.05", "--true-anomaly-deg", "90", "--json"], capsys)
    assert status == 0 and err == ""
    report = json.loads(out)
    want = tetherlib.deployment_map(1.8332, 2.1891, step_deg=30, eccentricity=0.05, true_anomaly_deg=90.0)
    assert report["average_deployment"] == want.average_deployment
    assert report["orbit"] == {"eccentricity": 0.05, "true_anomaly_deg": 90.0}
    # the same orbit by its perigee and eccentricity, or by its apsides
    e = orbit.eccentricity_of(500e3, 1900e3)
    by_apsides = json.loads(cli_in_this_process(["predict", "--perigee-km", "500", "--apogee-km", "1900",
                                                 "--true-anomaly-deg", "180", *ORBIT], capsys)[1])
    by_perigee = json.loads(cli_in_this_process(["predict", "--altitude-km", "500", "--eccentricity", repr(e),
                                                 "--true-anomaly-deg", "180", *ORBIT], capsys)[1])
    assert by_apsides["average_deployment"] == by_perigee["average_deployment"]
    assert by_apsides["orbit"]["apogee_km"] == pytest.approx(1900.0)
    # (L̃′₀, T̃₀) of the mean motion: the circular orbit of radius a, 1200 km up, gives the paper's pair
    mean_km = orbit.semi_major_altitude_m(500e3, e) / 1e3
    lp0, tension = tetherlib.to_nondimensional(mean_km * 1e3, 2850.0, 0.1, 17.5, 5.0)
    assert (by_apsides["lp0"], by_apsides["tension"]) == (lp0, tension)
    want = tetherlib.deployment_map(lp0, tension, step_deg=30, eccentricity=e, true_anomaly_deg=180.0)
    assert by_apsides["average_deployment"] == want.average_deployment
    period_min = 2 * math.pi / tetherlib.orbital_rate(mean_km * 1e3) / 60
    assert by_apsides["duration_min"]["max"] == pytest.approx(by_apsides["duration_orbits"]["max"] * period_min)
    # a circular predict is as it was: no orbit in its report
    circular = json.loads(cli_in_this_process(["predict", "--altitude-km", "1200", *ORBIT], capsys)[1])
    assert "orbit" not in circular


@pytest.mark.parametrize("args, message", [
    (["--altitude-km", "1200", "--eccentricity", "1"], r"--eccentricity must be in \[0, 1\)"),
    (["--altitude-km", "1200", "--eccentricity", "-0.1"], r"--eccentricity must be in \[0, 1\)"),
    (["--altitude-km", "80", "--eccentricity", "0.1"], "perigee altitude\\) must be at least 100 km"),
    (["--perigee-km", "80", "--apogee-km", "900"], "--perigee-km must be at least 100 km"),
    (["--perigee-km", "900", "--apogee-km", "800"], "--apogee-km must be at least --perigee-km"),
    (["--perigee-km", "900"], "--perigee-km and --apogee-km go together"),
    (["--length-km", "2"], "give --altitude-km"),
    (["--altitude-km", "1200", "--perigee-km", "800", "--apogee-km", "900"], "give --altitude-km"),
    (["--perigee-km", "800", "--apogee-km", "900", "--eccentricity", "0.1"], "--eccentricity goes with"),
    (["--altitude-km", "1200", "--true-anomaly-deg", "30"], "--true-anomaly-deg applies only to an eccentric"),
    (["--altitude-km", "1200", "--eccentricity", "0.1", "--true-anomaly-deg", "nan"], "--true-anomaly-deg"),
    (["--altitude-km", "1200", "--eccentricity", "0.1", "--tether-mass-kg", "1"], "needs a massless tether"),
])
def test_cli_bad_orbits_are_one_line(capsys, args, message):
    rest = [a for a in ORBIT if a not in ("--json",)]
    status, out, err = cli_in_this_process(["predict", *args, *rest], capsys)
    assert status == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert re.search(message, err), err


def test_cli_sweep_on_an_ellipse(tmp_path, capsys):
    out = tmp_path / "s.npz"
    status, _, err = cli_in_this_process(["sweep", "--lp0", "1,2", "--tension", "1", "--step-deg", "30",
                                          "--eccentricity", "0.1", "--true-anomaly-deg", "180", "--out", str(out),
                                          "--quiet", "--no-cache"], capsys)
    assert status == 0 and err == ""
    stored = tetherlib.Sweep.from_npz(out)
    assert stored.settings["eccentricity"] == 0.1 and stored.settings["true_anomaly_deg"] == 180.0
    want = tetherlib.deployment_map(2.0, 1.0, step_deg=30, eccentricity=0.1, true_anomaly_deg=180.0)
    assert stored.average_deployment[0, 1] == pytest.approx(want.average_deployment, abs=1e-12)


# ---------------------------------------------------------------- REBOUND: nothing held on the ellipse

@pytest.mark.parametrize("eccentricity, anomaly", [(0.1, 0.0), (0.1, 90.0), (0.05, 180.0)])
def test_rebound_agrees_with_the_eccentric_models(eccentricity, anomaly):
    """The centre of mass starts on the ellipse and is then free: exact gravity on the ellipse agrees with REBOUND
    to the level chapter 11 found on the circle (second order in ε), the linear model to first order."""
    eps, f = 3.76e-4, 0.3
    orbit_options = dict(eccentricity=eccentricity, true_anomaly_deg=anomaly)
    pitch, roll = np.array([30.0, -60.0, 0.0]), np.array([20.0, 45.0, 80.0])
    reference, outcome, duration = full_physics.rebound_attitudes(*STOPPING, pitch, roll, eps, f, **orbit_options)
    exact, exact_outcome = tetherlib.deploy_attitudes(*STOPPING, pitch, roll, gravity="exact", length_ratio=eps,
                                                      mass_fraction=f, **orbit_options, **TIGHT)
    linear, _ = tetherlib.deploy_attitudes(*STOPPING, pitch, roll, **orbit_options, **TIGHT)
    np.testing.assert_array_equal(outcome, exact_outcome)
    assert np.max(np.abs(exact - reference)) < 1e-9
    assert 1e-6 < np.max(np.abs(linear - reference)) < 3e-5
    circular = tetherlib.deploy_attitudes(*STOPPING, pitch, roll, **TIGHT)[0]
    assert np.max(np.abs(circular - reference)) > 1e-4  # the orbit matters more than the gravity model
    for k in range(pitch.size):
        run = trajectory(*STOPPING, pitch[k], roll[k], gravity="exact", length_ratio=eps, mass_fraction=f,
                         **orbit_options, **TIGHT)
        assert duration[k] == pytest.approx(run.time[-1], abs=1e-8)


# ---------------------------------------------------------------- the chapter's generators

def test_rule_coefficients_are_the_integrals():
    """The closed form of C, S against the integral that defines g(ν₀) (studies.eccentric_orbit)."""
    from scipy.integrate import quad

    from studies import eccentric_orbit

    for tension in (0.0, 0.5, 3.0):
        big_c, big_s, t_f = eccentric_orbit.rule_coefficients(tension)
        z = lambda t: (1 + tension) * math.cos(t - t_f) - tension  # noqa: E731
        assert z(0.0) == pytest.approx(0.0, abs=1e-12) and z(t_f) == pytest.approx(1.0)
        for nu in (0.0, 1.0, 2.5):
            g = math.cos(nu + t_f) + quad(lambda t: math.sin(nu + t) * z(t) ** 2, 0.0, t_f)[0]
            assert big_c * math.cos(nu) + big_s * math.sin(nu) == pytest.approx(g, abs=1e-12)


def test_full_deployment_rule_on_the_ellipse():
    """The orbit-normal IP stays the hardest (the grid's least full speed is its own), and the first-order shift of
    √(1 + 2T̃₀) predicts the measured one to O(e²)."""
    from studies import eccentric_orbit

    study = eccentric_orbit.rule_study((0.5,), (0.01, 0.02), (0.0, 135.0), step_deg=30, cache=False)
    np.testing.assert_allclose(study["grid"], study["normal"], atol=2e-6)
    measured, predicted = study["normal"][0], study["predicted"][0]
    assert np.all(np.abs(measured) > 2e-3)
    np.testing.assert_allclose(measured, predicted, atol=6 * 0.02**2)
    # the error of the first-order law is second order: four times larger for twice the e
    errors = np.abs(measured - predicted)
    assert np.all(errors[1] > 2.5 * errors[0])


def test_eccentricity_limit_of_the_paper_orbit():
    from studies import eccentric_orbit

    limit = eccentric_orbit.eccentricity_limit()
    perigee = (tetherlib.EARTH_RADIUS_M + 1200e3) * (1 - limit) - tetherlib.EARTH_RADIUS_M
    assert perigee == pytest.approx(orbit.PERIGEE_ALTITUDE_MIN_M)
