"""How much to trust the maps (studies.tolerance, stop_detection, attitude_step, initial_length; book chapter 07_convergence).

Tolerance, stop detection, IP step and initial length: closed forms and
synthetic sequences for the quadrature and extrapolation helpers; the paper's
printed PFD counts; the tightest tolerance and SciPy (DOP853) as independent
truth for the library's stop search and for the step-end detector it replaced
(emulated by ``sampled_stop_map``, which must reproduce the numbers the library
gave before the search: +2 IPs and +0.12 pp at the slow corner at the defaults).
"""

import math

import numpy as np
import pytest

import tetherlib
from tetherlib import FULL, STOPPED
from tetherlib.maps import DeploymentMap
from studies import attitude_step, initial_length, paper, settings, stop_detection, tolerance

ROW_3 = paper.TABLE_1[2].nondimensional  # 100 mN, 17.5 kg, 5 m/s
ROW_6 = paper.TABLE_1[5].nondimensional  # 50 mN, 17.5 kg, 4 m/s (printed twice)
SLOW = (0.2, 0.1)                        # transition point at the grid's low-left corner


# ------------------------------------------------------------------ tolerance


def test_ladder_runs_from_ode45_defaults_to_the_tightest():
    rtol, atol = tolerance.tolerance_ladder()
    assert (rtol[0], atol[0]) == (settings.ODE45_RTOL, settings.ODE45_ATOL) == (1e-3, 1e-6)
    assert (rtol[-1], atol[-1]) == (1e-11, 1e-13)
    assert rtol.size == 17
    np.testing.assert_allclose(np.diff(np.log10(rtol)), -0.5)
    assert np.all(np.diff(atol) <= 0) and np.all(atol >= 1e-13)


@pytest.fixture(scope="module")
def tolerances():
    # pairs of the chapter's ladder: atol = max(1e-3 rtol, 1e-13)
    rtol = np.array([1e-3, 1e-6, 1e-8, 1e-10, 1e-11])
    atol = np.array([1e-6, 1e-9, 1e-11, 1e-13, 1e-13])
    return tolerance.tolerance_study([ROW_6[0], SLOW[0]], [ROW_6[1], SLOW[1]], rtol, atol)


def test_maps_stop_changing_between_the_two_tightest_tolerances(tolerances):
    assert np.all(tolerances.ad_change[..., -2] < 1e-4)
    assert np.all(tolerances.count_change[..., -2] == 0)
    assert np.all(tolerances.max_length_change[..., -2] < 1e-7)
    # the two forms of the model give the same maps at the tightest tolerance
    assert np.all(tolerances.formulation_difference < 1e-8)


def test_library_default_tolerance_is_converged_and_ode45_defaults_nearly(tolerances):
    # with the stop searched inside the steps, Table 1's row 6 is converged from ode45's defaults on
    # (both forms), the slow corner (0.2, 0.1) in Cartesian form too; only its spherical map still moves
    # at ode45's defaults (IPs on the edge between the outcomes, see below)
    assert tolerances.converged_rtol()[0, 0] == tolerances.converged_rtol()[1, 0] == 1e-3
    assert tolerances.converged_rtol()[0, 1] == 1e-3
    assert tolerances.converged_rtol()[1, 1] == 1e-6
    default = list(tolerances.rtol).index(1e-8)
    assert np.all(tolerances.ad_change[..., default] < 1e-5)
    assert np.all(tolerances.count_change[..., default:] == 0)


