"""Attitude dispersion: Monte Carlo probability of full deployment (chapter 10_dispersion, studies.dispersion)."""

import math

import numpy as np
import pytest
from scipy import stats

import tetherlib
from tetherlib.core.equations import LINEAR
from tetherlib.core.stepper import FULL, deploy
from studies import dispersion, paper

Z95 = stats.norm.ppf(0.975)
FIG_7 = paper.TABLE_1[5].nondimensional    # 50 mN, 17.5 kg, 4 m/s: PFD 48 %
FIG_11 = paper.TABLE_1[8].nondimensional   # 50 mN, 17.5 kg, 5 m/s: PFD 100 %
FIG_3 = paper.TABLE_1[0].nondimensional    # 100 mN, 10 kg, 5 m/s: PFD 0 %


# ---------------------------------------------------------------- sampling

def test_same_seed_same_draws_and_nested_samples():
    a = dispersion.monte_carlo(*FIG_7, 20.0, 500, 7)
    b = dispersion.monte_carlo(*FIG_7, 20.0, 500, 7)
    for name in ("pitch_deg", "roll_deg", "final_length", "outcome"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = dispersion.monte_carlo(*FIG_7, 20.0, 500, 8)
    assert not np.array_equal(a.pitch_deg, c.pitch_deg)
    # the first n of N draws are the n draws of the same seed
    small = dispersion.monte_carlo(*FIG_7, 20.0, 100, 7)
    np.testing.assert_array_equal(small.pitch_deg, a.pitch_deg[:100])
    np.testing.assert_array_equal(small.final_length, a.first(100).final_length)
    # common random numbers: the same normals scaled by sigma (no folding at these sigmas)
    p1, r1 = dispersion.sample_attitudes(1000, "gaussian", 1.0, 3)
    p2, r2 = dispersion.sample_attitudes(1000, "gaussian", 2.0, 3)
    np.testing.assert_allclose(p2, 2 * p1, rtol=1e-15)
    np.testing.assert_allclose(r2, 2 * r1, rtol=1e-15)


@pytest.mark.parametrize("distribution, sigma, bounds", [
    ("gaussian", 5.0, "fold"), ("gaussian", 60.0, "fold"), ("gaussian", 300.0, "fold"),
    ("gaussian", 60.0, "truncate"), ("uniform", None, "fold"), ("isotropic", None, "fold")])
def test_draws_inside_the_square_and_follow_the_density(distribution, sigma, bounds):
    pitch, roll = dispersion.sample_attitudes(200_000, distribution, sigma, 11, bounds)
    assert np.all(np.abs(pitch) <= 90) and np.all(np.abs(roll) <= 90)
    # P(box) from the draws vs from the density (quadrature, independent of the sampler)
    inside = np.mean((pitch > -20) & (pitch < 35) & (np.abs(roll) < 25))
    grid_pitch, grid_roll = np.linspace(-20, 35, 551), np.linspace(-25, 25, 501)
    density = dispersion.attitude_density(grid_pitch[:, None], grid_roll[None, :], distribution, sigma, bounds)
    expected = np.trapezoid(np.trapezoid(density, grid_roll, axis=1), grid_pitch)
    assert inside == pytest.approx(expected, abs=4 * math.sqrt(expected * (1 - expected) / pitch.size) + 1e-4)


@pytest.mark.parametrize("distribution, sigma, bounds", [
    ("gaussian", 3.0, "fold"), ("gaussian", 40.0, "fold"), ("gaussian", 90.0, "fold"), ("gaussian", 300.0, "fold"),
    ("gaussian", 40.0, "truncate"), ("gaussian", 90.0, "truncate"), ("uniform", None, "fold"),
    ("isotropic", None, "fold")])
def test_density_integrates_to_one(distribution, sigma, bounds):
    axis = np.linspace(-90, 90, 1441)
    density = dispersion.attitude_density(axis[:, None], axis[None, :], distribution, sigma, bounds)
    assert np.trapezoid(np.trapezoid(density, axis, axis=1), axis) == pytest.approx(1.0, abs=2e-6)


def test_gaussian_moments_for_small_sigma():
    pitch, roll = dispersion.sample_attitudes(100_000, "gaussian", 4.0, 1)
    assert np.std(pitch) == pytest.approx(4.0, rel=0.01) and np.std(roll) == pytest.approx(4.0, rel=0.01)
    assert abs(np.corrcoef(pitch, roll)[0, 1]) < 0.01
    pitch, roll = dispersion.sample_attitudes(100_000, "isotropic", None, 1)
    assert np.var(np.sin(np.radians(roll))) == pytest.approx(1 / 3, rel=0.02)


def test_fold_is_an_exact_symmetry_of_the_model():
    inside = np.array([-90.0, -37.5, 0.0, 12.25, 90.0])
    pitch, roll = dispersion.fold_attitudes(inside, inside[::-1])
    np.testing.assert_array_equal(pitch, inside)
    np.testing.assert_array_equal(roll, inside[::-1])
    raw_pitch = np.array([130.0, 30.0, 30.0, 10.0, -250.0, 45.0])
    raw_roll = np.array([20.0, 120.0, -120.0, 200.0, -95.0, 400.0])
    pitch, roll = dispersion.fold_attitudes(raw_pitch, raw_roll)
    np.testing.assert_allclose(pitch, [-50.0, 30.0, 30.0, 10.0, -70.0, 45.0], atol=1e-12)
    np.testing.assert_allclose(roll, [20.0, 60.0, -60.0, -20.0, -85.0, 40.0], atol=1e-12)
    # The unfolded attitude, integrated as given (the kernel takes any angle), deploys the same.
    lp0, tension = FIG_7
    for p_raw, r_raw, p, r in zip(raw_pitch, raw_roll, pitch, roll):
        results = [deploy(lp0, tension, 0.0, math.radians(a), math.radians(b), tetherlib.INITIAL_LENGTH, 1e-11,
                          1e-13, math.inf, 100_000, LINEAR, 0.0, 0.5, 0.0, 0.0, 0.0, 0, np.empty(0), np.empty((0, 6)))
                   for a, b in ((p_raw, r_raw), (p, r))]
        assert results[0][1] == results[1][1]
        assert results[0][0] == pytest.approx(results[1][0], abs=1e-8)


# ---------------------------------------------------------------- intervals

def wilson_by_roots(k, n, z):
    """Independent: the p with (p̂ − p)² = z² p(1 − p)/n, roots of a quadratic."""
    p_hat = k / n
    roots = np.roots([1 + z * z / n, -(2 * p_hat + z * z / n), p_hat**2])
    return float(min(roots.real)), float(max(roots.real))


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (137, 400), (999, 1000), (1, 10**6)])
def test_wilson_interval(k, n):
    low, high = dispersion.wilson_interval(k, n)
    expected = wilson_by_roots(k, n, Z95)
    assert low == pytest.approx(max(expected[0], 0.0), abs=1e-12)
    assert high == pytest.approx(min(expected[1], 1.0), abs=1e-12)
    if k == n:
        assert high == 1.0 and low == pytest.approx(n / (n + Z95**2), rel=1e-12)
    if k == 0:
        assert low == 0.0 and high == pytest.approx(Z95**2 / (n + Z95**2), rel=1e-12)


