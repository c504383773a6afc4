"""orbit_phase, the straight-line (cos ν, sin ν) of the eccentric models, against libm and a higher-precision truth.

The truth is x87 extended precision (``np.longdouble``, a 64-bit significand: its sin and cos err by about 2⁻⁶⁴
relatively, a thousandth of a double's ulp), so that an error of 1 ulp of a double is measured to about 0.01 ulp
(libm's correctly rounded values come out at ≤ 0.52 ulp by it).
"""

import math

import numpy as np
import pytest
from numba import njit

from tetherlib.core.equations import ORBIT_PHASE_RANGE, orbit_phase

pytestmark = pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63, reason="needs x87 extended precision as the truth")


@njit
def _phases(anomalies):
    cosines, sines = np.empty_like(anomalies), np.empty_like(anomalies)
    for i in range(anomalies.size):
        cosines[i], sines[i] = orbit_phase(anomalies[i])
    return cosines, sines


def _ulps(values, truth):
    """|values − truth| in ulps of the double nearest the truth."""
    spacing = np.spacing(np.abs(truth.astype(np.float64))).astype(np.longdouble)
    return (np.abs(values.astype(np.longdouble) - truth) / spacing).astype(np.float64)


def _anomalies():
    """Arguments a deployment meets (ν₀ in [−2π, 2π], as ``true_anomaly_deg`` accepts, plus up to tens of orbits),
    those next to the multiples of π/2 (where the reduction cancels), tiny ones, and sparse large ones."""
    rng = np.random.default_rng(20261222)
    multiples = np.arange(-8, 130) * (np.pi / 2)
    near = [np.nextafter(multiples, np.inf), multiples, np.nextafter(multiples, -np.inf)]
    near += [multiples + d for d in (1e-15, -1e-15, 1e-9, -1e-9, 1e-4, -1e-4)]
    near += [np.full(1, v) for v in (np.pi / 4, -np.pi / 4, 3 * np.pi / 4, 5 * np.pi / 4)]
    return np.concatenate([rng.uniform(-2 * np.pi, 2 * np.pi, 200_000), rng.uniform(-2 * np.pi, 200.0, 200_000),
                           10.0 ** rng.uniform(-300, 0, 20_000) * rng.choice([-1, 1], 20_000),
                           rng.uniform(-ORBIT_PHASE_RANGE, ORBIT_PHASE_RANGE, 100_000), *near])


def test_within_one_ulp_of_the_truth():
    anomalies = _anomalies()
    cosines, sines = _phases(anomalies)
    exact = anomalies.astype(np.longdouble)
    assert _ulps(cosines, np.cos(exact)).max() <= 1.0
    assert _ulps(sines, np.sin(exact)).max() <= 1.0


def test_libm_within_one_ulp_and_mostly_equal():
    anomalies = _anomalies()[:200_000]
    cosines, sines = _phases(anomalies)
    libm_cos = np.array([math.cos(a) for a in anomalies])
    libm_sin = np.array([math.sin(a) for a in anomalies])
    for ours, theirs in ((cosines, libm_cos), (sines, libm_sin)):
        apart = np.abs(ours - theirs) / np.spacing(np.abs(theirs))
        assert apart.max() <= 1.0
        assert np.mean(ours == theirs) > 0.9  # fdlibm's polynomials: below 1 ulp, mostly correctly rounded


def test_exact_values():
    assert orbit_phase(0.0) == (1.0, 0.0)
    assert orbit_phase(-0.0) == (1.0, 0.0)
    for tiny in (5e-324, 1e-300, 1e-20, -1e-20, 1e-9):
        assert orbit_phase(tiny) == (1.0, tiny)  # cos ν = 1 and sin ν = ν below half an ulp of 1 (of ν's size)
    # the quadrants: the signs and the swap of cos and sin, at ν = n π/2 + 0.3
    for n in range(-8, 9):
        cosine, sine = orbit_phase(n * math.pi / 2 + 0.3)
        assert cosine == pytest.approx(math.cos(n * math.pi / 2 + 0.3), rel=4e-16)
        assert sine == pytest.approx(math.sin(n * math.pi / 2 + 0.3), rel=4e-16)


def test_python_function_same_bits():
    """NUMBA_DISABLE_JIT's plain Python (and the CUDA engine's recompilation) compute the same bits."""
    anomalies = _anomalies()[::97]
    cosines, sines = _phases(anomalies)
    plain = np.array([orbit_phase.py_func(a) for a in anomalies])
    assert plain[:, 0].tobytes() == cosines.tobytes() and plain[:, 1].tobytes() == sines.tobytes()