def test_step_end_detector_converges_only_at_tight_tolerances():
    # the same ladder with the sign of L' checked only at step ends (the library before its stop search):
    # the slow corner in Cartesian form settles only at rtol = 1e-8
    rtol = np.array([1e-3, 1e-6, 1e-7, 1e-8, 1e-10, 1e-11])
    atol = np.maximum(1e-3 * rtol, 1e-13)
    study = tolerance.tolerance_study([ROW_6[0], SLOW[0]], [ROW_6[1], SLOW[1]], rtol, atol, formulations=("cartesian",),
                               samples=1)
    assert study.converged_rtol()[0, 1] == 1e-8
    assert study.count_change[0, 1, 2] > 0
    # its tight end agrees with the library: with short steps no dip is stepped over
    reference = tetherlib.deployment_map(*SLOW, 5.0, 1e-11, 1e-13)
    assert study.full_count[0, 1, -1] == reference.full_count
    assert study.average_deployment[0, 1, -1] == pytest.approx(reference.average_deployment, abs=1e-12)


def test_library_default_is_converged_at_the_slow_corner_where_step_end_detection_was_not():
    # (1e-8, 1e-10), the library's defaults: the library matches the tightest pair; the step-end detector
    # (the library before its stop search, which this test once pinned at +2 IPs and +0.12 pp) does not
    reference = tetherlib.deployment_map(*SLOW, 5.0, 1e-11, 1e-13)
    default = tetherlib.deployment_map(*SLOW, 5.0, 1e-8, 1e-10)
    assert default.full_count == reference.full_count
    assert abs(default.average_deployment - reference.average_deployment) < 1e-5
    step_end = stop_detection.sampled_stop_map(*SLOW, 5.0, 1e-8, 1e-10, samples=1)
    assert step_end.full_count - reference.full_count == 2
    assert step_end.average_deployment - reference.average_deployment == pytest.approx(0.12, abs=0.005)
    # the two extra full deployments are real stops that SciPy sees
    extra = np.argwhere((step_end.outcome == FULL) & (reference.outcome == STOPPED))
    assert len(extra) == 2
    i, j = extra[0]
    approach = stop_detection.closest_approach(*SLOW, step_end.pitch_deg[i], step_end.roll_deg[j])
    assert not approach.full and approach.depth < 0
    assert approach.stop_length == pytest.approx(reference.final_length[i, j], abs=1e-6)


def test_ode45_defaults_reproduce_the_printed_pfd_only_with_the_stop_search(tolerances):
    # Table 1's printed PFD (48.14 %) is the converged count; the library gives it at ode45's defaults in
    # both forms, the step-end detector (as ode45's odezero) overcounts
    printed = paper.TABLE_1[5].paper_pfd
    assert round(100 * tolerances.full_count[0, 0, -1] / tolerances.count, 2) == printed
    assert np.all(tolerances.full_count[:, 0, 0] == tolerances.full_count[:, 0, -1])
    study = {form: stop_detection.sampled_stop_study([ROW_6[0]], [ROW_6[1]], 1e-3, 1e-6, (1, 4, 256), formulation=form)
             for form in ("cartesian", "spherical")}
    for form, result in study.items():
        assert round(result.library_full_deployment[0], 2) == printed
        assert result.full_count[0, 0] > result.reference_full_count[0]      # step ends only: missed stops
        assert round(result.full_deployment[0, 0], 2) != printed
        assert result.changed[0, 2] == 0                                    # 256 checks per step: the library's map
        assert result.changed_outcomes[0, 0] == result.full_count[0, 0] - result.reference_full_count[0]
    assert round(study["cartesian"].full_deployment[0, 1], 2) == printed     # 4 checks per step suffice here...
    assert round(study["spherical"].full_deployment[0, 1], 2) != printed     # ... but not in the spherical form


