"""Attitude dispersion: probability of full deployment when the initial position is random.

The paper runs every IP of a uniform 5° grid and reports the percentage of
full deployment (PFD, Section IV).  A designer rather knows the release
attitude up to a spread, e.g. Gaussian around the local vertical.  Here the
IP (θ₀, φ₀) is drawn from a stated distribution and each draw is deployed
(:func:`tetherlib.deploy_attitudes`); the result is the probability of full
deployment P and the expected final length E[L̃], with confidence intervals.

Distributions (:data:`DISTRIBUTIONS`):

* ``"gaussian"``: θ₀, φ₀ independent N(0, σ²) around the local vertical;
* ``"uniform"``: uniform on the square [−90°, 90°]²; the paper's grid PFD is
  its quadrature, so the grid PFD tends to P as the step shrinks;
* ``"isotropic"``: the tether direction uniform on the sphere (θ₀ uniform,
  sin φ₀ uniform); unlike the square it does not over-weight the poles.

Keeping a Gaussian draw inside [−90°, 90°] (:data:`BOUNDS`):

* ``"fold"`` (default) maps each draw to the *same physical state*.  The
  equations depend on θ only through cos²θ and cos θ sin θ (period 180°), so θ
  is wrapped into [−90°, 90°); and e(θ, φ) = e(θ + 180°, 180° − φ) is the same
  tether direction, so φ beyond ±90° is reflected (φ → ±180° − φ) and the 180°
  shift of θ it brings is absorbed by the wrap.  Both are exact symmetries
  (:func:`fold_attitudes`): the folded draw deploys exactly as the unfolded
  attitude would, and the probabilities are those of the Gaussian on the
  physical attitude;
* ``"truncate"`` conditions each angle on [−90°, 90°] (renormalised; sampled
  by inverse CDF).  It is the designer's choice if the Gaussian is only meant
  as a shape inside the box; for σ ≲ 30° the two differ by < 0.3 % of the mass.

Confidence intervals: Wilson score interval for P (:func:`wilson_interval`;
exact end point 1 when every draw deploys fully), Student t for E[L̃]
(:func:`mean_interval`).  Draws use NumPy's PCG64 seeded generator: the same
seed gives the same draws, and Gaussian draws for different σ are the same
standard normals scaled by σ (common random numbers), so curves over σ are
smooth; and the first n of N draws are the n draws of the same seed (nested
samples, :func:`convergence`).
"""

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

from tetherlib._validation import check_array, check_choice, check_fraction, check_number, check_whole
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.stepper import FAILED, FULL
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_RTOL, deploy_attitudes

DISTRIBUTIONS = ("gaussian", "uniform", "isotropic")
"""The attitude distributions :func:`monte_carlo` samples."""
BOUNDS = ("fold", "truncate")
"""How a Gaussian draw is kept inside [−90°, 90°]: exact symmetry fold, or truncation."""
MAX_SIGMA_DEG = 360.0
"""Largest σ accepted (beyond it the folded Gaussian is uniform to many digits)."""
MIN_SAMPLES = 10
MAX_SAMPLES = 10**7


def _check_distribution(distribution, sigma_deg, bounds):
    check_choice("distribution", distribution, DISTRIBUTIONS)
    check_choice("bounds", bounds, BOUNDS)
    if distribution == "gaussian":
        return check_number("sigma_deg", sigma_deg, 0.0, MAX_SIGMA_DEG, low_open=True)
    if sigma_deg is not None:
        raise ValueError(f"sigma_deg applies to the gaussian distribution only; give None for {distribution!r}, "
                         f"got {sigma_deg!r}")
    return None


def _check_confidence(confidence):
    return check_fraction("confidence", confidence)


