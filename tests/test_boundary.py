"""Where full deployment begins: the polar law for 100 % PFD, the onset of PFD > 0 and the Jacobi bound."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import tetherlib
from tetherlib import full_deployment as boundary

L0 = tetherlib.INITIAL_LENGTH


def polar_peak_scipy(lp0, tension):
    """Final length on the pole from SciPy: L'' = -L - T until L' = 0 (independent of the library)."""
    stop = lambda t, y: y[1]
    stop.terminal, stop.direction = True, -1
    run = solve_ivp(lambda t, y: (y[1], -y[0] - tension), (0, 10), (L0, lp0), events=stop, rtol=1e-12, atol=1e-14)
    return run.y_events[0][0][0]


@pytest.mark.parametrize("tension", [0.1, 1.4, 12.0, 220.0])
def test_law_is_where_the_polar_ip_just_reaches_full_length(tension):
    speed = boundary.full_deployment_speed(tension)
    assert speed == pytest.approx(math.sqrt((1 + tension) ** 2 - (L0 + tension) ** 2), rel=1e-14)
    assert polar_peak_scipy(speed, tension) == pytest.approx(1.0, abs=1e-9)
    # The library's integrator on the pole: full just above, stopped just below at the SciPy length.
    _, outcome = tetherlib.deploy_attitudes(speed * (1 + 1e-6), tension, [0.0], [90.0], 1e-12, 1e-14)
    assert outcome[0] == tetherlib.FULL
    final, outcome = tetherlib.deploy_attitudes(speed * (1 - 1e-3), tension, [30.0], [-90.0], 1e-12, 1e-14)
    assert outcome[0] == tetherlib.STOPPED
    assert final[0] == pytest.approx(polar_peak_scipy(speed * (1 - 1e-3), tension), abs=1e-9)


def test_law_gives_100_percent_pfd_just_above_and_not_below():
    # The paper's 5 deg grid at a few tensions, and a coarse grid (still containing phi0 = +-90) across the range.
    fine = boundary.check_full_deployment_speed([0.1, 1.4, 12.0, 220.0], factor=1e-3, step_deg=5.0)
    assert fine.holds
    assert np.all(fine.pfd_above == 100.0) and np.all(fine.pfd_below < 100.0)
    coarse = boundary.check_full_deployment_speed(np.geomspace(0.1, 220, 25), factor=1e-3, step_deg=30.0)
    assert coarse.holds
    # At small tension only the IPs at and next to the pole fall short just below the law.
    assert set(fine.short_below[0]) <= {85.0, 90.0} and 90.0 in fine.short_below[0]


def test_law_matches_the_100_percent_edge_of_a_sweep():
    lp0 = np.geomspace(0.8, 22, 7)
    tension = np.geomspace(0.1, 220, 6)
    grid = tetherlib.sweep(lp0, tension, step_deg=30.0, progress=False, cache=False)
    law = boundary.full_deployment_speed(tension)
    # (sweep percentages are weighted sums: 100 % can come out as 100 - 1e-14)
    assert np.array_equal(np.isclose(grid.full_deployment, 100.0, rtol=0, atol=1e-9), lp0[None, :] >= law[:, None])
    assert np.array_equal(boundary.snap_percentages(grid).full_deployment == 100.0, lp0[None, :] >= law[:, None])


def test_threshold_map_hardest_ip_is_the_pole():
    result = boundary.threshold_map(1.4, step_deg=10.0, relative_tolerance=1e-6)
    pitch, roll, speed = result.hardest
    assert abs(roll) == 90.0
    assert speed == pytest.approx(result.full_speed, rel=2e-6)
    assert result.off_pole_hardest[2] < result.full_speed   # every other IP deploys fully below the law
    assert abs(result.off_pole_hardest[1]) < 90.0
    assert np.all(result.lower < result.speed)
    assert result.easiest[1] == 0.0 and result.easiest[0] > 0.0  # in the orbital plane, pitched forward


def test_paper_upper_speed_22_covers_its_tension_range():
    assert boundary.full_deployment_speed(220.0) == pytest.approx(21.0, abs=1e-3)
    assert boundary.full_deployment_tension(22.0) == pytest.approx((22**2 - 1) / 2, rel=1e-4)
    assert boundary.full_deployment_tension(boundary.full_deployment_speed(7.3)) == pytest.approx(7.3, rel=1e-12)
    assert boundary.full_deployment_tension(0.5) < 0            # even T0 = 0 leaves the pole short