def test_missed_stops_are_grazing_stops_that_one_step_jumps_over():
    missed = stop_detection.missed_stops(*ROW_6, 1e-6, 1e-9, samples=1)
    assert missed.pitch_deg.size == 2
    assert set(missed.roll_deg) == {-60.0, 60.0} and set(missed.pitch_deg) == {5.0}
    assert np.all(missed.final_length == 1.0) and np.all(missed.reference_length < 0.96)
    np.testing.assert_allclose(missed.library_length, missed.reference_length, atol=1e-6)
    # SciPy, without the stop, sees L' dip below zero briefly and shallowly ...
    window = stop_detection.stop_window(*ROW_6, 5.0, 60.0, end_time=2.0)
    assert window.stop_length == pytest.approx(missed.reference_length[0], abs=1e-7)
    assert 0 < window.end - window.start < 0.1 and -0.01 < window.depth < 0
    # ... the step-end run's accepted steps straddle the whole dip ...
    loose = stop_detection.sampled_stop_trajectory(*ROW_6, 5.0, 60.0, 1e-6, 1e-9, samples=1)
    assert loose.outcome == FULL
    before = loose.time[loose.time < window.start].max()
    after = loose.time[loose.time > window.start].min()
    assert before < window.start and after > window.end
    # ... and the library, which searches that step, stops at the dip even at ode45's defaults
    for rtol, atol, form, allowed in [(1e-6, 1e-9, "cartesian", 1e-6), (1e-3, 1e-6, "cartesian", 2e-4),
                                        (1e-3, 1e-6, "spherical", 1e-3)]:
        run = tetherlib.trajectory(*ROW_6, 5.0, 60.0, rtol, atol, formulation=form)
        assert run.outcome == STOPPED and run.final_length == pytest.approx(window.stop_length, abs=allowed)
    tight = tetherlib.trajectory(*ROW_6, 5.0, 60.0, 1e-11, 1e-13)
    assert tight.outcome == STOPPED and tight.time[-1] == pytest.approx(window.start, abs=1e-7)


def test_sampled_detector_takes_the_library_steps():
    # same stepper, same steps: where no dip is stepped over the maps are identical, bit for bit
    for form in ("cartesian", "spherical"):
        emulated = stop_detection.sampled_stop_map(*ROW_6, 10.0, 1e-8, 1e-10, samples=1, formulation=form)
        library = tetherlib.deployment_map(*ROW_6, 10.0, 1e-8, 1e-10, formulation=form)
        np.testing.assert_array_equal(emulated.final_length, library.final_length)
        np.testing.assert_array_equal(emulated.steps, library.steps)
    run = stop_detection.sampled_stop_trajectory(*ROW_3, 20.0, -30.0, 1e-8, 1e-10, samples=4)
    reference = tetherlib.trajectory(*ROW_3, 20.0, -30.0, 1e-8, 1e-10)
    assert run.final_length == reference.final_length and run.steps == reference.steps
    np.testing.assert_array_equal(run.time, reference.time)


def test_dense_sign_checks_find_what_the_library_finds():
    # brute force (256 sign checks per step) agrees with the library's minimum search at loose tolerance
    for lp0, tension, form in [(*ROW_6, "spherical"), (*SLOW, "cartesian"), (1.1, 1.4, "spherical")]:
        dense = stop_detection.sampled_stop_map(lp0, tension, 5.0, 1e-3, 1e-6, samples=256, formulation=form)
        library = tetherlib.deployment_map(lp0, tension, 5.0, 1e-3, 1e-6, formulation=form)
        np.testing.assert_allclose(dense.final_length, library.final_length, atol=1e-9)
        step_end = stop_detection.sampled_stop_map(lp0, tension, 5.0, 1e-3, 1e-6, samples=1, formulation=form)
        assert step_end.full_count >= library.full_count


def test_what_still_changes_at_ode45_defaults_is_on_the_edge():
    # the slow corner, spherical form, ode45's defaults: two IPs (±55°) deploy fully that stop at the tightest
    # pair; SciPy says their dip is only 3e-5 deep, below the integration error at rtol 1e-3
    loose = tetherlib.deployment_map(*SLOW, 5.0, 1e-3, 1e-6, formulation="spherical")
    tight = tetherlib.deployment_map(*SLOW, 5.0, 1e-11, 1e-13, formulation="spherical")
    flipped = np.argwhere(loose.outcome != tight.outcome)
    assert len(flipped) == 2
    i, j = flipped[0]
    assert (loose.pitch_deg[i], abs(loose.roll_deg[j])) == (-10.0, 55.0)
    approach = stop_detection.closest_approach(*SLOW, -10.0, 55.0)
    assert not approach.full and -1e-4 < approach.depth < 0
    assert approach.stop_length == pytest.approx(tight.final_length[i, j], abs=1e-7)
    # a full deployment that only just gets there: it would stop 3e-5 of L_f past full length
    edge = stop_detection.closest_approach(2.3, 3.0, 70.0, 15.0)
    assert edge.full and 0 < edge.stop_length - 1 < 1e-4 and edge.final_length == 1.0