def fold_attitudes(pitch_deg, roll_deg):
    """Map attitudes given by any real angles to the same physical states with θ, φ in [−90°, 90°].

    θ is wrapped into [−90°, 90°) (the equations have period 180° in θ); φ
    outside [−90°, 90°] is reflected, φ → ±180° − φ (the direction
    e(θ, φ) = (cos θ cos φ, sin θ cos φ, sin φ) equals e(θ + 180°, 180° − φ),
    and the extra 180° of θ vanishes in the wrap).  Angles already inside
    [−90°, 90°] are returned unchanged, bit for bit.

    Parameters
    ----------
    pitch_deg, roll_deg : array_like
        Equal-length 1-D arrays of finite angles, degrees.

    Returns
    -------
    pitch_deg, roll_deg : ndarray
        The folded angles.
    """
    pitch = check_array("pitch_deg", pitch_deg)
    roll = check_array("roll_deg", roll_deg)
    if pitch.size != roll.size:
        raise ValueError(f"pitch_deg and roll_deg must have the same length, got {pitch.size} and {roll.size}")
    pitch = np.where(np.abs(pitch) <= 90.0, pitch, np.mod(pitch + 90.0, 180.0) - 90.0)
    turned = np.mod(roll + 90.0, 360.0)  # in [0, 360): 0..180 is φ + 90, 180..360 the reflected part
    reflected = np.where(turned <= 180.0, turned, 360.0 - turned) - 90.0
    roll = np.where(np.abs(roll) <= 90.0, roll, reflected)
    return pitch, roll


def sample_attitudes(samples, distribution="gaussian", sigma_deg=None, seed=0, bounds="fold"):
    """Draw initial positions (θ₀, φ₀) in degrees, inside [−90°, 90°].

    Parameters
    ----------
    samples : int
        Number of draws, in [10, 10⁷].
    distribution : {"gaussian", "uniform", "isotropic"}
        See the module docstring.
    sigma_deg : float or None
        Standard deviation σ of each angle in degrees, in (0, 360], for
        ``"gaussian"``; None otherwise.
    seed : int
        Seed of NumPy's default generator, in [0, 2³² − 1].
    bounds : {"fold", "truncate"}
        How a Gaussian draw is kept inside [−90°, 90°] (module docstring).

    Returns
    -------
    pitch_deg, roll_deg : ndarray
        θ₀ and φ₀ of every draw.
    """
    samples = check_whole("samples", samples, MIN_SAMPLES, MAX_SAMPLES)
    seed = check_whole("seed", seed, 0, 2**32 - 1)
    sigma = _check_distribution(distribution, sigma_deg, bounds)
    rng = np.random.default_rng(seed)
    if distribution == "gaussian":
        if bounds == "fold":
            pitch, roll = sigma * rng.standard_normal((samples, 2)).T
            return fold_attitudes(pitch, roll)
        uniform = rng.random((samples, 2)).T
        limit = 90.0 / sigma
        pitch, roll = sigma * stats.truncnorm.ppf(uniform, -limit, limit)
        return np.clip(pitch, -90.0, 90.0), np.clip(roll, -90.0, 90.0)
    uniform = rng.random((samples, 2)).T
    pitch = -90.0 + 180.0 * uniform[0]
    if distribution == "uniform":
        return pitch, -90.0 + 180.0 * uniform[1]
    return pitch, np.degrees(np.arcsin(np.clip(2.0 * uniform[1] - 1.0, -1.0, 1.0)))


def attitude_density(pitch_deg, roll_deg, distribution="gaussian", sigma_deg=None, bounds="fold"):
    """Probability density of the (folded) attitude distribution on [−90°, 90°]², per deg².

    For the folded Gaussian θ has the wrapped normal density Σₖ N(θ + 180°k)
    and φ the reflected one Σₖ [N(φ + 360°k) + N(180° − φ + 360°k)]; for the
    truncated Gaussian each is N/(Φ(90°/σ) − Φ(−90°/σ)); uniform: 1/180²;
    isotropic: cos φ · (π/180)/(2 · 180).

    Parameters
    ----------
    pitch_deg, roll_deg : array_like
        Angles in [−90, 90] (broadcast together).
    distribution, sigma_deg, bounds
        As for :func:`sample_attitudes`.

    Returns
    -------
    ndarray
        The density at each point.
    """
    sigma = _check_distribution(distribution, sigma_deg, bounds)
    pitch = np.asarray(pitch_deg, dtype=float)
    roll = np.asarray(roll_deg, dtype=float)
    if distribution == "uniform":
        return np.full(np.broadcast(pitch, roll).shape, 1.0 / 180.0**2)
    if distribution == "isotropic":
        return np.broadcast_to(np.cos(np.radians(roll)) * (math.pi / 180.0) / 360.0, np.broadcast(pitch, roll).shape)

    def normal(x):
        return np.exp(-0.5 * (x / sigma) ** 2) / (sigma * math.sqrt(2.0 * math.pi))

    if bounds == "truncate":
        mass = special.ndtr(90.0 / sigma) - special.ndtr(-90.0 / sigma)
        return normal(pitch) * normal(roll) / mass**2
    images = int(math.ceil(12.0 * sigma / 180.0)) + 1
    pitch_density = sum(normal(pitch + 180.0 * k) for k in range(-images, images + 1))
    roll_density = sum(normal(roll + 360.0 * k) + normal(180.0 - roll + 360.0 * k)
                       for k in range(-images, images + 1))
    return pitch_density * roll_density


