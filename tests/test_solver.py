"""The integrator against invariants, closed forms, symmetry and SciPy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tetherlib
from tetherlib import FAILED, FULL, STOPPED
from tetherlib.core.equations import jacobi_integral, jacobi_integral_cartesian

FORMS = ["cartesian", "spherical"]


@pytest.mark.parametrize("formulation", FORMS)
@pytest.mark.parametrize("pitch_deg, roll_deg", [(0, 0), (35, -20), (-60, 45), (80, 10)])
def test_jacobi_integral_is_conserved(formulation, pitch_deg, roll_deg):
    tension = 1.3
    run = tetherlib.trajectory(1.2, tension, pitch_deg, roll_deg, rtol=1e-11, atol=1e-13,
                               formulation=formulation, initial_length=1e-3)
    spherical = np.column_stack([run.length, run.length_rate, run.pitch, run.pitch_rate,
                                 run.roll, run.roll_rate])
    jacobi = np.array([jacobi_integral(tuple(row), tension) for row in spherical])
    if formulation == "cartesian":
        native = np.array([jacobi_integral_cartesian(tuple(row), tension) for row in run.state])
        np.testing.assert_allclose(native, jacobi, atol=1e-12)
    assert run.steps > 10
    assert np.max(np.abs(jacobi - jacobi[0])) < 1e-8


def test_drag_dissipates_at_the_rate_k_Lp_cubed():
    # dJ/dt = −k̃ L̃'³ with T = T̃0 + k̃ L̃'²: the integral of the loss matches the change in J.
    tension, drag = 0.8, 0.5
    run = tetherlib.trajectory(1.5, tension, 10, 20, rtol=1e-11, atol=1e-13, drag=drag, max_step=0.005)
    spherical = np.column_stack([run.length, run.length_rate, run.pitch, run.pitch_rate, run.roll, run.roll_rate])
    jacobi = np.array([jacobi_integral(tuple(row), tension) for row in spherical])
    loss = np.concatenate([[0.0], np.cumsum(np.diff(run.time) * 0.5 * (
        drag * run.length_rate[1:] ** 3 + drag * run.length_rate[:-1] ** 3))])
    np.testing.assert_allclose(jacobi - jacobi[0], -loss, atol=2e-5)
    assert abs(jacobi[-1] - jacobi[0]) > 1e-2  # the loss is not negligible


@pytest.mark.parametrize("formulation", FORMS)
def test_terminal_events_are_located_exactly(formulation):
    stopped = tetherlib.trajectory(1.0, 2.0, 20, 30, formulation=formulation)
    assert stopped.outcome == STOPPED
    assert abs(stopped.length_rate[-1]) < 1e-9
    assert stopped.length_rate[-2] > 0
    assert stopped.final_length == pytest.approx(stopped.length[-1], abs=1e-12)
    full = tetherlib.trajectory(3.0, 1.0, 0, 0, formulation=formulation)
    assert full.outcome == FULL and full.final_length == 1.0
    assert full.length[-1] == pytest.approx(1.0, abs=1e-12)
    assert full.length[-2] < 1.0


@pytest.mark.parametrize("formulation", FORMS)
def test_polar_attitudes_match_closed_form(formulation):
    """At φ0 = ±90° the tether lies on the orbit normal: L'' = −L − T̃0 (see polar_final_length)."""
    for lp0, tension in [(0.5, 0.3), (1.2, 2.0), (2.0, 1.5), (1.0, 0.05), (4.0, 10.0)]:
        result = tetherlib.deployment_map(lp0, tension, step_deg=15, rtol=1e-10, atol=1e-12,
                                          formulation=formulation, use_symmetry=False)
        expected = tetherlib.polar_final_length(lp0, tension, result.initial_length)
        polar = result.final_length[:, [0, -1]]
        assert np.all(result.outcome[:, [0, -1]] != FAILED)
        np.testing.assert_allclose(polar, expected, atol=1e-9)


@pytest.mark.parametrize("formulation", FORMS)
def test_symmetry_shortcut_equals_full_computation(formulation):
    kwargs = dict(step_deg=10, rtol=1e-9, atol=1e-11, formulation=formulation)
    for lp0, tension in [(1.4664, 1.0943), (1.0, 2.5)]:
        reduced = tetherlib.deployment_map(lp0, tension, **kwargs)
        full = tetherlib.deployment_map(lp0, tension, use_symmetry=False, **kwargs)
        # φ0 → −φ0 is exact in floating point: columns mirror bit for bit.
        np.testing.assert_array_equal(full.final_length, full.final_length[:, ::-1])
        # θ0 = −90° and +90° are one physical state (period π in θ): equal to the tolerance.
        np.testing.assert_allclose(full.final_length[0], full.final_length[-1], atol=1e-7)
        np.testing.assert_allclose(reduced.final_length, full.final_length, atol=1e-7)
        # Every IP but the filled ones (φ0 < 0, θ0 = −90°) is computed identically.
        np.testing.assert_array_equal(reduced.final_length[1:, 9:], full.final_length[1:, 9:])


@pytest.mark.parametrize("options", [{}, {"formulation": "spherical"},
                                     {"gravity": "exact", "length_ratio": 0.02, "mass_fraction": 0.3}])
def test_end_attitudes_spread_by_symmetry_are_those_of_the_grid_end_states(options):
    """The map's end attitudes (worked out per trajectory, spread by the mirror and the fold, on first read)
    equal, bit for bit, end_attitude on every IP's end state, each flipped as its symmetry says."""
    from tetherlib.end_attitude import end_attitude

    result = tetherlib.deployment_map(1.4664, 1.0943, step_deg=10, rtol=1e-6, atol=1e-9, **options)
    end_state, reduced, angles = result._end_states
    source = reduced.source
    mirrored = reduced.task_roll_deg[source] != angles[None, :]
    folded = reduced.task_pitch_deg[source] != angles[:, None]
    assert mirrored.any() and folded.any() == ("gravity" not in options)
    names = ("end_pitch_deg", "end_roll_deg", "end_pitch_rate", "end_roll_rate")
    for name, want in zip(names, end_attitude(end_state[source], mirrored, folded)):
        got = getattr(result, name)
        assert got.shape == want.shape and got.tobytes() == want.tobytes(), name