@pytest.mark.parametrize("tension, step_deg", [(0.1, 10.0), (1.4, 5.0), (30.0, 10.0)])
def test_onset_brackets_the_first_full_deployment(tension, step_deg):
    result = boundary.onset(tension, step_deg=step_deg)
    assert result.lower < result.speed <= result.lower * (1 + 1e-4) / (1 - 1e-4)
    assert tetherlib.deployment_map(result.speed * 1.001, tension, step_deg).full_deployment > 0
    assert tetherlib.deployment_map(result.speed * 0.999, tension, step_deg).full_deployment == 0
    assert result.bound < result.lower < result.full_speed
    assert boundary.onset_speed(tension, step_deg=step_deg) == result.speed
    assert np.all(result.roll_deg == 0.0)                # the first IP to deploy lies in the orbital plane


def test_onset_ip_and_threshold_map_agree():
    result = boundary.onset(1.4, step_deg=5.0)
    assert list(zip(result.pitch_deg, result.roll_deg)) == [(25.0, 0.0)]
    speeds = boundary.threshold_map(1.4, step_deg=5.0)
    assert speeds.easiest[:2] == (25.0, 0.0)
    assert speeds.easiest[2] == pytest.approx(result.speed, rel=2e-4)


def test_onset_bound_is_the_maximum_of_the_jacobi_inequality():
    lengths = np.linspace(L0, 1.0, 200001)
    for tension in (0.0, 0.5, 2.9, 3.0, 10.0, 220.0):
        brute = np.max(2 * tension * (lengths - L0) - 3 * lengths**2 - L0**2)
        assert boundary.onset_bound(tension) == pytest.approx(math.sqrt(max(brute, 0.0)), rel=1e-6, abs=1e-12)
    assert boundary.onset_bound(10.0) == pytest.approx(math.sqrt(2 * 10 - 3), rel=1e-4)


def test_frozen_attitude_limit():
    tension = np.array([0.5, 10.0, 220.0])
    assert np.allclose(boundary.frozen_attitude_speed(tension, 37.0, 90.0), boundary.full_deployment_speed(tension),
                       rtol=1e-12)
    assert boundary.frozen_attitude_speed(220.0) == pytest.approx(math.sqrt(2 * 220 - 2), rel=1e-4)
    # Fast deployments keep their inertial direction: at T0 = 220 the measured onset is within 0.05 % of it.
    assert boundary.onset_speed(220.0, step_deg=10.0) == pytest.approx(boundary.frozen_attitude_speed(220.0),
                                                                       rel=5e-4)


def test_energy_budget_conserves_the_jacobi_integral():
    budget = boundary.energy_budget(1.95, 1.4, 0.0, 60.0)
    total = budget.radial + budget.angular + budget.potential + budget.tension_work
    np.testing.assert_allclose(total, budget.jacobi, rtol=0, atol=1e-12)
    assert np.ptp(budget.jacobi) < 1e-7 * abs(budget.jacobi[0]) + 1e-9
    assert np.all(budget.angular >= -1e-12)
    assert np.all(budget.potential <= budget.pole_potential + 1e-12)
    assert budget.outcome == tetherlib.FULL
    pole = boundary.energy_budget(1.95, 1.4, 0.0, 90.0)
    assert np.max(np.abs(pole.angular)) < 1e-12       # on the pole no angular motion at all
    np.testing.assert_allclose(pole.potential, pole.pole_potential, atol=1e-12)


def test_array_inputs_keep_their_shape():
    tension = np.array([0.0, 1.0, 4.0])
    assert boundary.full_deployment_speed(tension).shape == (3,)
    assert isinstance(boundary.full_deployment_speed(1.0), float)
    assert boundary.onset_bound(tension).shape == (3,)
    assert boundary.full_deployment_tension(np.array([2.0, 3.0])).shape == (2,)


@pytest.mark.parametrize("call, name", [
    (lambda: boundary.full_deployment_speed(-1.0), "tension"),
    (lambda: boundary.full_deployment_speed(float("nan")), "tension"),
    (lambda: boundary.full_deployment_speed([1.0, -2.0]), "tension"),
    (lambda: boundary.full_deployment_speed(1.0, initial_length=0.0), "initial_length"),
    (lambda: boundary.full_deployment_tension(0.0), "lp0"),
    (lambda: boundary.onset_bound("x"), "tension"),
    (lambda: boundary.frozen_attitude_speed(1.0, 95.0), "pitch_deg"),
    (lambda: boundary.onset(1.0, step_deg=7.0), "step_deg"),
    (lambda: boundary.onset(1.0, relative_tolerance=0.0), "relative_tolerance"),
    (lambda: boundary.threshold_map(-1.0), "tension"),
    (lambda: boundary.onset(0.0), "tension"),
    (lambda: boundary.threshold_map(1.0, rtol=0.0), "rtol"),
    (lambda: boundary.check_full_deployment_speed([1.0], factor=0.0), "factor"),
    (lambda: boundary.energy_budget(1.0, 1.0, 0.0, 91.0), "roll_deg"),
])
def test_bad_inputs_fail_with_one_line(call, name):
    with pytest.raises(ValueError) as error:
        call()
    message = str(error.value)
    assert message.startswith(name) and "\n" not in message
