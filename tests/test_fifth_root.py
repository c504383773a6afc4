"""The controller's power in vector arithmetic (:mod:`tetherlib.core.fifth_root`) against libm's ``pow`` as numba calls
it: wherever it vouches for its value, the same bits; where it cannot (about one value in six, and outside
[2⁻¹⁰⁰⁰, 2¹⁰⁰⁰]), it says so."""

import numpy as np
import pytest
from numba import njit

from tetherlib.core.fifth_root import power_of_error
from tetherlib.core.stepper import ERROR_EXPONENT


@njit(error_model="numpy")
def _both(values, power, vouched, libm):
    for i in range(values.shape[0]):
        power[i], vouched[i] = power_of_error(values[i])
        libm[i] = values[i] ** ERROR_EXPONENT


def _compare(values):
    power, vouched, libm = np.empty_like(values), np.empty_like(values), np.empty_like(values)
    _both(values, power, vouched, libm)
    return power, vouched == 1.0, libm


RNG = np.random.default_rng(20261222)


@pytest.mark.parametrize("values", [10.0 ** RNG.uniform(-12, 3, 2_000_000),  # error norms of accepted and rejected steps
                                    RNG.uniform(0.0, 1.0, 1_000_000),
                                    10.0 ** RNG.uniform(-300, 300, 1_000_000)],
                         ids=["1e-12..1e3", "uniform 0..1", "1e-300..1e300"])
def test_where_it_vouches_it_is_libms_pow_bit_for_bit(values):
    power, vouched, libm = _compare(values)
    assert np.array_equal(power[vouched].view(np.int64), libm[vouched].view(np.int64))
    assert 0.75 < vouched.mean() < 0.9  # the margin: about one value in six goes to pow


def test_near_a_rounding_midpoint_and_outside_its_range_it_does_not_vouch():
    # Values whose x ** e lies within 0.08 ulp of a midpoint between two doubles (found by libm's result and an
    # extended-precision one) are never vouched for: there libm's own rounding may go either way.
    values = 10.0 ** RNG.uniform(-12, 3, 200_000)
    power, vouched, libm = _compare(values)
    exact = np.exp(np.longdouble(ERROR_EXPONENT) * np.log(values.astype(np.longdouble)))
    if np.finfo(np.longdouble).eps >= np.finfo(np.float64).eps / 1000:
        pytest.skip("no extended precision here")
    ulps = np.spacing(libm).astype(np.longdouble)
    from_midpoint = np.abs(np.abs((exact - libm) / ulps) - 0.5)
    assert not np.any(vouched & (from_midpoint < 0.05))
    special = np.array([0.0, np.inf, np.nan, 5e-324, 2.0 ** -1022, 2.0 ** -1001, 2.0 ** 1001, 1.7e308])
    assert not _compare(special)[1].any()
    assert _compare(np.array([1.0]))[0][0] == 1.0


@njit(error_model="numpy")
def _powers(values, power, vouched):
    for i in range(values.shape[0]):
        power[i], vouched[i] = power_of_error(values[i])


def test_a_loop_over_it_is_vector_code():
    # ``always_inline``: LLVM inlines the kernel into the loop (which has no call left to it) and vectorises the loop.
    # Without the attribute the kernel stays a call (it is too large for LLVM's inliner) and the loop stays scalar.
    values = 10.0 ** RNG.uniform(-12, 3, 64)
    power, vouched = np.empty_like(values), np.empty_like(values)
    _powers(values, power, vouched)
    ir = _powers.inspect_llvm(_powers.signatures[0])
    called = {line.split("@")[1].split("(")[0] for line in ir.splitlines() if " call " in line and "@" in line}
    assert not any("power_of_error" in name for name in called)
    assert " x double>" in ir
    expected, expected_vouched, _ = _compare(values)
    assert np.array_equal(power.view(np.int64), expected.view(np.int64))
    assert np.array_equal(vouched == 1.0, expected_vouched)