def test_sampled_stop_grid_matches_single_maps_and_caches(tmp_path, monkeypatch):
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    grid = stop_detection.sampled_stop_grid([0.2, 1.4], [0.1, 1.1], 1e-3, 1e-6, 1, step_deg=10.0)
    assert grid.average_deployment.shape == (2, 2) and grid.count == 19 * 19
    single = stop_detection.sampled_stop_map(1.4, 0.1, 10.0, 1e-3, 1e-6, samples=1)
    assert grid.average_deployment[0, 1] == pytest.approx(single.average_deployment, abs=1e-12)
    assert grid.full_deployment[0, 1] == pytest.approx(single.full_deployment, abs=1e-12)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = stop_detection.sampled_stop_grid([0.2, 1.4], [0.1, 1.1], 1e-3, 1e-6, 1, step_deg=10.0)
    np.testing.assert_array_equal(again.average_deployment, grid.average_deployment)


SHARED_STUDIES = [
    (tolerance, "tolerance_study", dict(lp0=[0.2, 1.4], tension=[0.1, 1.1], rtol=[1e-3, 1e-6, 1e-9],
                                        atol=[1e-6, 1e-9, 1e-12], step_deg=30.0)),
    (tolerance, "tolerance_study", dict(lp0=[0.2, 1.4], tension=[0.1, 1.1], rtol=[1e-3, 1e-9], atol=[1e-6, 1e-12],
                                        step_deg=30.0, samples=1, formulations=("spherical",))),
    (attitude_step, "step_study", dict(lp0=[0.2], tension=[0.1], steps_deg=(30.0, 15.0, 10.0))),
    (initial_length, "initial_length_study", dict(lp0=[1.4], tension=[1.1], step_deg=30.0)),
]


@pytest.mark.parametrize("module, name, inputs", SHARED_STUDIES, ids=[f"{n}-{i}" for i, (_, n, _) in
                                                                     enumerate(SHARED_STUDIES)])
def test_studies_chapter_07_and_its_appendix_share_come_back_from_the_cache_bit_for_bit(module, name, inputs,
                                                                                      cache_dir, monkeypatch):
    """Chapter 07 and appendix A2 run the same studies: the second call reads the first's result from the
    on-disk cache (no map is computed) and gets every field back equal, of the same type, to a fresh run."""
    import dataclasses

    study = getattr(module, name)
    fresh = study(**inputs, cache=False)
    assert not cache_dir.exists() or not list(cache_dir.glob("*.npz"))
    first = study(**inputs)
    assert len(list(cache_dir.glob("*.npz"))) == 1

    def no_maps(*args, **kwargs):
        raise AssertionError("a map was computed although the study was in the cache")

    for target in ("deployment_map", "sampled_stop_map"):
        if hasattr(module, target):
            monkeypatch.setattr(module, target, no_maps)
    again = study(**inputs)
    with pytest.raises(AssertionError, match="a map was computed"):
        study(**inputs, cache=False)
    for field in dataclasses.fields(fresh):
        values = [getattr(result, field.name) for result in (fresh, first, again)]
        assert len({type(value) for value in values}) == 1, field.name
        arrays = [np.asarray(value) for value in values]
        assert len({a.dtype for a in arrays}) == 1, field.name
        for other in arrays[1:]:
            np.testing.assert_array_equal(other, arrays[0], err_msg=field.name)
    changed = dict(inputs, lp0=[inputs["lp0"][0] * 1.01] + list(inputs["lp0"][1:]))
    with pytest.raises(AssertionError, match="a map was computed"):
        study(**changed)  # other inputs: another key, computed afresh