def test_wilson_coverage_on_a_known_binomial():
    rng = np.random.default_rng(5)
    for p, n in ((0.3, 200), (0.9, 60), (0.5, 1000)):
        draws = rng.binomial(n, p, 4000)
        covered = np.mean([lo <= p <= hi for lo, hi in (dispersion.wilson_interval(int(k), n) for k in draws)])
        assert 0.93 <= covered <= 0.97


def test_mean_interval_is_student_t():
    values = np.random.default_rng(2).random(57)
    expected = stats.t.interval(0.9, 56, loc=values.mean(), scale=stats.sem(values))
    np.testing.assert_allclose(dispersion.mean_interval(values, 0.9), expected, rtol=1e-13)
    assert dispersion.mean_interval(np.ones(20)) == (1.0, 1.0)


# ---------------------------------------------------------------- known answers

@pytest.mark.parametrize("pair", [FIG_11, FIG_7, FIG_3])
def test_tiny_sigma_gives_the_central_ip(pair):
    centre_length, centre_outcome = tetherlib.deploy_attitudes(*pair, [0.0], [0.0])
    result = dispersion.monte_carlo(*pair, 1e-4, 200, 3)
    assert result.full_probability == float(centre_outcome[0] == FULL)
    assert result.mean_length == pytest.approx(centre_length[0], abs=1e-6)