def _paper_rhs(t, y, tension):
    """Eqs. (4)–(6) transcribed again for SciPy (with 3cos²θ in Eq. 6)."""
    L, Lp, th, thp, ph, php = y
    s = thp + 1.0
    return [Lp,
            L * (s * s * math.cos(ph) ** 2 + php**2 + 3 * math.cos(th) ** 2 * math.cos(ph) ** 2 - 1) - tension,
            thp,
            2 * s * php * math.tan(ph) - 2 * Lp / L * s - 3 * math.cos(th) * math.sin(th),
            php,
            -2 * Lp / L * php - (s * s + 3 * math.cos(th) ** 2) * math.cos(ph) * math.sin(ph)]


def _scipy_final_length(lp0, tension, pitch_deg, roll_deg, initial_length):
    def stopped(t, y, tension):
        return y[1]

    def full(t, y, tension):
        return y[0] - 1.0

    stopped.terminal, stopped.direction = True, -1
    full.terminal, full.direction = True, 1
    y0 = [initial_length, lp0, math.radians(pitch_deg), 0.0, math.radians(roll_deg), 0.0]
    solution = solve_ivp(_paper_rhs, (0, 200), y0, method="RK45", rtol=1e-11, atol=1e-13,
                         events=(stopped, full), args=(tension,))
    if solution.t_events[1].size:
        return 1.0
    assert solution.t_events[0].size, "SciPy run ended without an event"
    return float(solution.y_events[0][0][0])


@pytest.mark.parametrize("formulation", FORMS)
def test_agreement_with_scipy_solve_ivp(formulation):
    rng = np.random.default_rng(20231213)
    cases = 0
    for _ in range(24):
        lp0 = float(np.exp(rng.uniform(np.log(0.3), np.log(3.0))))
        tension = float(np.exp(rng.uniform(np.log(0.1), np.log(8.0))))
        pitch, roll = (float(v) for v in rng.uniform(-85, 85, size=2))
        expected = _scipy_final_length(lp0, tension, pitch, roll, 1e-5)
        run = tetherlib.trajectory(lp0, tension, pitch, roll, rtol=1e-11, atol=1e-13, formulation=formulation)
        assert run.final_length == pytest.approx(expected, abs=1e-7), (lp0, tension, pitch, roll)
        cases += 1
    assert cases >= 20