def test_grid_tolerance_study_on_a_small_grid():
    study = tolerance.grid_tolerance_study([0.2, 1.4], [0.1, 1.1], [(1e-3, 1e-6, "cartesian"), (1e-3, 1e-6, "spherical"),
                                                             (1e-11, 1e-13, "cartesian")], step_deg=10.0)
    assert study.average_deployment.shape == (3, 2, 2) and study.count == 19 * 19
    assert np.all(study.ad_change[-1] == 0) and np.all(study.count_change[-1] == 0)
    ad, pfd = study.shade_changes()
    assert ad.shape == pfd.shape == (3,) and ad[-1] == pfd[-1] == 0
    direct = tetherlib.deployment_map(1.4, 1.1, 10.0, 1e-3, 1e-6)
    assert study.average_deployment[0, 1, 1] == pytest.approx(direct.average_deployment, abs=1e-12)


def test_transition_points_are_on_the_grid_and_in_the_transition():
    for lp0, tension in settings.TRANSITION_POINTS:
        assert lp0 in paper.GRID_LP0 and tension in paper.GRID_TENSION
        assert 0 < tetherlib.deployment_map(lp0, tension, 10.0).full_deployment < 100


# ------------------------------------------------------------------ quadrature and extrapolation


def synthetic_map(step_deg, function, full):
    angles = tetherlib.attitude_grid(step_deg)
    theta, phi = np.meshgrid(np.radians(angles), np.radians(angles), indexing="ij")
    values = function(theta, phi)
    outcome = np.where(full(theta, phi), FULL, STOPPED).astype(np.int8)
    return DeploymentMap(lp0=1.0, tension=1.0, drag=0.0, pitch_deg=angles, roll_deg=angles,
                         final_length=values, outcome=outcome, steps=np.zeros(values.shape, dtype=np.int64),
                         rtol=1e-8, atol=1e-10, initial_length=1e-5)


def test_trapezoid_rule_is_second_order_and_the_plain_mean_first_order():
    # mean of (1 + cos φ)/2 over the square [−π/2, π/2]² is (1 + 2/π)/2; the disc θ² + φ² < 1 (rad²)
    # has measure π / π² = 1/π of the square
    exact_ad, exact_pfd = 100 * (1 + 2 / math.pi) / 2, 100 / math.pi

    def errors(step):
        means = attitude_step.grid_means(synthetic_map(step, lambda t, p: (1 + np.cos(p)) / 2,
                                            lambda t, p: t**2 + p**2 < 1.0))
        return np.array(means) - [exact_ad, exact_ad, exact_pfd, exact_pfd]

    coarse, fine = errors(5.0), errors(1.0)
    assert abs(fine[1]) < abs(coarse[1]) / 20                    # trapezoid: O(h²)
    assert abs(coarse[0] / fine[0]) == pytest.approx(5, rel=0.1)  # plain mean: O(h)
    assert abs(fine[1]) < 1e-3 and abs(fine[3]) < 0.05


def test_trapezoid_weights_sum_to_one_with_half_weight_at_the_ends():
    weights = attitude_step.trapezoid_weights(tetherlib.attitude_grid(30.0))
    assert weights.sum() == pytest.approx(1.0)
    assert weights[0] == weights[-1] == pytest.approx(weights[1] / 2)


@pytest.mark.parametrize("order", [0.7, 1.0, 2.0, 3.3])
def test_observed_order_and_richardson_recover_a_power_law(order):
    steps = np.array([5.0, 2.5, 1.0])
    values = 3.0 - 0.4 * steps**order
    assert attitude_step.observed_order(values, steps) == pytest.approx(order, rel=1e-8)
    assert attitude_step.richardson(values, steps, order) == pytest.approx(3.0, abs=1e-12)
    estimate = attitude_step.continuous_estimate(values + 0.1 * steps, values, steps)
    assert estimate.value == values[-1] and estimate.contains(3.0)