def test_full_deployment_everywhere_gives_p_one_with_upper_bound_one():
    assert tetherlib.deployment_map(*FIG_11).full_deployment == 100.0
    for distribution, sigma in (("uniform", None), ("gaussian", 40.0), ("isotropic", None)):
        result = dispersion.monte_carlo(*FIG_11, sigma, 2000, 4, distribution=distribution)
        assert result.full_probability == 1.0 and result.mean_length == 1.0
        low, high = result.full_interval
        assert high == 1.0 and low == pytest.approx(2000 / (2000 + Z95**2))
        assert result.mean_interval == (1.0, 1.0)
    nothing = dispersion.monte_carlo(*FIG_3, None, 500, 4, distribution="uniform")
    assert nothing.full_probability == 0.0 and nothing.full_interval[0] == 0.0


@pytest.mark.parametrize("distribution, sigma", [("uniform", None), ("gaussian", 20.0), ("isotropic", None)])
def test_monte_carlo_agrees_with_fine_grid_quadrature(distribution, sigma):
    result = dispersion.monte_carlo(*FIG_7, sigma, 20_000, 9, distribution=distribution)
    fine = tetherlib.deployment_map(*FIG_7, step_deg=1.0)
    probability, mean = dispersion.grid_probability(fine, distribution, sigma)
    low, high = result.full_interval
    assert low - 0.003 <= probability <= high + 0.003   # quadrature error at 1° is ~0.1 %
    mean_low, mean_high = result.mean_interval
    assert mean_low - 0.001 <= mean <= mean_high + 0.001
    if distribution == "uniform":
        # the paper's equal-weight grid PFD tends to the same limit as the step shrinks
        assert abs(fine.full_deployment / 100 - probability) < 0.005
        assert abs(tetherlib.deployment_map(*FIG_7).full_deployment / 100 - probability) > 0.005


def test_interval_coverage_on_the_tether():
    # Reference: quadrature on a 0.5° grid; 40 independent runs of 400 draws; ~95 % must cover it.
    reference, _ = dispersion.grid_probability(tetherlib.deployment_map(*FIG_7, step_deg=0.5), "gaussian", 25.0)
    covered = 0
    for seed in range(40):
        low, high = dispersion.monte_carlo(*FIG_7, 25.0, 400, 1000 + seed).full_interval
        covered += low <= reference <= high
    assert covered >= 34


def test_convergence_width_falls_as_one_over_root_n():
    result = dispersion.monte_carlo(*FIG_7, 30.0, 20_480, 12)
    study = dispersion.convergence(result)
    np.testing.assert_array_equal(study.samples, [10 * 2**k for k in range(12)])
    assert study.width_slope("probability") == pytest.approx(-0.5, abs=0.08)
    assert study.width_slope("mean") == pytest.approx(-0.5, abs=0.1)
    assert study.probability[-1] == result.full_probability
    explicit = dispersion.convergence(result, [100, 1000])
    np.testing.assert_array_equal(explicit.samples, [100, 1000])