def _cartesian_reference(lp0, tension, pitch_deg, roll_deg, initial_length):
    from tetherlib.core.equations import cartesian_from_spherical

    def f(t, s):
        x, y, z, vx, vy, vz = s
        pull = tension / math.sqrt(x * x + y * y + z * z)
        return [vx, vy, vz, 2 * vy + 3 * x - pull * x, -2 * vx - pull * y, -z - pull * z]

    start = cartesian_from_spherical((initial_length, lp0, math.radians(pitch_deg), 0.0,
                                      math.radians(roll_deg), 0.0))
    return solve_ivp(f, (0, 2.0), start, method="DOP853", rtol=1e-13, atol=1e-15, dense_output=True).sol


def test_observed_order_is_five():
    """Fixed steps (loose tolerances, max_step = h): the global error at t̃ = 0.4 falls as h⁵."""
    lp0, tension, pitch, roll, start = 1.5, 0.3, 20.0, 15.0, 0.2
    reference = _cartesian_reference(lp0, tension, pitch, roll, start)
    errors = []
    for h in [0.1, 0.05, 0.025]:
        run = tetherlib.trajectory(lp0, tension, pitch, roll, rtol=0.09, atol=0.09, max_step=h,
                                   initial_length=start)
        assert np.allclose(np.diff(run.time[:-1]), h)  # every step is h: the controller never bites
        k = int(np.argmin(np.abs(run.time - 0.4)))
        assert abs(run.time[k] - 0.4) < 1e-12
        errors.append(np.max(np.abs(run.state[k] - reference(run.time[k]))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 5.0) < 0.35), orders


def test_failed_runs_are_reported_not_averaged():
    with pytest.warns(RuntimeWarning, match="failed"):
        result = tetherlib.deployment_map(1.5, 1.0, step_deg=30, max_steps=10)
    assert result.failed_count > 0
    assert np.all(np.isnan(result.final_length[result.outcome == FAILED]))
    assert math.isnan(result.average_deployment) and math.isnan(result.full_deployment)


def test_formulations_agree_on_a_map():
    cartesian = tetherlib.deployment_map(1.4664, 1.6415, step_deg=10, rtol=1e-10, atol=1e-12)
    spherical = tetherlib.deployment_map(1.4664, 1.6415, step_deg=10, rtol=1e-10, atol=1e-12,
                                         formulation="spherical")
    np.testing.assert_allclose(cartesian.final_length, spherical.final_length, atol=1e-7)
    np.testing.assert_array_equal(cartesian.outcome, spherical.outcome)


def test_deploy_attitudes_equals_the_map_on_grid_points():
    result = tetherlib.deployment_map(1.4664, 1.0943, step_deg=15, use_symmetry=False)
    pitch, roll = np.meshgrid(result.pitch_deg, result.roll_deg, indexing="ij")
    final, outcome = tetherlib.deploy_attitudes(1.4664, 1.0943, pitch.ravel(), roll.ravel())
    np.testing.assert_array_equal(final.reshape(pitch.shape), result.final_length)
    np.testing.assert_array_equal(outcome.reshape(pitch.shape), result.outcome)
    with pytest.raises(ValueError, match="^pitch_deg and roll_deg must have the same length"):
        tetherlib.deploy_attitudes(1.0, 1.0, [0.0, 1.0], [0.0])


@pytest.mark.parametrize("formulation", FORMS)
def test_a_stop_inside_one_step_is_not_stepped_over(formulation):
    """Fig. 7's configuration at the IP (5°, 60°): L' dips below 0 for Δt̃ ≈ 0.07 and would recover.

    At loose tolerances one step spans the whole dip; the event search on the dense output must
    still find the stop (SciPy at tight tolerance says it stops at L̃ = 0.94984).
    """
    expected = _scipy_final_length(1.4664, 1.0943, 5.0, 60.0, 1e-5)
    assert expected < 0.96
    for rtol, atol in [(1e-3, 1e-6), (1e-6, 1e-9)]:
        run = tetherlib.trajectory(1.4664, 1.0943, 5.0, 60.0, rtol, atol, formulation=formulation)
        assert run.outcome == STOPPED
        assert run.final_length == pytest.approx(expected, abs=1e-3)