def test_observed_order_is_nan_when_the_sequence_is_not_monotone():
    assert math.isnan(attitude_step.observed_order([1.0, 2.0, 1.5], [5.0, 2.5, 1.0]))
    assert math.isnan(attitude_step.observed_order([1.0, 1.0, 1.0], [5.0, 2.5, 1.0]))


def test_step_sequence():
    assert attitude_step.step_sequence(5.0, 1.0) == (5.0, 2.5, 1.0)
    assert attitude_step.step_sequence(30.0, 15.0) == (30.0, 22.5, 15.0)
    assert attitude_step.step_sequence(30.0, 10.0) == (30.0, 15.0, 10.0)


@pytest.fixture(scope="module")
def steps():
    return attitude_step.step_study([ROW_3[0], SLOW[0]], [ROW_3[1], SLOW[1]], (5.0, 2.5, 1.0, 0.5))


def test_extrapolated_continuous_values_lie_within_the_bars_of_a_finer_grid(steps):
    for c in range(2):
        for quantity, finer in (("AD", steps.ad_trapezoid), ("PFD", steps.pfd_trapezoid)):
            estimate = steps.estimate(c, quantity)
            assert estimate.contains(finer[c, 3]), (c, quantity, estimate, finer[c, 3])
            assert estimate.bar < 0.25


def test_paper_grid_underestimates_the_continuous_values(steps):
    # the 5° plain mean (the paper's AD and PFD) is low by more than the bar: edges count fully
    for c in range(2):
        for quantity, plain in (("AD", steps.ad_plain), ("PFD", steps.pfd_plain)):
            estimate = steps.estimate(c, quantity)
            assert plain[c, 0] < estimate.low
    assert steps.estimate(0, "AD").value - steps.ad_plain[0, 0] == pytest.approx(0.52, abs=0.02)
    # the plain AD rises monotonically as the step shrinks
    assert np.all(np.diff(steps.ad_plain, axis=1) > 0)


# ------------------------------------------------------------------ initial length


def test_initial_length_values():
    values = initial_length.initial_length_values()
    assert values[0] == pytest.approx(1e-5 / 2850) and values[-1] == pytest.approx(1e-2)
    assert values.size == 7


def test_initial_length_is_immaterial_and_acts_linearly():
    lengths = [1e-5 / 2850, 1e-5, 1e-4]
    study = initial_length.initial_length_study([ROW_3[0], ROW_6[0]], [ROW_3[1], ROW_6[1]], lengths)
    assert study.reference == 0
    assert np.all(np.abs(study.ad_change[:, 1]) < 0.01)       # 1e-5 of L_f vs 1e-5 m: < 0.01 pp
    assert np.all(study.count_change[:, 1:] == 0)
    assert np.all(study.max_length_change[:, 1] < 1e-4)
    np.testing.assert_allclose(study.ad_change[:, 2] / study.ad_change[:, 1], 10.0, rtol=0.05)
    assert np.all((study.slope[:, 1] > 0.5 * study.polar_slope) & (study.slope[:, 1] < 2 * study.polar_slope))


def test_polar_slope_is_the_closed_form_derivative():
    study = initial_length.initial_length_study([ROW_3[0]], [ROW_3[1]], [1e-6, 1e-5], step_deg=30.0)
    eps = 1e-6
    numeric = (tetherlib.polar_final_length(*ROW_3, 2 * eps) - tetherlib.polar_final_length(*ROW_3, eps)) / eps
    assert study.polar_slope[0] == pytest.approx(numeric, rel=1e-5)


# ------------------------------------------------------------------ bad inputs


