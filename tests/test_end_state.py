"""Duration of a deployment and the libration it leaves: DeploymentMap.duration and end_* fields."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tetherlib
from tetherlib.core.equations import rhs

PAIR = (1.8332, 2.1891)  # Table 1, row 3: stops and full deployments side by side


@pytest.fixture(scope="module")
def both():
    reduced = tetherlib.deployment_map(*PAIR, step_deg=15, rtol=1e-11, atol=1e-13)
    direct = tetherlib.deployment_map(*PAIR, step_deg=15, rtol=1e-11, atol=1e-13, use_symmetry=False)
    return reduced, direct


def test_symmetry_filled_end_states_equal_direct_integration(both):
    reduced, direct = both
    np.testing.assert_allclose(reduced.duration, direct.duration, rtol=1e-9, atol=1e-9)
    # The polar IPs (first and last columns) stay on the pole, where θ is undefined (NaN).
    off_pole = np.abs(direct.roll_deg) < 90.0
    assert np.all(np.isnan(reduced.end_pitch_deg[:, ~off_pole]))
    assert np.all(np.isfinite(reduced.end_pitch_deg[:, off_pole]))
    for name in ("end_pitch_deg", "end_roll_deg"):
        a, b = np.radians(getattr(reduced, name)[:, off_pole]), np.radians(getattr(direct, name)[:, off_pole])
        np.testing.assert_allclose(np.cos(a), np.cos(b), atol=1e-7)
        np.testing.assert_allclose(np.sin(a), np.sin(b), atol=1e-7)
    for name in ("end_pitch_rate", "end_roll_rate"):
        np.testing.assert_allclose(getattr(reduced, name)[:, off_pole], getattr(direct, name)[:, off_pole],
                                   rtol=1e-6, atol=1e-6)


def test_polar_duration_is_the_closed_form(both):
    """φ₀ = ±90°: L = −T + (L₀ + T) cos t + L′₀ sin t stops at tan t = L′₀ / (L₀ + T) unless L = 1 first."""
    reduced, _ = both
    lp0, tension = PAIR
    l0 = reduced.initial_length
    stop = math.atan2(lp0, l0 + tension)
    peak = -tension + math.hypot(l0 + tension, lp0)
    if peak >= 1.0:  # full before the stop: first t with L(t) = 1
        amplitude, phase = math.hypot(l0 + tension, lp0), math.atan2(lp0, l0 + tension)
        stop = phase - math.acos((1.0 + tension) / amplitude)
    for column in (0, -1):
        np.testing.assert_allclose(reduced.duration[:, column], stop, rtol=1e-8)
        np.testing.assert_allclose(np.abs(reduced.end_roll_deg[:, column]), 90.0, atol=1e-6)


@pytest.mark.parametrize("pitch_deg, roll_deg", [(30.0, 15.0), (-45.0, -30.0), (-90.0, 45.0)])
def test_end_state_matches_scipy_on_eqs_4_to_6(both, pitch_deg, roll_deg):
    reduced, _ = both
    lp0, tension = PAIR
    i = int(np.flatnonzero(reduced.pitch_deg == pitch_deg)[0])
    j = int(np.flatnonzero(reduced.roll_deg == roll_deg)[0])

    def stopped(t, y):
        return y[1]

    def full(t, y):
        return y[0] - 1.0

    stopped.terminal = full.terminal = True
    stopped.direction = -1
    run = solve_ivp(lambda t, y: rhs(tuple(y), tension, 0.0), (0.0, 50.0),
                    [reduced.initial_length, lp0, math.radians(pitch_deg), 0.0, math.radians(roll_deg), 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-14, events=(stopped, full))
    t_end = run.t[-1]
    _, _, pitch, pitch_rate, roll, roll_rate = run.y[:, -1]
    assert reduced.duration[i, j] == pytest.approx(t_end, rel=1e-6)
    assert math.cos(math.radians(reduced.end_pitch_deg[i, j]) - pitch) == pytest.approx(1.0, abs=1e-10)
    assert math.radians(reduced.end_roll_deg[i, j]) == pytest.approx(roll, abs=1e-6)
    assert reduced.end_pitch_rate[i, j] == pytest.approx(pitch_rate, rel=1e-5, abs=1e-6)
    assert reduced.end_roll_rate[i, j] == pytest.approx(roll_rate, rel=1e-5, abs=1e-6)