def wilson_interval(successes, trials, confidence=0.95):
    """Wilson score interval for a binomial proportion.

    The set of p with |p̂ − p| ≤ z √(p(1 − p)/n), z = Φ⁻¹((1 + confidence)/2):

        (p̂ + z²/2n ∓ z √(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n).

    Its upper end is exactly 1 when every trial succeeds (and the lower end
    exactly 0 when none does).

    Parameters
    ----------
    successes, trials : int
        0 ≤ successes ≤ trials, trials ≥ 1.
    confidence : float
        In (0, 1), e.g. 0.95.

    Returns
    -------
    low, high : float
    """
    trials = check_whole("trials", trials, 1, 10**12)
    successes = check_whole("successes", successes, 0, trials)
    confidence = _check_confidence(confidence)
    z = special.ndtri(0.5 * (1.0 + confidence))
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2.0 * trials)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / trials + z * z / (4.0 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return float(low), float(high)


def mean_interval(values, confidence=0.95):
    """Student-t confidence interval for the mean of independent draws.

    mean ∓ t_{n−1} s/√n with the sample standard deviation s (ddof = 1); zero
    width when all values are equal (e.g. every draw deploys fully).

    Parameters
    ----------
    values : array_like
        At least two finite values.
    confidence : float
        In (0, 1).

    Returns
    -------
    low, high : float
    """
    values = check_array("values", values)
    if values.size < 2:
        raise ValueError(f"values must hold at least 2 entries, got {values.size}")
    confidence = _check_confidence(confidence)
    mean = float(np.mean(values))
    quantile = stats.t.ppf(0.5 * (1.0 + confidence), values.size - 1)
    half = quantile * float(np.std(values, ddof=1)) / math.sqrt(values.size)
    return mean - half, mean + half


@dataclass(frozen=True)
class MonteCarloResult:
    """Deployments from random initial positions for one (L̃′₀, T̃₀).

    Attributes
    ----------
    lp0, tension, drag : float
        L̃′₀, T̃₀, k̃.
    distribution, bounds : str
        The attitude distribution and how it is kept inside [−90°, 90°].
    sigma_deg : float or None
        σ of the Gaussian, degrees.
    seed : int
        Seed of the draws.
    confidence : float
        Level of the intervals.
    pitch_deg, roll_deg : ndarray
        The drawn IPs, degrees.
    final_length : ndarray
        L̃ at the end of each run (NaN for a failed run).
    outcome : ndarray of int8
        :data:`~tetherlib.STOPPED`, :data:`~tetherlib.FULL` or :data:`~tetherlib.FAILED`.
    """

    lp0: float
    tension: float
    drag: float
    distribution: str
    bounds: str
    sigma_deg: float | None
    seed: int
    confidence: float
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    final_length: np.ndarray
    outcome: np.ndarray

    @property
    def samples(self):
        return int(self.outcome.size)

    @property
    def full_count(self):
        return int(np.count_nonzero(self.outcome == FULL))

    @property
    def failed_count(self):
        return int(np.count_nonzero(self.outcome == FAILED))

    @property
    def full_probability(self):
        """P̂(full deployment) = share of draws reaching L̃ = 1 (NaN if any run failed)."""
        return math.nan if self.failed_count else self.full_count / self.samples

    @property
    def full_interval(self):
        """Wilson interval for P(full deployment) at :attr:`confidence` ((NaN, NaN) if any run failed)."""
        if self.failed_count:
            return math.nan, math.nan
        return wilson_interval(self.full_count, self.samples, self.confidence)

    @property
    def mean_length(self):
        """Estimate of E[L̃], the expected final length as a fraction of L_f (NaN if any run failed)."""
        return math.nan if self.failed_count else float(np.mean(self.final_length))

    @property
    def mean_interval(self):
        """Student-t interval for E[L̃] at :attr:`confidence`."""
        if self.failed_count:
            return math.nan, math.nan
        return mean_interval(self.final_length, self.confidence)

    def first(self, samples):
        """The result of the first ``samples`` draws only (for convergence studies)."""
        samples = check_whole("samples", samples, 2, self.samples)
        return MonteCarloResult(
            lp0=self.lp0, tension=self.tension, drag=self.drag, distribution=self.distribution,
            bounds=self.bounds, sigma_deg=self.sigma_deg, seed=self.seed, confidence=self.confidence,
            pitch_deg=self.pitch_deg[:samples], roll_deg=self.roll_deg[:samples],
            final_length=self.final_length[:samples], outcome=self.outcome[:samples])


def monte_carlo(lp0, tension, sigma_deg=None, samples=10_000, seed=0, *, distribution="gaussian", bounds="fold",
                confidence=0.95, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, drag=0.0, initial_length=INITIAL_LENGTH):
    """Probability of full deployment and expected final length under a random initial attitude.

    Draws ``samples`` IPs from the distribution (:func:`sample_attitudes`) and
    deploys each with the paper's model, Eqs. (4)–(6)
    (:func:`tetherlib.deploy_attitudes`).

    Parameters
    ----------
    lp0 : float
        L̃′₀ = L̇₀/(Ω L_f) (Eq. 7), > 0.
    tension : float
        T̃₀ = T₀/(m̄ L_f Ω²) (Eq. 7), ≥ 0.
    sigma_deg : float or None
        σ of each angle of the Gaussian, degrees, in (0, 360]; None for the
        uniform and isotropic distributions.
    samples : int
        Number of draws, in [10, 10⁷].
    seed : int
        Seed, in [0, 2³² − 1].
    distribution, bounds : str
        See :data:`DISTRIBUTIONS`, :data:`BOUNDS` and the module docstring.
    confidence : float
        Level of the intervals, in (0, 1).
    rtol, atol, drag, initial_length
        As for :func:`tetherlib.deployment_map`.

    Returns
    -------
    MonteCarloResult
    """
    pitch, roll = sample_attitudes(samples, distribution, sigma_deg, seed, bounds)
    confidence = _check_confidence(confidence)
    final_length, outcome = deploy_attitudes(lp0, tension, pitch, roll, rtol, atol, drag=drag,
                                             initial_length=initial_length)
    result = MonteCarloResult(
        lp0=float(lp0), tension=float(tension), drag=float(drag), distribution=distribution, bounds=bounds,
        sigma_deg=None if sigma_deg is None else float(sigma_deg), seed=int(seed), confidence=confidence,
        pitch_deg=pitch, roll_deg=roll, final_length=final_length, outcome=outcome)
    if result.failed_count:
        warnings.warn(f"{result.failed_count} of {result.samples} trajectories failed at lp0={lp0:g}, "
                      f"tension={tension:g}; estimates are NaN", RuntimeWarning, stacklevel=2)
    return result


@dataclass(frozen=True)
class Convergence:
    """Estimates from the first n draws of one Monte Carlo run, for growing n.

    Attributes
    ----------
    samples : ndarray of int
        The n values.
    probability, probability_low, probability_high : ndarray
        P̂(full) and its Wilson interval.
    mean, mean_low, mean_high : ndarray
        Estimate of E[L̃] and its t interval.
    """

    samples: np.ndarray
    probability: np.ndarray
    probability_low: np.ndarray
    probability_high: np.ndarray
    mean: np.ndarray
    mean_low: np.ndarray
    mean_high: np.ndarray

    @property
    def probability_width(self):
        return self.probability_high - self.probability_low

    @property
    def mean_width(self):
        return self.mean_high - self.mean_low

    def width_slope(self, quantity="probability"):
        """Least-squares slope of log(interval width) against log n (−½ for a Monte Carlo estimate)."""
        if quantity not in ("probability", "mean"):
            raise ValueError(f"quantity must be 'probability' or 'mean', got {quantity!r}")
        width = self.probability_width if quantity == "probability" else self.mean_width
        keep = width > 0
        if np.count_nonzero(keep) < 2:
            return math.nan
        return float(np.polyfit(np.log(self.samples[keep]), np.log(width[keep]), 1)[0])


def convergence(result, sample_counts=None):
    """Estimates and intervals from the first n draws of ``result`` (nested samples), n growing.

    Parameters
    ----------
    result : MonteCarloResult
        One run (its draws are reused, so the study costs no extra deployments).
    sample_counts : array_like of int, optional
        The n values, each in [10, result.samples]; default: 10·2ᵏ up to the total, and the total.

    Returns
    -------
    Convergence
    """
    if sample_counts is None:
        counts = [10 * 2**k for k in range(40) if 10 * 2**k < result.samples] + [result.samples]
    else:
        counts = []
        for n in check_array("sample_counts", sample_counts):
            if not n.is_integer():
                raise ValueError(f"sample_counts entries must be whole numbers, got {n!r}")
            counts.append(check_whole("sample_counts entry", int(n), MIN_SAMPLES, result.samples))
    parts = [result.first(n) for n in counts]
    probability = np.array([p.full_probability for p in parts])
    wilson = np.array([p.full_interval for p in parts])
    means = np.array([p.mean_length for p in parts])
    intervals = np.array([p.mean_interval for p in parts])
    return Convergence(samples=np.array(counts), probability=probability, probability_low=wilson[:, 0],
                       probability_high=wilson[:, 1], mean=means, mean_low=intervals[:, 0],
                       mean_high=intervals[:, 1])


def grid_probability(deployment, distribution="gaussian", sigma_deg=None, bounds="fold"):
    """P(full) and E[L̃] by quadrature over a deployment map's grid (a deterministic cross-check).

    Each IP of the grid gets weight ∝ density × trapezoid weight (half at the
    ±90° edges); the weights are normalised to sum to 1.  For the uniform
    distribution this differs from the paper's PFD, which weights every IP
    equally: the edges then count double (see the book chapter
    ``10_dispersion``).

    Parameters
    ----------
    deployment : tetherlib.DeploymentMap
        A map (the finer, the better the quadrature).
    distribution, sigma_deg, bounds
        As for :func:`monte_carlo`.

    Returns
    -------
    probability, mean_length : float
        NaN if any run of the map failed.
    """
    density = attitude_density(deployment.pitch_deg[:, None], deployment.roll_deg[None, :], distribution,
                               sigma_deg, bounds)

    def trapezoid(axis):
        weight = np.ones(axis.size)
        weight[[0, -1]] = 0.5
        return weight

    weight = density * trapezoid(deployment.pitch_deg)[:, None] * trapezoid(deployment.roll_deg)[None, :]
    weight = weight / weight.sum()
    if deployment.failed_count:
        return math.nan, math.nan
    return float(np.sum(weight * (deployment.outcome == FULL))), float(np.sum(weight * deployment.final_length))


@dataclass(frozen=True)
class SigmaStudy:
    """P(full) and E[L̃] against σ for one configuration (Gaussian, common random numbers).

    Attributes
    ----------
    sigma_deg : ndarray
        σ values, degrees.
    results : tuple of MonteCarloResult
        One run per σ.
    """

    sigma_deg: np.ndarray
    results: tuple

    @property
    def probability(self):
        return np.array([r.full_probability for r in self.results])

    @property
    def probability_interval(self):
        """Array of shape (n_sigma, 2): Wilson intervals."""
        return np.array([r.full_interval for r in self.results])

    @property
    def mean(self):
        return np.array([r.mean_length for r in self.results])

    @property
    def mean_interval(self):
        return np.array([r.mean_interval for r in self.results])

    def largest_sigma(self, level=0.99):
        """Largest σ of the study up to which every σ has the Wilson lower bound of P(full) ≥ ``level``.

        Returns NaN if even the smallest σ misses the level.
        """
        level = check_number("level", level, 0.0, 1.0, low_open=True)
        order = np.argsort(self.sigma_deg)
        low = self.probability_interval[order, 0]
        passing = np.flatnonzero(np.cumprod(low >= level))
        return float(self.sigma_deg[order][passing[-1]]) if passing.size else math.nan


def sigma_study(lp0, tension, sigma_values, samples=10_000, seed=0, *, bounds="fold", confidence=0.95,
                rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, drag=0.0):
    """:func:`monte_carlo` with a Gaussian for each σ, the same seed throughout (common random numbers).

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ and T̃₀ (Eq. 7).
    sigma_values : array_like
        σ values in degrees, each in (0, 360].
    samples, seed, bounds, confidence, rtol, atol, drag
        As for :func:`monte_carlo`.

    Returns
    -------
    SigmaStudy
    """
    sigma_values = check_array("sigma_values", sigma_values, 0.0, MAX_SIGMA_DEG, low_open=True)
    results = tuple(monte_carlo(lp0, tension, float(sigma), samples, seed, bounds=bounds, confidence=confidence,
                                rtol=rtol, atol=atol, drag=drag) for sigma in sigma_values)
    return SigmaStudy(sigma_deg=sigma_values, results=results)
