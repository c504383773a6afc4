"""Section IV generators (studies.dimensional_trends, attitude_symmetry, ode45): Table 1 counts, trends, symmetries, the ode45 re-implementation."""

import dataclasses
import math

import numpy as np
import pytest

import tetherlib
from studies import ad_offset, attitude_symmetry, dimensional_trends, ode45
from studies.paper import TABLE_1


def test_table_1_pfd_is_the_printed_count():
    # PFD is 100 n / 1369: the book must find the same number n of fully deploying IPs as the paper.
    rows = dimensional_trends.table_1_rows()
    assert [row.configuration.figure for row in rows] == [c.figure for c in TABLE_1]
    for row in rows:
        assert row.result.count == 1369
        assert round(row.pfd, 2) == row.configuration.paper_pfd, row.configuration.figure
        assert row.result.full_count == round(row.configuration.paper_pfd * 1369 / 100)
    # Figs. 7 and 10 are one configuration.
    by_figure = {row.configuration.figure: row for row in rows}
    assert np.array_equal(by_figure["Fig. 7"].result.final_length, by_figure["Fig. 10"].result.final_length)


def test_table_1_rows_follow_the_mission_parameters():
    rows = dimensional_trends.table_1_rows(step_deg=30.0, altitude_m=600e3, length_m=5000.0)
    expected = tetherlib.to_nondimensional(600e3, 5000.0, 0.1, 10.0, 5.0)
    assert (rows[0].lp0, rows[0].tension) == pytest.approx(expected, rel=1e-12)
    assert all(row.configuration.altitude_m == 600e3 for row in rows)


@pytest.mark.parametrize("parameter, sign", [("mass_kg", 1), ("tension_N", -1), ("speed_mps", 1)])
def test_section_iv_trends_have_the_papers_sign(parameter, sign):
    trend = dimensional_trends.section_iv_trend(parameter, points=5, step_deg=15.0)
    ad = trend.average_deployment * sign
    pfd = trend.full_deployment * sign
    assert np.all(np.diff(ad) >= -1e-9) and ad[-1] - ad[0] > 10.0
    assert np.all(np.diff(pfd) >= -1e-9)
    # The paper's own values are on the curve.
    study = dimensional_trends.SECTION_IV_TRENDS[parameter]
    for configuration in TABLE_1:
        if configuration.figure in study["figures"]:
            assert np.any(np.isclose(trend.values, getattr(configuration, parameter)))


def test_design_trend_points_are_the_maps_at_those_parameters():
    trend = dimensional_trends.design_trend("speed_mps", [3.0, 4.0], tension_N=0.05, mass_kg=17.5, step_deg=30.0)
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.05, 17.5, 4.0)
    assert trend.lp0[1] == pytest.approx(lp0) and trend.tension[1] == pytest.approx(tension)
    assert trend.average_deployment[1] == tetherlib.deployment_map(lp0, tension, 30.0).average_deployment
    assert "speed_mps" not in trend.held
    with pytest.raises(ValueError, match="parameter"):
        dimensional_trends.design_trend("altitude_m", [1.0])
    with pytest.raises(ValueError):
        dimensional_trends.design_trend("mass_kg", [0.0])


def test_full_deployment_from_below_5_mps_to_6_mps():
    # Section IV.C: full deployment at 5 m/s (Fig. 11) and assumed above; at 4 m/s PFD = 48 % (Fig. 10).
    threshold = dimensional_trends.full_deployment_speed_mps(0.050, 17.5, 3.0, 6.0, resolution_mps=1e-3)
    assert 4.0 < threshold <= 5.0
    for speed in np.linspace(5.0, 6.0, 6):
        lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.050, 17.5, speed)
        assert tetherlib.deployment_map(lp0, tension).full_deployment == 100.0
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.050, 17.5, threshold - 2e-3)
    assert tetherlib.deployment_map(lp0, tension).full_deployment < 100.0
    # Never full in range: NaN.
    assert math.isnan(dimensional_trends.full_deployment_speed_mps(0.2, 10.0, 3.0, 6.0, step_deg=30.0))


def _map(figure, step_deg=10.0):
    configuration = next(c for c in TABLE_1 if c.figure == figure)
    return tetherlib.deployment_map(*configuration.nondimensional, step_deg, use_symmetry=False)


def test_roll_mirror_is_exact_and_the_check_can_fail():
    result = _map("Fig. 8")
    assert attitude_symmetry.roll_mirror_defect(result) == 0.0
    broken = result.final_length.copy()
    broken[3, 2] += 0.01
    assert attitude_symmetry.roll_mirror_defect(dataclasses.replace(result, final_length=broken)) == pytest.approx(0.01)


def test_pitch_fold_rows_agree_to_rounding_but_other_rows_do_not():
    result = _map("Fig. 9")
    assert attitude_symmetry.pitch_fold_defect(result) < 1e-12
    # θ0 = ±80° are different IPs: the map is not symmetric in θ0.
    assert np.max(np.abs(result.final_length[1] - result.final_length[-2])) > 1e-3


