"""Section VI's case studies: the printed numbers against Eq. (7)/(8) and the deployment maps."""

import math

import numpy as np
import pytest

import tetherlib
from studies import case_studies as cs
from studies.paper import CASE_A, CASE_B_PAPER, GRID_LP0, GRID_TENSION


@pytest.fixture(scope="module")
def steps():
    return cs.case_a()


def test_printed_case_a_pairs_are_not_eq7_at_1000_km(steps):
    for step in steps:
        assert not cs.reproduces(step.book_pair[0], step.paper_pair[0], cs.CASE_A_DECIMALS)
        assert not cs.reproduces(step.book_pair[1], step.paper_pair[1], cs.CASE_A_DECIMALS)
    # the first pair of Section VI.A at h = 1000 km: (1.2546, 7.7657), not (1.01, 5.02)
    assert steps[0].book_pair == pytest.approx((1.25464, 7.76571), abs=1e-5)


def test_surface_rate_reproduces_the_printed_pairs(steps):
    """Ω² = g/R_e (h = 0) gives every printed digit of steps A0–A2, and A3's L̃′₀."""
    for step in steps[:3]:
        assert step.surface_reproduces == (True, True), step.label
    assert steps[3].surface_reproduces == (True, False)
    # A3's T̃₀ at h = 0 is 1.3946, printed 1.40: half a unit off, not a rounding of it
    assert steps[3].surface_pair[1] == pytest.approx(1.39461, abs=1e-5)


def test_chaining_from_the_printed_pairs_reproduces_every_step(steps):
    for step in steps:
        assert step.chained_reproduces == (True, True), step.label


def test_book_and_surface_pairs_differ_by_the_orbital_rate_ratio(steps):
    ratio = cs.orbital_rate_ratio(1000e3)
    assert ratio == pytest.approx((7378.0 / 6378.0) ** 1.5, rel=1e-12)
    for step in steps:
        assert step.book_pair[0] / step.surface_pair[0] == pytest.approx(ratio, rel=1e-12)
        assert step.book_pair[1] / step.surface_pair[1] == pytest.approx(ratio**2, rel=1e-12)


def test_figure_20_pfd_is_41_of_1369(steps):
    a2 = steps[2].paper_map
    assert a2.full_count == 41 and a2.count == 1369
    assert round(100.0 * 41 / 1369, 3) == CASE_A[2].configuration.paper_pfd
    assert cs.reproduces(a2.full_deployment, CASE_A[2].configuration.paper_pfd, 3)
    assert a2.average_deployment == pytest.approx(CASE_A[2].configuration.paper_ad, abs=0.15)


def test_paper_readings_hold_at_the_printed_pairs(steps):
    for step in steps:
        if step.claim.ad is not None:
            assert step.paper_map.average_deployment in step.claim.ad, step.label
            assert step.paper_map.full_deployment in step.claim.pfd, step.label


def test_at_1000_km_step_a2_has_no_full_deployment_but_a3_still_deploys_fully(steps):
    assert steps[2].book_map.full_count == 0
    assert steps[2].book_map.full_deployment not in steps[2].claim.pfd
    assert steps[2].book_map.average_deployment in steps[2].claim.ad
    assert steps[3].book_map.full_count == steps[3].book_map.count


def test_figure_21_caption_pair_is_swapped():
    caption = tetherlib.deployment_map(*cs.FIGURE_21_CAPTION_PAIR)
    text = tetherlib.deployment_map(2.02, 1.40)
    assert caption.full_count == 0 and caption.average_deployment < 50.0
    assert text.full_count == text.count


def test_eq8_constants_reproduce():
    lf_omega2, omega_lf = cs.eq8_constants()
    assert cs.reproduces(lf_omega2, CASE_B_PAPER["lf_omega2"], 7)
    assert cs.reproduces(omega_lf, CASE_B_PAPER["omega_lf"], 4)


def test_case_b_ranges_are_printed_truncated_and_one_digit_is_wrong():
    ranges = cs.case_b_ranges()
    assert ranges.tension_per_mass == pytest.approx((0.05 / 17.5, 0.02), rel=1e-12)
    low, high = ranges.tension
    assert cs.truncates_to(low, 1.039, 3) and not cs.reproduces(low, 1.039, 3)
    assert cs.truncates_to(high, 7.27, 2) and not cs.reproduces(high, 7.27, 2)
    low, high = ranges.lp0
    assert low == pytest.approx(3.0 / 2.8714, rel=1e-4)
    assert round(low, 3) == 1.045 != CASE_B_PAPER["lp0_range"][0]
    assert cs.reproduces(high, CASE_B_PAPER["lp0_range"][1], 4)