def test_sigma_study_limits():
    study = dispersion.sigma_study(*FIG_7, [0.5, 10.0, 30.0, 360.0], 4000, 1)
    p = study.probability
    assert p[0] == 1.0 and p[1] > p[2] > p[3]
    # a very wide folded Gaussian is the uniform distribution on the square
    uniform = dispersion.monte_carlo(*FIG_7, None, 4000, 2, distribution="uniform")
    low, high = study.probability_interval[3]
    assert low - 0.02 <= uniform.full_probability <= high + 0.02
    assert study.mean_interval.shape == (4, 2)
    low = study.probability_interval[:, 0]
    assert study.largest_sigma(0.99) == max(s for s, lo in zip(study.sigma_deg, low) if lo >= 0.99)
    assert study.largest_sigma(0.99) in (0.5, 10.0)
    assert math.isnan(dispersion.sigma_study(*FIG_3, [5.0, 10.0], 100, 1).largest_sigma(0.5))


def test_truncation_and_fold_differ_only_for_wide_sigma():
    narrow = [dispersion.monte_carlo(*FIG_7, 15.0, 4000, 5, bounds=b).full_probability for b in dispersion.BOUNDS]
    assert narrow[0] == pytest.approx(narrow[1], abs=0.005)
    fine = tetherlib.deployment_map(*FIG_7, step_deg=1.0)
    wide = [dispersion.grid_probability(fine, "gaussian", 90.0, b)[0] for b in dispersion.BOUNDS]
    assert wide[1] - wide[0] > 0.02   # truncation keeps more mass near the well-deploying centre


# ---------------------------------------------------------------- bad inputs

@pytest.mark.parametrize("call, name", [
    (lambda: dispersion.monte_carlo(*FIG_7, 0.0, 100, 1), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, -5.0, 100, 1), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, math.nan, 100, 1), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, None, 100, 1), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, 500.0, 100, 1), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 9, 1), "samples"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100.0, 1), "samples"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, -1), "seed"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1.5), "seed"),
    (lambda: dispersion.monte_carlo(math.nan, 1.0, 10.0, 100, 1), "lp0"),
    (lambda: dispersion.monte_carlo(1.0, math.nan, 10.0, 100, 1), "tension"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1, drag=math.nan), "drag"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1, distribution="normal"), "distribution"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1, bounds="clip"), "bounds"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1, distribution="uniform"), "sigma_deg"),
    (lambda: dispersion.monte_carlo(*FIG_7, 10.0, 100, 1, confidence=1.0), "confidence"),
    (lambda: dispersion.wilson_interval(11, 10), "successes"),
    (lambda: dispersion.wilson_interval(1, 0), "trials"),
    (lambda: dispersion.mean_interval([1.0]), "values"),
    (lambda: dispersion.mean_interval([1.0, math.nan]), "values"),
    (lambda: dispersion.fold_attitudes([0.0, 1.0], [0.0]), "pitch_deg"),
    (lambda: dispersion.fold_attitudes([math.inf], [0.0]), "pitch_deg"),
    (lambda: dispersion.sigma_study(*FIG_7, [10.0, 0.0], 100), "sigma_values"),
    (lambda: dispersion.convergence(dispersion.monte_carlo(*FIG_7, 10.0, 100, 1), [5]), "sample_counts"),
    (lambda: dispersion.convergence(dispersion.monte_carlo(*FIG_7, 10.0, 100, 1), [50.5]), "sample_counts"),
    (lambda: dispersion.attitude_density(0.0, 0.0, "gaussian", 0.0), "sigma_deg"),
    (lambda: dispersion.sigma_study(*FIG_7, [10.0], 100).largest_sigma(1.5), "level"),
])
def test_bad_inputs_raise_one_line(call, name):
    with pytest.raises(ValueError) as error:
        call()
    message = str(error.value)
    assert "\n" not in message and message.startswith(name)