def test_positive_pitch_deploys_further_and_the_peak_is_not_at_zero():
    configuration = TABLE_1[0]   # Fig. 3: no IP deploys fully, so the profiles have a proper peak
    result = tetherlib.deployment_map(*configuration.nondimensional, step_deg=1.0)
    asymmetry = attitude_symmetry.pitch_asymmetry(result)
    assert asymmetry.positive_mean > asymmetry.negative_mean
    assert 5.0 <= asymmetry.in_plane_peak_deg <= 30.0
    assert 5.0 <= asymmetry.row_mean_peak_deg <= 30.0
    assert asymmetry.row_mean[np.argmax(asymmetry.pitch_deg == 0.0)] < asymmetry.row_mean.max()
    # A map with full IPs on the in-plane column has a plateau, not a peak.
    full = attitude_symmetry.pitch_asymmetry(tetherlib.deployment_map(*TABLE_1[4].nondimensional, step_deg=15.0))
    assert math.isnan(full.in_plane_peak_deg) and full.positive_full > full.negative_full


def test_pitch_swing_is_negative():
    # The lag behind the rotating frame: θ ends below θ0 (Section IV asymmetry mechanism).
    lp0, tension = TABLE_1[4].nondimensional
    final_pitch, final_length = attitude_symmetry.pitch_swing(lp0, tension, [-30.0, 30.0])
    assert np.all(final_pitch < [-30.0, 30.0])
    assert final_length[1] > final_length[0]


def test_ode45_clone_agrees_with_the_library_when_converged():
    # Independent implementation (dimensional Eqs. 1-3, MATLAB's step control) vs the library
    # (nondimensional Cartesian form, SciPy's controller), same L(0).
    for configuration in (TABLE_1[0], TABLE_1[6]):
        library = tetherlib.deployment_map(*configuration.nondimensional, step_deg=30.0, rtol=1e-10, atol=1e-12)
        clone = ode45.ode45_map(configuration, 30.0, rtol=1e-10, atol=1e-12,
                                 initial_length_m=1e-5 * configuration.length_m)
        np.testing.assert_allclose(clone.lengths["event"], library.final_length, atol=1e-7)
        assert clone.full_count == library.full_count


def test_ode45_clone_polar_column_matches_closed_form():
    configuration = TABLE_1[0]
    lp0, tension = configuration.nondimensional
    clone = ode45.ode45_map(configuration, 30.0, rtol=1e-10, atol=1e-12,
                             initial_length_m=1e-5 * configuration.length_m)
    expected = tetherlib.polar_final_length(lp0, tension, 1e-5)
    np.testing.assert_allclose(clone.lengths["event"][:, [0, -1]], expected, atol=1e-8)


def test_ode45_recordings_are_ordered():
    clone = ode45.ode45_map(TABLE_1[6], 15.0)
    stopped = clone.outcome == tetherlib.STOPPED
    event, step, output = (clone.lengths[name] for name in ode45.RECORDINGS)
    assert np.all(step[stopped] < output[stopped]) and np.all(output[stopped] < event[stopped])
    full = clone.outcome == tetherlib.FULL
    assert full.any() and np.all(event[full] == 1.0) and np.all(step[full] == 1.0)
    assert clone.average_deployment("last_step") < clone.average_deployment("event")
    with pytest.raises(ValueError):
        clone.average_deployment("maximum")


def test_ode45_short_span_leaves_runs_unfinished():
    clone = ode45.ode45_map(TABLE_1[6], 30.0, final_time_s=200.0)
    assert np.all(clone.outcome == ode45.ODE45_UNFINISHED)


def test_ad_offset_study_reference_and_recording_hypotheses():
    configurations = TABLE_1[:2]
    study = ad_offset.ad_offset_study(configurations, step_deg=30.0)
    labels = [h.label for h in study]
    assert labels[0] == "book" and len(set(labels)) == len(labels)
    for i, configuration in enumerate(configurations):
        reference = tetherlib.deployment_map(*configuration.nondimensional, 30.0)
        assert study[0].average_deployment[i] == reference.average_deployment
    by_label = {h.label: h for h in study}
    # (b) barely matters; reading the last step always lowers AD.
    np.testing.assert_allclose(by_label["(b) L(0) = 1e-5 m"].average_deployment, study[0].average_deployment,
                               atol=0.01)
    assert np.all(by_label["(c) last step, library"].average_deployment < study[0].average_deployment)


def test_matching_tension_scale_recovers_a_known_factor():
    configuration = TABLE_1[3]
    lp0, tension = configuration.nondimensional
    target = tetherlib.deployment_map(lp0, tension * 1.002, 15.0).average_deployment
    fake = dataclasses.replace(configuration, paper_ad=target)
    assert ad_offset.matching_tension_scale(fake, step_deg=15.0) == pytest.approx(1.002, abs=1e-6)
    assert math.isnan(ad_offset.matching_tension_scale(dataclasses.replace(configuration, paper_ad=5.0), 15.0))


def test_recording_scan_shapes():
    scan = ad_offset.recording_scan(TABLE_1[:2], rtol_values=(1e-4, 1e-8), step_deg=30.0)
    assert scan.full_deployment.shape == (2, 2)
    assert set(scan.average_deployment) == set(ode45.RECORDINGS)
    # At tight tolerance the located event and the last step nearly agree; at loose they do not.
    gap = scan.average_deployment["event"] - scan.average_deployment["last_step"]
    assert np.all(gap[0] > gap[1]) and np.all(gap[1] >= 0)