def test_case_b_back_conversion():
    design = cs.case_b_design()
    assert round(design.speed_mps, 2) == 5.74          # paper prints 5.75
    assert not cs.reproduces(design.speed_mps, CASE_B_PAPER["speed_mps"], 2)
    assert cs.reproduces(1e3 * design.tension_N, CASE_B_PAPER["tension_mN"], 1)
    assert cs.reproduces(design.tension_per_mass, CASE_B_PAPER["tension_per_mass"], 4)  # in N/kg


def test_case_b_subgrid_full_points_are_the_papers():
    ranges = cs.case_b_ranges()
    lp0 = GRID_LP0[(GRID_LP0 >= ranges.lp0[0]) & (GRID_LP0 <= ranges.lp0[1])]
    tension = GRID_TENSION[(GRID_TENSION >= ranges.tension[0]) & (GRID_TENSION <= ranges.tension[1])]
    assert lp0.tolist() == [1.1, 1.4, 1.7, 2.0]
    grid = tetherlib.sweep(lp0, tension, progress=False, cache=False)
    assert cs.full_points(grid) == [tuple(p) for p in CASE_B_PAPER["full_points"]]


def test_final_case_b_design_deploys_fully_with_a_margin():
    design = dict(altitude_m=1200e3, length_m=3000.0, mass_kg=17.5, speed_mps=CASE_B_PAPER["speed_mps"])
    lp0, tension = tetherlib.to_nondimensional(tension_N=CASE_B_PAPER["tension_mN"] * 1e-3, **design)
    result = tetherlib.deployment_map(lp0, tension)
    assert result.average_deployment == 100.0 and result.full_deployment == 100.0
    limit_N = cs.tension_margin_N(tension_N=CASE_B_PAPER["tension_mN"] * 1e-3, **design)
    assert 0.0673 < limit_N < 0.08
    # the limit is a boundary: full at it, not full just above it
    limit = tetherlib.to_nondimensional(tension_N=limit_N, **design)[1]
    at = tetherlib.deployment_map(lp0, limit)
    above = tetherlib.deployment_map(lp0, limit * 1.001)
    assert at.full_count == at.count and above.full_count < above.count


def test_tension_limit_edge_cases():
    assert cs.full_deployment_tension_limit(1.01, 5.02) is None      # does not deploy fully at all
    assert cs.full_deployment_tension_limit(22.0, 100.0) == math.inf  # everything deploys


def test_tension_scan_matches_maps():
    tensions = np.array([0.06, 0.09])
    ad, pfd = cs.tension_scan(1000e3, 2400.0, 17.5, 6.0, tensions)
    for t, a, p in zip(tensions, ad, pfd):
        result = tetherlib.deployment_map(*tetherlib.to_nondimensional(1000e3, 2400.0, t, 17.5, 6.0))
        assert a == pytest.approx(result.average_deployment, abs=1e-9)
        assert p == pytest.approx(result.full_deployment, abs=1e-9)


def test_zoom_ranges_and_grid_windows():
    assert cs.zoom_ranges([(1.01, 5.02)], margin=0) == ((0.8, 1.1), (5.0, 6.0))
    assert cs.zoom_ranges([(2.0, 1.4)], margin=0) == ((2.0, 2.0), (1.4, 1.4))
    assert cs.zoom_ranges([(0.01, 500.0)], margin=3) == ((0.2, 1.1), (125.0, 220.0))
    lp0, tension = cs.grid_axes(30)
    assert np.array_equal(lp0, GRID_LP0) and np.array_equal(tension, GRID_TENSION)
    lp0, tension = cs.grid_axes(6)
    assert lp0.size == tension.size == 6
    assert set(lp0) <= set(GRID_LP0) and np.all(np.diff(lp0) > 0)
    with pytest.raises(ValueError):
        cs.grid_axes(31)
    assert cs.grid_position(1.25, [1.1, 1.4]) == pytest.approx(0.5)


def test_interval():
    assert 50.0 in cs.Interval(50, 75) and 75.0 not in cs.Interval(50, 75)
    assert 0.0 not in cs.Interval(0, 25, closed_low=False)
    assert 0.0 in cs.Interval(0, 0) and 1e-9 not in cs.Interval(0, 0)
    assert str(cs.Interval(0, 25, closed_low=False)) == "(0, 25)"


def test_printed_pairs_pin_the_orbit_radius_to_the_surface():
    """Every printed digit of case A allows only 0.6 km < h < 3.5 km; R_e = 6380 km at h = 0 gives them all."""
    intervals = [i for step in CASE_A for i in cs.implied_altitudes(step.configuration)]
    common = cs.intersect(intervals)
    assert common is not None and 0.0 < common[0] < 1e3 and 3e3 < common[1] < 4e3
    assert cs.intersect(intervals + [(1000e3, 1000e3)]) is None
    for step in CASE_A:
        c = step.configuration
        pair = cs.surface_pair(c, earth_radius_m=6380e3)
        assert cs.reproduces(pair[0], c.paper_lp0, 2) and cs.reproduces(pair[1], c.paper_tension, 2)
