"""Exact (inverse-square) gravity: its equations, its symmetries, its API, and REBOUND as the independent truth."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import tetherlib
from conftest import assert_every_entry_point_refuses, cli_in_this_process
from tetherlib.core.equations import first_order_gravity, jacobi_integral_exact, rhs_cartesian, rhs_exact
from tetherlib.parameters import length_ratio, mass_fraction, to_nondimensional
from studies import full_physics
from tetherlib.sweeps import sweep
from tetherlib.trajectory import trajectory

STATES = [(0.3, -0.5, 0.4, 0.1, 0.2, -0.3), (0.9, 0.1, -0.2, -0.4, 0.05, 0.6), (-0.2, 0.7, 0.6, 0.3, -0.1, 0.2)]
STOPPING = (1.833, 3.83)  # Fig. 3's (L̃′₀, T̃₀): every IP stops, so final lengths carry the error
IPS = ([0.0, 30.0, -60.0, 60.0], [0.0, 20.0, 45.0, -30.0])


def naive_exact(state, tension, eps, f):
    """rhs_exact written directly from its definition (positions from the Earth; loses ~2 digits to cancellation)."""
    r = np.array(state[:3])
    v = np.array(state[3:])
    big_r = 1.0 / eps
    mu = big_r**3
    centre = np.array([big_r, 0.0, 0.0])

    def g(p):
        return -mu * p / np.linalg.norm(p) ** 3

    coriolis = -2.0 * np.cross([0.0, 0.0, 1.0], v)
    centrifugal = np.array([r[0], r[1], 0.0])
    acc = coriolis + centrifugal + g(centre + (1 - f) * r) - g(centre - f * r) - tension * r / np.linalg.norm(r)
    return np.concatenate([v, acc])


@pytest.mark.parametrize("f", [0.2, 0.5, 0.9])
def test_exact_rhs_matches_its_definition(f):
    for state in STATES:
        np.testing.assert_allclose(rhs_exact(state, 1.3, 0.0, 0.05, f), naive_exact(state, 1.3, 0.05, f),
                                   rtol=1e-11, atol=1e-11)


@pytest.mark.parametrize("f", [0.2, 0.5, 0.7])
def test_small_epsilon_limit_is_hill_plus_the_p2_term(f):
    """ε → 0 gives the linear rhs; the O(ε) remainder is the P₂ term; what is left after it is O(ε²)."""
    for state in STATES:
        linear = np.array(rhs_cartesian(state, 1.3, 0.2))
        residuals = []
        for eps in (1e-2, 1e-3, 1e-4):
            difference = np.array(rhs_exact(state, 1.3, 0.2, eps, f)) - linear
            np.testing.assert_array_equal(difference[:3], 0.0)
            assert np.max(np.abs(difference)) < 10 * eps
            residuals.append(np.max(np.abs(difference[3:] - first_order_gravity(state, eps, f))))
        # second order: the residual falls 100× per decade of ε (within rounding at the smallest ε)
        assert residuals[1] == pytest.approx(residuals[0] / 100, rel=0.05)
        assert residuals[2] == pytest.approx(residuals[1] / 100, rel=0.05)
    if f == 0.5:  # equal bodies: no first-order term
        assert first_order_gravity(STATES[0], 1e-2, 0.5) == (0.0, 0.0, 0.0)


def test_jacobi_integral_conserved_with_exact_gravity():
    run = trajectory(2.0, 1.0, 30.0, 20.0, rtol=1e-12, atol=1e-14, gravity="exact", length_ratio=0.02,
                     mass_fraction=0.3)
    jacobi = np.array([jacobi_integral_exact(tuple(row), 1.0, 0.02, 0.3) for row in run.state])
    assert run.steps > 20
    assert np.ptp(jacobi) < 1e-9 * max(1.0, np.max(np.abs(jacobi)))


def test_linear_gravity_bit_for_bit_the_default():
    for lp0, tension in ((2.0, 1.0), (0.6, 0.4)):
        default = tetherlib.deployment_map(lp0, tension, step_deg=15)
        linear = tetherlib.deployment_map(lp0, tension, step_deg=15, gravity="linear")
        for name in ("final_length", "outcome", "steps", "duration", "end_pitch_rate", "end_roll_rate"):
            np.testing.assert_array_equal(getattr(linear, name), getattr(default, name))
    a = trajectory(2.0, 1.0, 30.0, 20.0)
    b = trajectory(2.0, 1.0, 30.0, 20.0, gravity="linear")
    np.testing.assert_array_equal(a.state, b.state)


@pytest.mark.parametrize("f", [0.2, 0.5])
def test_map_symmetries_that_hold(f):
    """φ₀ → −φ₀ holds for exact gravity; θ₀ = −90° ≡ +90° only for equal bodies (else both rows are run)."""
    for lp0, tension in (STOPPING, (0.6, 0.4)):
        options = dict(step_deg=30, gravity="exact", length_ratio=0.03, mass_fraction=f)
        reduced = tetherlib.deployment_map(lp0, tension, **options)
        full = tetherlib.deployment_map(lp0, tension, use_symmetry=False, **options)
        for name in ("final_length", "outcome", "duration", "end_pitch_deg", "end_roll_deg", "end_pitch_rate",
                     "end_roll_rate"):
            np.testing.assert_allclose(getattr(reduced, name), getattr(full, name), rtol=1e-9, atol=1e-9,
                                       equal_nan=True)


def test_flip_of_the_tether_swaps_the_bodies():
    """θ₀ → θ₀ + 180° is r → −r (bodies swapped, f → 1 − f), then z → −z.

    So θ₀ = −90° with f is θ₀ = +90° with 1 − f and φ₀ reversed.
    """
    options = dict(step_deg=30, use_symmetry=False, gravity="exact", length_ratio=0.04)
    one = tetherlib.deployment_map(*STOPPING, mass_fraction=0.2, **options)
    other = tetherlib.deployment_map(*STOPPING, mass_fraction=0.8, **options)
    assert one.stopped_count == one.count
    np.testing.assert_allclose(one.final_length[0], other.final_length[-1][::-1], rtol=1e-8)
    np.testing.assert_allclose(one.duration[0], other.duration[-1][::-1], rtol=1e-8)
    # within one map the two rows differ off the poles: θ₀ = ±90° is no symmetry for unequal bodies
    assert np.max(np.abs(one.final_length[0] - one.final_length[-1])) > 1e-4


def test_exact_gravity_far_closer_to_rebound_and_error_scaling():
    """Linear error ∝ ε (1 − 2f) for unequal bodies and ∝ ε² for equal ones; exact far better, O(ε²)."""
    lengths = np.geomspace(1e3, 300e3, 5)
    result = full_physics.error_scaling(*STOPPING, *IPS, lengths, 1200e3, [0.2, 0.35, 0.5])
    unequal, other, equal = result["slope_linear"]
    assert unequal == pytest.approx(1.0, abs=0.05)
    assert other == pytest.approx(1.0, abs=0.05)
    assert equal == pytest.approx(2.0, abs=0.1)
    # ∝ (m_B − m_A)/M = 1 − 2f: 0.6 against 0.3
    np.testing.assert_allclose(result["linear_error"][0] / result["linear_error"][1], 2.0, rtol=0.02)
    # where the bodies are unequal, exact gravity is far closer (its residual is the centre of mass's own
    # perturbation, second order in ε)
    assert np.all(result["exact_error"][:2] < 1e-2 * result["linear_error"][:2])
    assert result["slope_exact"][0] > 1.7


def test_rebound_events_are_located():
    """REBOUND's end event is a root: L′ ≈ 0 at a stop; its time matches the exact model's."""
    eps, f = 0.01, 0.3
    final_length, outcome, final_time = full_physics.rebound_deploy(*STOPPING, 30.0, 20.0, eps, f)
    run = trajectory(*STOPPING, 30.0, 20.0, rtol=1e-12, atol=1e-14, gravity="exact", length_ratio=eps,
                     mass_fraction=f)
    assert outcome == run.outcome == tetherlib.STOPPED
    assert final_time == pytest.approx(run.time[-1], abs=1e-6)
    assert final_length == pytest.approx(run.final_length, abs=1e-6)
    full = full_physics.rebound_deploy(5.0, 1.0, 0.0, 0.0, eps, f)
    assert full[1] == tetherlib.FULL
    exact_full = trajectory(5.0, 1.0, 0.0, 0.0, rtol=1e-12, atol=1e-14, gravity="exact", length_ratio=eps,
                            mass_fraction=f)
    assert full[2] == pytest.approx(exact_full.time[-1], abs=1e-6)


def test_paper_body_masses():
    light, heavy = full_physics.paper_body_masses(10.0)
    assert light + heavy == pytest.approx(70.0)
    assert light * heavy / 70.0 == pytest.approx(10.0)
    assert full_physics.placements(17.5) == {"equal bodies": 0.5}
    with pytest.raises(ValueError, match="mass_kg"):
        full_physics.paper_body_masses(20.0)


def test_exact_sweep_matches_maps_and_has_its_own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    lp0, tension = np.array([0.6, 1.5]), np.array([0.4])
    options = dict(gravity="exact", length_ratio=0.04, mass_fraction=0.2)
    linear = sweep(lp0, tension, step_deg=30, progress=False)
    exact = sweep(lp0, tension, step_deg=30, progress=False, **options)
    again = sweep(lp0, tension, step_deg=30, progress=False, **options)  # from the cache
    for j, speed in enumerate(lp0):
        one = tetherlib.deployment_map(speed, 0.4, step_deg=30, **options)
        assert exact.average_deployment[0, j] == pytest.approx(one.average_deployment, abs=1e-12)
    assert np.max(np.abs(exact.average_deployment - linear.average_deployment)) > 1e-3
    np.testing.assert_array_equal(again.average_deployment, exact.average_deployment)


@pytest.mark.parametrize("call", ["map", "trajectory", "sweep", "attitudes"])
@pytest.mark.parametrize("options, message", [
    (dict(gravity="newton"), "gravity must be one of linear, exact"),
    (dict(gravity="exact", mass_fraction=0.5), "length_ratio is required"),
    (dict(gravity="exact", length_ratio=0.01), "mass_fraction is required"),
    (dict(gravity="exact", length_ratio=0.5, mass_fraction=0.5), r"length_ratio must be in \(0, 0.5\)"),
    (dict(gravity="exact", length_ratio=math.nan, mass_fraction=0.5), "length_ratio must be a finite"),
    (dict(gravity="exact", length_ratio=0.01, mass_fraction=1.0), r"mass_fraction must be in \(0, 1\)"),
    (dict(gravity="exact", length_ratio=0.01, mass_fraction=0.5, formulation="spherical"), "formulation"),
    (dict(length_ratio=0.01), "length_ratio applies only to gravity='exact'"),
    (dict(mass_fraction=0.3), "mass_fraction applies only"),
])
def test_validation(call, options, message):
    assert_every_entry_point_refuses(call, options, message)


PREDICT = ("predict", "--altitude-km", "1200", "--tension-mN", "100", "--speed-mps", "5", "--step-deg", "30")


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tetherlib", *PREDICT, *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_exact_gravity_matches_library():
    out = cli("--length-km", "100", "--gravity", "exact", "--mass-a-kg", "57.9", "--mass-b-kg", "12.1", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    eps, f = length_ratio(1200e3, 100e3), mass_fraction(57.9, 12.1)
    lp0, tension = to_nondimensional(1200e3, 100e3, 0.1, 57.9 * 12.1 / 70.0, 5.0)
    expected = tetherlib.deployment_map(lp0, tension, step_deg=30, gravity="exact", length_ratio=eps,
                                        mass_fraction=f)
    assert report["gravity"] == {"model": "exact", "length_ratio": eps, "mass_fraction": f}
    assert report["average_deployment"] == pytest.approx(expected.average_deployment, abs=1e-12)


@pytest.mark.parametrize("args, name", [
    (("--length-km", "3", "--gravity", "exact", "--mass-kg", "10"), "--mass-a-kg"),
    (("--length-km", "3", "--gravity", "exact", "--mass-a-kg", "10"), "--mass-b-kg"),
    (("--length-km", "3", "--gravity", "exact", "--mass-a-kg", "-1", "--mass-b-kg", "3"), "--mass-a-kg"),
    (("--length-km", "5000", "--gravity", "exact", "--mass-a-kg", "1", "--mass-b-kg", "3"), "--length-km"),
    (("--length-km", "3", "--gravity", "newton", "--mass-kg", "10"), "--gravity"),
])
def test_cli_errors(args, name, capsys):
    status, stdout, stderr = cli_in_this_process((*PREDICT, *args), capsys)
    assert status == 2
    assert stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]


def test_compiled_tether_force_matches_the_python_callback():
    """REBOUND with the tether force as a compiled C function gives the Python callback's runs, bit for bit
    (the same arithmetic in the same order): stops and full deployments, equal and unequal bodies."""
    cases = [(*STOPPING, 30.0, 20.0, 0.01, 0.3), (*STOPPING, -60.0, 45.0, 0.05, 0.5),
             (5.0, 1.0, 0.0, 0.0, 0.01, 0.3), (1.2, 0.3, 45.0, -45.0, 0.02, 0.8)]
    outcomes = set()
    for case in cases:
        compiled = full_physics.rebound_deploy(*case)
        python = full_physics.rebound_deploy(*case, force="python")
        assert compiled == python
        outcomes.add(compiled[1])
    assert outcomes == {tetherlib.STOPPED, tetherlib.FULL}
    # and through the worker processes of a map's IPs
    pitch, roll = np.repeat([-60.0, 0.0, 45.0, 80.0], 9), np.tile(np.linspace(-80.0, 80.0, 9), 4)
    compiled = full_physics.rebound_attitudes(*STOPPING, pitch, roll, 0.01, 0.3)
    python = full_physics.rebound_attitudes(*STOPPING, pitch[:6], roll[:6], 0.01, 0.3, force="python")
    for a, b in zip(compiled, python):
        np.testing.assert_array_equal(a[:6], b)
    with pytest.raises(ValueError, match="force must be one of compiled, python"):
        full_physics.rebound_deploy(*cases[0], force="c")


def test_compiled_force_reads_rebounds_own_layout():
    """The compiled force takes its field offsets from rebound's ctypes structures, and a tether pulls the
    bodies towards each other with the two accelerations it is given (one evaluation, against the formula)."""
    import rebound

    from studies import rebound_force

    words = rebound_force._layout()
    assert words["particle.x"] * 8 == rebound.Particle.x.offset
    assert words["particle.az"] * 8 == rebound.Particle.az.offset
    assert words["simulation._particles"] * 8 == rebound.Simulation._particles.offset
    sim = rebound.Simulation()
    sim.add(m=1.0)
    sim.add(m=0.0, x=10.0, y=1.0, z=2.0)
    sim.add(m=0.0, x=7.0, y=5.0, z=2.0)  # A − B = (3, −4, 0): length 5
    rebound_force.attach(sim, 2.0, 0.5)
    import ctypes

    force = ctypes.CFUNCTYPE(None, ctypes.c_void_p)(rebound_force.tether_force_address())
    force(ctypes.addressof(sim))
    a, b = sim.particles[1], sim.particles[2]
    assert (a.ax, a.ay, a.az) == pytest.approx((-2.0 * 0.6, 2.0 * 0.8, 0.0), abs=1e-15)
    assert (b.ax, b.ay, b.az) == pytest.approx((0.5 * 0.6, -0.5 * 0.8, 0.0), abs=1e-15)
    with pytest.raises(ValueError, match="3 particles"):
        rebound_force.attach(rebound.Simulation(), 1.0, 1.0)


def test_threshold_scans_take_their_length_range(tmp_path, monkeypatch):
    """The tether-length scans search only the range they are given: with ``lowest_altitude_m`` every
    placement stops where its lower body would reach that altitude (L_f = (h − h_min)/f)."""
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    assert full_physics.longest_tether_m(1200e3, 0.5, 100e3) == pytest.approx(2200e3)
    with pytest.raises(ValueError, match="lowest_altitude_m"):
        full_physics.longest_tether_m(1200e3, 0.5, 1300e3)
    rows = full_physics.mission_thresholds(30.0, refinements=1, lowest_altitude_m=100e3)
    default = full_physics.mission_thresholds(30.0, refinements=1)
    assert {row["longest_m"] for row in default} == {3000e3}
    for row in rows:
        longest = min(full_physics.longest_tether_m(1200e3, row["mass_fraction"], 100e3), 3000e3)
        assert row["longest_m"] == pytest.approx(longest)
        for name in ("ad_length_m", "pfd_length_m"):
            assert not row[name] > longest
    unequal = [row for row in rows if row["mass_fraction"] > 0.5][:1]
    measured = full_physics.rebound_thresholds(unequal, 30.0, refinements=1, lowest_altitude_m=100e3)
    assert all(not value > unequal[0]["longest_m"] for value in measured[0].values())
