"""Velocity-dependent deployer friction T = T₀ + k L̇² (chapter 08_friction, studies.friction)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import lambertw

import tetherlib
from tetherlib import cli
from studies import friction, paper

L0 = tetherlib.INITIAL_LENGTH


# ---------------------------------------------------------------- k = 0 is the paper, bit for bit

def test_zero_drag_reproduces_the_paper_bit_for_bit():
    for configuration in paper.TABLE_1:
        lp0, tension = configuration.nondimensional
        plain = tetherlib.deployment_map(lp0, tension)
        zero = tetherlib.deployment_map(lp0, tension, drag=0.0)
        for name in ("final_length", "outcome", "steps"):
            np.testing.assert_array_equal(getattr(zero, name), getattr(plain, name))
        # Table 1's PFD to the printed two decimals.
        assert round(zero.full_deployment, 2) == configuration.paper_pfd
    lp0, tension = paper.log_axes(3)
    plain, zero = (tetherlib.sweep(lp0, tension, 30.0, cache=False, progress=False, **extra)
                   for extra in ({}, {"drag": 0.0}))
    np.testing.assert_array_equal(zero.average_deployment, plain.average_deployment)
    np.testing.assert_array_equal(zero.full_deployment, plain.full_deployment)


# ---------------------------------------------------------------- monotone in k

@pytest.mark.parametrize("row", [2, 4, 5, 6, 8])
def test_ad_and_pfd_fall_monotonically_with_drag(row):
    lp0, tension = paper.TABLE_1[row].nondimensional
    maps = [tetherlib.deployment_map(lp0, tension, drag=k) for k in (0.0, 0.03, 0.1, 0.3, 1.0, 3.0)]
    ad = np.array([m.average_deployment for m in maps])
    pfd = np.array([m.full_deployment for m in maps])
    # strictly falling once below 100 % (Fig. 11's design stays at 100 % for small k)
    assert np.all(np.diff(ad) <= 0) and np.all(np.diff(ad[ad < 100.0]) < 0) and ad[-1] < ad[0]
    assert np.all(np.diff(pfd) <= 0) and pfd[-1] < pfd[0]
    # ... and so does every single IP's final length (measured, not a theorem).
    lengths = np.array([m.final_length for m in maps])
    assert np.all(np.diff(lengths, axis=0) <= 1e-12)


# ---------------------------------------------------------------- closed forms on the polar IP

def lambert_final_length(lp0, tension, drag, initial_length=L0):
    """Independent transcription: L = (1 + W₀(z))/(2k) − T₀, z = (2k²L'₀² + u₀)e^{u₀}, u₀ = 2k(L₀ + T₀) − 1."""
    u0 = 2 * drag * (initial_length + tension) - 1
    z = (2 * drag**2 * lp0**2 + u0) * math.exp(u0)
    return min(1.0, (1 + lambertw(z).real) / (2 * drag) - tension)


@pytest.mark.parametrize("lp0, tension, drag", [(1.2, 0.5, 0.3), (1.5, 1.0, 1.0), (0.8, 0.2, 0.1),
                                                (2.0, 3.0, 2.0), (1.0, 0.5, 0.03), (3.0, 1.0, 0.2)])
def test_polar_final_length_with_drag(lp0, tension, drag):
    closed = friction.polar_final_length_with_drag(lp0, tension, drag)
    assert closed == pytest.approx(lambert_final_length(lp0, tension, drag), abs=1e-11)
    run = tetherlib.trajectory(lp0, tension, 20.0, 90.0, rtol=1e-12, atol=1e-14, drag=drag)
    assert run.final_length == pytest.approx(closed, abs=1e-10)
    # The generalisation is not the constant-tension formula any more ...
    assert closed < tetherlib.polar_final_length(lp0, tension, L0) or closed == 1.0
    # ... but goes back to it as k → 0.
    assert friction.polar_final_length_with_drag(lp0, tension, 1e-12) == pytest.approx(
        tetherlib.polar_final_length(lp0, tension, L0), abs=1e-10)


def test_full_deployment_speed_with_drag():
    tension = np.array([0.0, 0.1, 1.0, 2.189, 10.0, 220.0])
    np.testing.assert_allclose(friction.full_deployment_speed_with_drag(tension, 0.0),
                               np.sqrt((1 - L0) * (1 + L0 + 2 * tension)), rtol=1e-15)
    for drag in (1e-7, 1e-3, 0.04, 0.3, 1.0, 5.0):
        # L0 → 0: (T/k)(e^{2k} − 1) + (1 + (2k − 1)e^{2k})/(2k²).
        k = drag
        explicit = np.sqrt(tension / k * math.expm1(2 * k) + (1 + (2 * k - 1) * math.exp(2 * k)) / (2 * k * k))
        if k >= 1e-3:  # the explicit form cancels catastrophically for small k; the library's does not
            np.testing.assert_allclose(friction.full_deployment_speed_with_drag(tension, drag, 1e-14), explicit,
                                       rtol=1e-8)
        else:  # first order in k: L'0² grows by 2k(T0 + 2/3) (T0 < 1e3 here)
            np.testing.assert_allclose(friction.full_deployment_speed_with_drag(tension, drag, 1e-14) ** 2,
                                       1 + 2 * tension + 2 * k * (tension + 2 / 3), rtol=1e-12)
        for t in (0.1, 1.0, 10.0):
            speed = friction.full_deployment_speed_with_drag(t, drag)
            assert friction.polar_final_length_with_drag(speed * (1 + 1e-9), t, drag) == 1.0
            assert friction.polar_final_length_with_drag(speed * (1 - 1e-6), t, drag) < 1.0
    assert friction.full_deployment_speed_with_drag(1.0, 0.3) > friction.full_deployment_speed_with_drag(1.0, 0.0)
    # large k: ≈ e^k √((T0 + 1)/k), relative correction ≈ −1/(4k(T0 + 1))
    for t in (0.1, 1.0, 10.0):
        k = 20.0
        assert friction.full_deployment_speed_with_drag(t, k) == pytest.approx(
            math.exp(k) * math.sqrt((t + 1) / k), rel=1.2 / (4 * k * (t + 1)))


@pytest.mark.parametrize("drag", [0.0, 0.3, 1.0])
def test_pfd_is_100_exactly_above_the_polar_speed(drag):
    lp0, tension = np.geomspace(0.3, 12.0, 9), np.geomspace(0.1, 30.0, 9)
    result = tetherlib.sweep(lp0, tension, 10.0, drag=drag, cache=False, progress=False)
    speed = friction.full_deployment_speed_with_drag(tension, drag)
    predicted = lp0[None, :] >= speed[:, None]
    np.testing.assert_array_equal(result.full_deployment >= 100.0, predicted)
    assert predicted.any() and not predicted.all()


# ---------------------------------------------------------------- energy

def test_energy_balance():
    tension = 0.9
    run = tetherlib.trajectory(1.6, tension, 15.0, 25.0, rtol=1e-11, atol=1e-13, drag=0.4, max_step=0.005)
    change, dissipated = friction.energy_balance(run, tension, 0.4)
    np.testing.assert_allclose(change, -dissipated, atol=2e-5)
    assert dissipated[-1] > 0.05 and np.all(np.diff(dissipated) >= 0)
    still = tetherlib.trajectory(1.6, tension, 15.0, 25.0, rtol=1e-11, atol=1e-13)
    change, dissipated = friction.energy_balance(still, tension, 0.0)
    assert np.max(np.abs(change)) < 1e-8 and np.all(dissipated == 0)


# ---------------------------------------------------------------- SciPy on Eqs. (4)–(6) with T = T0 + k L'^2

def paper_equations(t, y, tension, drag):
    """Eqs. (4)–(6) (with 3cos²θ in Eq. 6), tension T̃₀ + k̃L̃′², transcribed independently of tetherlib."""
    length, rate, theta, dtheta, phi, dphi = y
    w = dtheta + 1.0
    return [rate,
            length * (w**2 * np.cos(phi) ** 2 + dphi**2 + 3 * np.cos(theta) ** 2 * np.cos(phi) ** 2 - 1)
            - (tension + drag * rate**2),
            dtheta,
            2 * w * dphi * np.tan(phi) - 2 * rate / length * w - 3 * np.cos(theta) * np.sin(theta),
            dphi,
            -2 * rate / length * dphi - (w**2 + 3 * np.cos(theta) ** 2) * np.cos(phi) * np.sin(phi)]


def scipy_final_length(lp0, tension, drag, pitch_deg, roll_deg):
    stopped = lambda t, y, *a: y[1]  # noqa: E731
    stopped.terminal, stopped.direction = True, -1
    full = lambda t, y, *a: y[0] - 1.0  # noqa: E731
    full.terminal, full.direction = True, 1
    y0 = [L0, lp0, math.radians(pitch_deg), 0.0, math.radians(roll_deg), 0.0]
    solution = solve_ivp(paper_equations, (0, 100), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                         events=(stopped, full), args=(tension, drag), dense_output=True)
    return (1.0 if solution.t_events[1].size else solution.y[0, -1]), solution


@pytest.mark.parametrize("lp0, tension, drag, pitch_deg, roll_deg", [
    (1.4664, 1.0943, 0.33, 0.0, 0.0), (1.4664, 1.0943, 0.33, 40.0, 30.0), (1.8332, 2.1887, 1.0, -30.0, 60.0),
    (1.1, 1.0943, 0.1, 70.0, -20.0), (2.5, 1.0, 3.0, -80.0, 10.0)])
def test_agrees_with_scipy_on_the_paper_equations(lp0, tension, drag, pitch_deg, roll_deg):
    expected, solution = scipy_final_length(lp0, tension, drag, pitch_deg, roll_deg)
    for formulation in ("cartesian", "spherical"):
        run = tetherlib.trajectory(lp0, tension, pitch_deg, roll_deg, rtol=1e-11, atol=1e-13, drag=drag,
                                   formulation=formulation)
        assert run.final_length == pytest.approx(expected, abs=1e-7)
        middle = run.time[run.time.size // 2]
        reference = solution.sol(middle)
        assert run.length[run.time.size // 2] == pytest.approx(reference[0], abs=1e-7)
        assert run.length_rate[run.time.size // 2] == pytest.approx(reference[1], abs=1e-7)


# ---------------------------------------------------------------- realistic k

def test_crossover_drag_two_routes_agree():
    configuration = paper.TABLE_1[5]  # 50 mN, 17.5 kg, 4 m/s
    speed = 5.0
    k = friction.crossover_drag_kgpm(configuration.tension_N, speed)
    assert k == pytest.approx(0.05 / 25)
    lp0, tension = configuration.nondimensional
    crossover_lp = speed / (tetherlib.orbital_rate(configuration.altitude_m) * configuration.length_m)
    assert friction.crossover_drag(tension, crossover_lp) == pytest.approx(
        tetherlib.to_nondimensional_drag(k, configuration.length_m, configuration.mass_kg), rel=1e-13)
    # At v* the speed-dependent part equals T0.
    assert k * speed**2 == pytest.approx(configuration.tension_N)


def test_configurations_with_drag():
    rows = friction.configurations_with_drag(paper.TABLE_1, 5.0, step_deg=10.0)
    for row in rows:
        c = row.configuration
        assert row.drag == pytest.approx(c.tension_N / 25 * c.length_m / c.mass_kg)
        assert row.quadratic.average_deployment < row.constant.average_deployment
        # constant friction at T0 is optimistic, constant friction at the separation speed pessimistic, per IP
        assert np.all(row.initial_friction.final_length <= row.quadratic.final_length + 1e-12)
        assert np.all(row.quadratic.final_length <= row.constant.final_length + 1e-12)
        assert row.initial_friction.tension == pytest.approx(row.tension + row.drag * row.lp0**2)
        assert row.speed_quadratic_mps > row.speed_constant_mps
    # Section IV: 5 m/s deploys every IP of the 50 mN, 17.5 kg design, 4 m/s does not.
    assert 4.0 < rows[8].speed_constant_mps < 5.0
    assert rows[8].constant.full_deployment == 100.0 and rows[8].quadratic.full_deployment < 100.0


# ---------------------------------------------------------------- command line

def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "tetherlib", *args], capture_output=True, text=True, timeout=300)


def test_cli_map_and_predict_with_drag():
    out = run_cli("map", "--lp0", "1.4664", "--tension", "1.0943", "--drag", "0.5", "--step-deg", "10", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    expected = tetherlib.deployment_map(1.4664, 1.0943, step_deg=10, drag=0.5)
    assert report["drag"] == 0.5
    assert report["average_deployment"] == expected.average_deployment
    assert report["full_deployment"] == expected.full_deployment
    assert report["average_deployment"] < tetherlib.deployment_map(1.4664, 1.0943, step_deg=10).average_deployment

    out = run_cli("predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "50", "--mass-kg",
                  "17.5", "--speed-mps", "5", "--drag-kgpm", "0.002", "--step-deg", "10", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.05, 17.5, 5.0)
    drag = tetherlib.to_nondimensional_drag(0.002, 2850.0, 17.5)
    expected = tetherlib.deployment_map(lp0, tension, step_deg=10, drag=drag)
    assert report["drag"] == pytest.approx(drag, rel=1e-15)
    assert report["average_deployment"] == expected.average_deployment
    assert report["full_deployment"] == expected.full_deployment
    assert report["inputs"]["drag_kgpm"] == 0.002


def test_cli_sweep_with_drag(tmp_path, capsys):
    target = tmp_path / "drag.npz"
    assert cli.main(["sweep", "--lp0", "0.5:3:3:log", "--tension", "0.5,2", "--drag", "0.3", "--step-deg", "30",
                     "--out", str(target), "--quiet", "--no-cache"]) == 0
    stored = tetherlib.Sweep.from_npz(target)
    expected = tetherlib.sweep(np.geomspace(0.5, 3, 3), [0.5, 2.0], 30.0, drag=0.3, cache=False, progress=False)
    np.testing.assert_array_equal(stored.average_deployment, expected.average_deployment)
    np.testing.assert_array_equal(stored.full_deployment, expected.full_deployment)
    assert stored.settings["drag"] == 0.3


@pytest.mark.parametrize("argv", [
    ["map", "--lp0", "1", "--tension", "1", "--drag", "-0.5"],
    ["map", "--lp0", "1", "--tension", "1", "--drag", "nan"],
    ["map", "--lp0", "1", "--tension", "1", "--drag", "abc"],
    ["sweep", "--lp0", "1,2", "--tension", "1", "--drag", "-1", "--out", "x.npz", "--quiet", "--no-cache"],
    ["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "50", "--mass-kg", "17.5",
     "--speed-mps", "5", "--drag-kgpm", "-0.002"],
    ["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "50", "--mass-kg", "17.5",
     "--speed-mps", "5", "--drag-kgpm", "inf"],
])
def test_cli_rejects_bad_drag_with_one_line(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = cli.main(argv)
    except SystemExit as exit_:  # argparse usage errors
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "drag" in err
    assert not list(tmp_path.iterdir())


def test_cli_bad_drag_as_a_user_sees_it():
    out = run_cli("map", "--lp0", "1", "--tension", "1", "--drag", "-1")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == "tetherlib map: error: --drag must be in [0, inf), got -1.0\n"


# ---------------------------------------------------------------- bad inputs to the library

@pytest.mark.parametrize("call, name", [
    (lambda: tetherlib.deployment_map(1.0, 1.0, drag=-0.1), "drag"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, drag=math.nan), "drag"),
    (lambda: tetherlib.sweep([1.0], [1.0], 30.0, drag=math.inf, cache=False, progress=False), "drag"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0, 0, drag=math.nan), "drag"),
    (lambda: tetherlib.deploy_attitudes(1.0, 1.0, [0.0], [0.0], drag=-1), "drag"),
    (lambda: tetherlib.to_nondimensional_drag(math.nan, 100, 10), "drag_kgpm"),
    (lambda: friction.polar_final_length_with_drag(1.0, 1.0, -1.0), "drag"),
    (lambda: friction.polar_final_length_with_drag(0.0, 1.0, 0.1), "lp0"),
    (lambda: friction.full_deployment_speed_with_drag(1.0, math.nan), "drag"),
    (lambda: friction.full_deployment_speed_with_drag([1.0, -1.0], 0.1), "tension"),
    (lambda: friction.polar_speed_squared(0.5, 1.0, 1.0, 0.1, initial_length=1.5), "initial_length"),
    (lambda: friction.crossover_drag_kgpm(0.05, 0.0), "speed_mps"),
    (lambda: friction.crossover_drag(math.inf, 1.0), "tension"),
    (lambda: friction.configurations_with_drag(paper.TABLE_1, -5.0), "crossover_speed_mps"),
])
def test_bad_inputs_raise_one_line(call, name):
    with pytest.raises(ValueError) as error:
        call()
    message = str(error.value)
    assert "\n" not in message and message.startswith(name)