@pytest.mark.parametrize("call, message", [
    (lambda: tolerance.tolerance_ladder(points=1), "points must be a whole number in [2, 200], got 1"),
    (lambda: tolerance.tolerance_ladder(loosest=1e-9, tightest=1e-3), "tightest must be smaller than loosest"),
    (lambda: tolerance.tolerance_study([1.0], [1.0, 2.0]), "lp0 and tension must have the same length, got 1 and 2"),
    (lambda: tolerance.tolerance_study([1.0], [1.0], formulations=("polar",)), "formulations must be"),
    (lambda: tolerance.tolerance_study([1.0], [1.0], rtol=[1e-3, 1e-6]), "rtol and atol must be given together"),
    (lambda: tolerance.tolerance_study([-1.0], [1.0]), "lp0 entry must be in (0, inf), got -1.0"),
    (lambda: stop_detection.missed_stops(1.0, 1.0, 1e-6, 1e-9, threshold=0.0), "threshold must be in (0, 1], got 0.0"),
    (lambda: stop_detection.stop_window(1.0, 1.0, 0.0, 0.0, end_time=-1.0), "end_time must be in (0, inf), got -1.0"),
    (lambda: stop_detection.stop_window(1.0, 1.0, 100.0, 0.0), "pitch_deg must be in [-90, 90], got 100.0"),
    (lambda: tolerance.grid_tolerance_study([1.0], [1.0], [(1e-8, 1e-10, "cartesian")]), "settings must hold at least 2"),
    (lambda: tolerance.grid_tolerance_study([1.0], [1.0], [(1e-8, 1e-10), (1e-9, 1e-11)]), "each setting must be"),
    (lambda: attitude_step.step_sequence(1.0, 5.0), "fine_step_deg must be smaller than step_deg, got 5.0 and 1.0"),
    (lambda: attitude_step.step_sequence(7.0, 1.0), "step_deg must divide 90"),
    (lambda: attitude_step.step_sequence(5.0, 90 / 19), "no IP step (a divisor of 90) lies strictly between"),
    (lambda: attitude_step.step_study([1.0], [1.0], (5.0, 1.0, 2.5)), "steps_deg must hold at least 3 strictly decreasing"),
    (lambda: attitude_step.step_study([1.0], [1.0], (5.0, 2.5, 0.7)), "step_deg must divide 90"),
    (lambda: attitude_step.trapezoid_weights([0.0, 1.0, 3.0]), "angles_deg must be equally spaced and increasing"),
    (lambda: attitude_step.observed_order([1.0, 2.0], [2.0, 1.0]), "values and steps must have 3 entries each, got 2 and 2"),
    (lambda: attitude_step.observed_order([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), "steps must be strictly decreasing"),
    (lambda: attitude_step.richardson([1.0, 2.0], [2.0, 1.0], -1.0), "order must be in (0, inf), got -1.0"),
    (lambda: initial_length.initial_length_study([1.0], [1.0], [1e-5]), "initial_lengths must have at least 2 entries, got 1"),
    (lambda: initial_length.initial_length_study([1.0], [1.0], [1e-5, 1.5]), "initial_lengths entry must be in (0, 1)"),
    (lambda: initial_length.initial_length_study([1.0], [1.0], formulation="polar"), "formulation must be one of"),
    (lambda: stop_detection.sampled_stop_map(1.0, 1.0, samples=0), "samples must be a whole number in [1, 10000], got 0"),
    (lambda: stop_detection.sampled_stop_map(1.0, 1.0, samples=2.5), "samples must be a whole number in [1, 10000], got 2.5"),
    (lambda: stop_detection.sampled_stop_map(0.0, 1.0), "lp0 must be in (0, inf), got 0.0"),
    (lambda: stop_detection.sampled_stop_map(1.0, 1.0, 7.0), "step_deg must divide 90"),
    (lambda: stop_detection.sampled_stop_map(1.0, 1.0, rtol=1.0), "rtol must be in [1e-13, 0.1), got 1.0"),
    (lambda: stop_detection.sampled_stop_map(1.0, 1.0, formulation="polar"), "formulation must be one of"),
    (lambda: stop_detection.sampled_stop_trajectory(1.0, 1.0, 0.0, 91.0), "roll_deg must be in [-90, 90], got 91.0"),
    (lambda: stop_detection.sampled_stop_study([1.0], [1.0], 1e-3, 1e-6, samples=(1, 0)), "samples must be a whole number"),
    (lambda: stop_detection.sampled_stop_grid([1.0], [-1.0], 1e-3, 1e-6), "tension_values entry must be in [0, inf), got -1.0"),
    (lambda: stop_detection.sampled_stop_grid([1.0], [1.0], 1e-3, 1e-6, formulation="polar"), "formulation must be one of"),
    (lambda: tolerance.tolerance_study([1.0], [1.0], samples=0), "samples must be a whole number in [1, 10000], got 0"),
    (lambda: stop_detection.missed_stops(1.0, 1.0, 1e-6, 1e-9, samples=-1), "samples must be a whole number"),
    (lambda: stop_detection.closest_approach(1.0, 1.0, 0.0, 0.0, max_step=0.0), "max_step must be in (0, inf), got 0.0"),
    (lambda: stop_detection.closest_approach(1.0, -1.0, 0.0, 0.0), "tension must be in [0, inf), got -1.0"),
])
def test_bad_inputs_raise_one_line_value_errors(call, message):
    with pytest.raises(ValueError) as error:
        call()
    text = str(error.value)
    assert text.startswith(message) and "\n" not in text


def test_bad_quantity_and_thresholds():
    study = attitude_step.StepStudy(lp0=np.array([1.0]), tension=np.array([1.0]), steps_deg=np.array([5.0, 2.5, 1.0]),
                         ad_plain=np.ones((1, 3)), ad_trapezoid=np.ones((1, 3)), pfd_plain=np.ones((1, 3)),
                         pfd_trapezoid=np.ones((1, 3)), rtol=1e-8, atol=1e-10)
    with pytest.raises(ValueError, match="^quantity must be 'AD' or 'PFD', got 'LD'$"):
        study.estimate(0, "LD")
    estimate = study.estimate(0, "AD")
    assert estimate.value == 1.0 and estimate.bar == 0.0


def test_the_grid_corners_that_changed_are_converged_from_rtol_1e_5():
    # the 30 x 30 grid's points that still change at loose tolerance (the chapter's whole-grid claims):
    # the library settles by rtol = 3.2e-5; the step-end detector only by 1e-10
    lp0, tension = [0.2, 0.5, 2.3], [0.1, 0.2, 3.0]
    ladder = [(1e-3, 1e-6, "spherical"), (1e-8, 1e-10, "cartesian"), (1e-3, 1e-6, "cartesian"),
              (1e-4, 1e-7, "cartesian"), (10**-4.5, 10**-7.5, "cartesian"), (1e-9, 1e-12, "cartesian"),
              (1e-10, 1e-13, "cartesian"), (1e-11, 1e-13, "cartesian")]
    study = tolerance.grid_tolerance_study(lp0, tension, ladder)
    moved = ((study.ad_change >= 0.01) | (study.count_change > 0)).sum(axis=(1, 2))
    assert list(moved) == [2, 0, 2, 1, 0, 0, 0, 0]
    assert study.ad_change[1].max() < 1e-6
    reference_ad, reference_pfd = study.average_deployment[-1], study.full_deployment[-1]
    end_moved = []
    for rtol, atol, form in ladder[:-1]:
        grid = stop_detection.sampled_stop_grid(lp0, tension, rtol, atol, 1, formulation=form, cache=False)
        counts = np.rint(np.abs(grid.full_deployment - reference_pfd) * grid.count / 100)
        end_moved.append(int(((np.abs(grid.average_deployment - reference_ad) >= 0.01) | (counts > 0)).sum()))
    # the library's defaults and rtol 1e-9 still have missed stops, rtol 1e-10 none
    assert end_moved[:2] == [5, 3] and end_moved[-2:] == [1, 0]
