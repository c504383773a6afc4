"""The duration study: mission units, example runs and the symmetries of the duration maps."""

import math

import numpy as np
import pytest

import tetherlib
from studies import duration, paper

FIG_5 = next(c for c in paper.TABLE_1 if c.figure == "Fig. 5")   # stops and full deployments side by side


@pytest.fixture(scope="module")
def mission():
    return duration.mission_end(FIG_5, step_deg=15.0, rtol=1e-10, atol=1e-12)


def test_minutes_follow_keplers_period(mission):
    """t = t̃/Ω against an independent period: Kepler's T = 2π √(a³/μ), μ = g R_e² (the paper's)."""
    a = tetherlib.EARTH_RADIUS_M + FIG_5.altitude_m
    mu = tetherlib.STANDARD_GRAVITY_MPS2 * tetherlib.EARTH_RADIUS_M**2
    period_min = 2 * math.pi * math.sqrt(a**3 / mu) / 60
    assert mission.period_min == pytest.approx(period_min, rel=1e-12)
    assert 105 < period_min < 115   # a 1200 km orbit takes about 109 minutes
    np.testing.assert_allclose(mission.duration_min, mission.map.duration / (2 * math.pi) * period_min, rtol=1e-12)
    np.testing.assert_allclose(mission.duration_orbits * 2 * math.pi, mission.map.duration, rtol=1e-14)
    np.testing.assert_allclose(mission.duration_orbits * period_min, mission.duration_min, rtol=1e-12)


def test_polar_duration_in_minutes_is_the_closed_form(mission):
    """On the pole L̃ = −T̃₀ + (L₀ + T̃₀) cos t̃ + L̃′₀ sin t̃ stops at t̃ = atan2(L̃′₀, L₀ + T̃₀) (Fig. 5 stops there)."""
    lp0, tension = FIG_5.nondimensional
    assert lp0 < tetherlib.full_deployment_speed(tension)       # the pole does stop
    stop = math.atan2(lp0, mission.map.initial_length + tension)
    seconds = stop / tetherlib.orbital_rate(FIG_5.altitude_m)
    for column in (0, -1):
        np.testing.assert_allclose(mission.duration_min[:, column], seconds / 60, rtol=1e-8)


def test_duration_maps_are_symmetric_in_roll():
    """φ₀ → −φ₀ mirrors the motion: same duration, opposite end roll and roll rate (integrated without symmetry)."""
    lp0, tension = FIG_5.nondimensional
    direct = tetherlib.deployment_map(lp0, tension, 15.0, 1e-10, 1e-12, use_symmetry=False)
    np.testing.assert_allclose(direct.duration, direct.duration[:, ::-1], rtol=1e-8)
    np.testing.assert_allclose(direct.end_roll_deg, -direct.end_roll_deg[:, ::-1], atol=1e-6)
    off_pole = np.abs(direct.roll_deg) < 90
    np.testing.assert_allclose(direct.end_roll_rate[:, off_pole], -direct.end_roll_rate[:, ::-1][:, off_pole],
                               atol=1e-6)
    mission = duration.mission_end(FIG_5, 15.0, 1e-10, 1e-12)
    np.testing.assert_allclose(mission.map.duration, direct.duration, rtol=1e-8)


def test_example_runs_end_where_the_map_says(mission):
    runs = duration.example_runs(mission, rtol=1e-10, atol=1e-12)
    assert runs["stopped"].history.outcome == tetherlib.STOPPED
    assert runs["full"].history.outcome == tetherlib.FULL
    for run in runs.values():
        i = int(np.flatnonzero(mission.map.pitch_deg == run.pitch_deg)[0])
        j = int(np.flatnonzero(mission.map.roll_deg == run.roll_deg)[0])
        assert run.history.time[-1] == pytest.approx(mission.map.duration[i, j], rel=1e-6)
        assert run.minutes[-1] == pytest.approx(mission.duration_min[i, j], rel=1e-6)
        assert run.history.final_length == pytest.approx(mission.map.final_length[i, j], rel=1e-6)
        end_roll = math.degrees(run.history.roll[-1])
        assert end_roll == pytest.approx(mission.map.end_roll_deg[i, j], abs=1e-4)
    # The full example is the nearest full IP to (0°, 0°); the stopped one the nearest stopped IP in its row.
    full = mission.map.outcome == tetherlib.FULL
    pitch, roll = np.meshgrid(mission.map.pitch_deg, mission.map.roll_deg, indexing="ij")
    assert math.hypot(runs["full"].pitch_deg, runs["full"].roll_deg) == pytest.approx(
        np.min(np.hypot(pitch, roll)[full]))
    row = pitch == runs["full"].pitch_deg
    stopped = (mission.map.outcome == tetherlib.STOPPED) & row
    assert runs["stopped"].pitch_deg == runs["full"].pitch_deg
    assert abs(runs["stopped"].roll_deg - runs["full"].roll_deg) == np.min(np.abs(roll - runs["full"].roll_deg)[stopped])


def test_in_plane_libration_amplitude_matches_integration():
    """θ'' = −3 sin θ cos θ (Eq. 5 at fixed length, φ = 0) integrated by SciPy reaches the predicted θ_max."""
    from scipy.integrate import solve_ivp

    for pitch_deg, rate in ((-40.0, -0.9), (10.0, 1.2), (0.0, -0.5)):
        run = solve_ivp(lambda t, y: [y[1], -3 * math.sin(y[0]) * math.cos(y[0])], (0, 12),
                        [math.radians(pitch_deg), rate], rtol=1e-11, atol=1e-12, max_step=0.01)
        assert duration.in_plane_libration_deg(pitch_deg, rate) == pytest.approx(
            math.degrees(np.max(np.abs(run.y[0]))), abs=1e-3)
    assert np.isnan(duration.in_plane_libration_deg(0.0, 1.8))   # θ'² > 3: over the top


def test_missions_without_one_outcome_have_no_example_of_it():
    fig_3 = next(c for c in paper.TABLE_1 if c.figure == "Fig. 3")   # PFD = 0
    runs = duration.example_runs(duration.mission_end(fig_3, 30.0))
    assert runs["full"] is None and runs["stopped"].history.outcome == tetherlib.STOPPED
    assert np.isnan(duration.mission_end(fig_3, 30.0).full_minutes).all()


def test_distinct_missions_drop_the_repeated_row():
    missions = duration.distinct_missions()
    assert len(missions) == len(paper.TABLE_1) - 1
    assert "Fig. 10" not in [c.figure for c in missions]


def test_bad_altitude_is_one_line_error():
    with pytest.raises(ValueError, match="altitude_m must be in"):
        duration.minutes(1.0, -5.0)