def _tableau_written_out(lp0, tension, drag, pitch_deg, roll_deg, rtol, atol, count):
    """The first ``count`` accepted steps of the Cartesian kernel, as plain Python floats: Hairer's initial
    step, every stage sum and the error norm written out per component in the tableau's order, SciPy's
    step controller.  The right-hand side is the kernel's own Python source (``py_func``)."""
    from tetherlib.core import stepper as s
    from tetherlib.core.equations import cartesian_from_spherical, rhs_cartesian

    def f(state):
        return rhs_cartesian.py_func(tuple(state), tension, drag)

    def norm(v, a, b):
        total = 0.0
        for i in range(6):
            ratio = v[i] / (atol + rtol * max(abs(a[i]), abs(b[i])))
            total += ratio * ratio
        return math.sqrt(total / 6.0)

    y = cartesian_from_spherical.py_func((tetherlib.INITIAL_LENGTH, lp0, math.radians(pitch_deg), 0.0,
                                          math.radians(roll_deg), 0.0))
    k1 = f(y)
    d0, d1 = norm(y, y, y), norm(k1, y, y)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    probe = f([y[i] + h0 * k1[i] for i in range(6)])
    d2 = norm([probe[i] - k1[i] for i in range(6)], y, y) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** (1.0 / 5.0)
    h = min(100.0 * h0, h1)
    t, times, states, rejected_last, rejections = 0.0, [0.0], [tuple(y)], False, 0
    while len(times) <= count:
        r = range(6)
        k2 = f([y[i] + (h * s.A21) * k1[i] for i in r])
        k3 = f([y[i] + h * (s.A31 * k1[i] + s.A32 * k2[i]) for i in r])
        k4 = f([y[i] + h * (s.A41 * k1[i] + s.A42 * k2[i] + s.A43 * k3[i]) for i in r])
        k5 = f([y[i] + h * (s.A51 * k1[i] + s.A52 * k2[i] + s.A53 * k3[i] + s.A54 * k4[i]) for i in r])
        k6 = f([y[i] + h * (s.A61 * k1[i] + s.A62 * k2[i] + s.A63 * k3[i] + s.A64 * k4[i] + s.A65 * k5[i]) for i in r])
        y_new = [y[i] + h * (s.B1 * k1[i] + s.B3 * k3[i] + s.B4 * k4[i] + s.B5 * k5[i] + s.B6 * k6[i]) for i in r]
        k7 = f(y_new)
        error = [h * (s.E1 * k1[i] + s.E3 * k3[i] + s.E4 * k4[i] + s.E5 * k5[i] + s.E6 * k6[i] + s.E7 * k7[i])
                 for i in r]
        error_norm = norm(error, y, y_new)
        if error_norm >= 1.0:
            h *= max(s.MIN_FACTOR, s.SAFETY * error_norm**s.ERROR_EXPONENT)
            rejected_last, rejections = True, rejections + 1
            continue
        t += h
        y, k1 = y_new, k7
        times.append(t)
        states.append(tuple(y))
        factor = s.MAX_FACTOR if error_norm == 0.0 else min(s.MAX_FACTOR, s.SAFETY * error_norm**s.ERROR_EXPONENT)
        if rejected_last:
            factor = min(1.0, factor)
        rejected_last = False
        h *= factor
    return np.array(times), np.array(states), rejections


@pytest.mark.parametrize("lp0, tension, drag, pitch_deg, roll_deg, rtol, atol, rejected",
                         [(1.2, 1.3, 0.0, 35.0, -20.0, 1e-8, 1e-10, 1), (0.3, 0.2, 0.1, -80.0, 30.0, 1e-4, 1e-6, 0),
                          (1.8332, 2.1891, 0.0, 0.0, 0.0, 1e-3, 1e-6, 0)])
def test_the_kernels_steps_are_the_tableau_written_out_bit_for_bit(lp0, tension, drag, pitch_deg, roll_deg,
                                                                     rtol, atol, rejected):
    """Same floating-point operations in the same order as the Dormand–Prince sums written out component by
    component: the kernel builds them from shared 6-tuple helpers (``_times``, ``_plus_times``), which must
    change nothing, not even the last bit."""
    run = tetherlib.trajectory(lp0, tension, pitch_deg, roll_deg, rtol=rtol, atol=atol, drag=drag)
    count = run.time.size - 2  # every accepted step; the last row is the state at the terminal event
    assert count >= 6
    times, states, rejections = _tableau_written_out(lp0, tension, drag, pitch_deg, roll_deg, rtol, atol, count)
    np.testing.assert_array_equal(run.time[:count + 1], times)
    np.testing.assert_array_equal(run.state[:count + 1], states)
    assert rejections == rejected  # the first case's steps include a rejected one (the controller's other branch)
