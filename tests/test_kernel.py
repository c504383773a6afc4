"""Kernels (tetherlib.core.kernel): compiled into the dispatcher that calls them, same results as Python."""

import math

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError
from numba.types import float64

from tetherlib.core import stepper
from tetherlib.core.equations import cartesian_from_spherical, rhs_cartesian
from tetherlib.core.kernel import STATE, kernel

STATE_0 = (1.01e-3, 1.8, 0.4, 0.0, -0.3, 0.0)


@kernel(float64(float64))
def inverse(x):
    return 1.0 / x


def test_a_kernel_from_python_and_from_a_dispatcher_is_its_python_function_bit_for_bit():
    state = cartesian_from_spherical.py_func(STATE_0)
    want = rhs_cartesian.py_func(state, 2.2, 0.1)
    assert rhs_cartesian(state, 2.2, 0.1) == want
    assert njit(lambda s: rhs_cartesian(s, 2.2, 0.1))(state) == want


def test_each_calling_dispatcher_gets_its_own_copy_of_a_kernel():
    """Two dispatchers call the same kernels: each has them compiled into its own library.  (A kernel compiled
    once for all callers would only be declared in the second: found at run time in the first's machine code
    in this process, missing from the second's file in numba's cache.)"""
    first = njit(lambda s: stepper._plus_times(s, 0.5, stepper._times(2.0, s)))
    second = njit(lambda s: stepper._plus_times(s, -1.5, s))
    want_first = stepper._plus_times.py_func(STATE_0, 0.5, stepper._times.py_func(2.0, STATE_0))
    assert first(STATE_0) == want_first
    assert second(STATE_0) == stepper._plus_times.py_func(STATE_0, -1.5, STATE_0)
    libraries = {first.overloads[first.signatures[0]].library, second.overloads[second.signatures[0]].library}
    assert libraries <= set(stepper._plus_times._compiled.keys()) and len(libraries) == 2
    assert first.overloads[first.signatures[0]].library in stepper._times._compiled


def test_arguments_convert_to_the_kernels_signature():
    """An int where the signature has a float, a constant index (a literal), a tuple with an int in it."""
    call = njit(lambda: (stepper._event_value((1, 0.5, 0.0, 0.25, 0.0, 0.0), 0, True), inverse(4)))
    assert call() == (stepper._event_value.py_func((1.0, 0.5, 0.0, 0.25, 0.0, 0.0), 0, True), 0.25)


def test_a_call_that_matches_no_signature_is_a_typing_error():
    with pytest.raises(TypingError):
        njit(lambda: inverse((1.0, 2.0)))()
    with pytest.raises(TypingError):
        njit(lambda s: rhs_cartesian(s, 1.0, 0.0))(np.zeros(6))  # an array is not a 6-tuple


def test_errors_raised_in_a_kernel_reach_python():
    assert njit(lambda x: inverse(x) + 1.0)(0.5) == 3.0
    with pytest.raises(ZeroDivisionError):
        njit(lambda x: inverse(x) + 1.0)(0.0)
    with pytest.raises(ZeroDivisionError):
        inverse(0.0)


def test_a_kernel_keeps_its_python_functions_name_and_documentation():
    assert stepper.deploy.__name__ == "deploy" and stepper.deploy.__doc__ == stepper.deploy.py_func.__doc__
    assert stepper.deploy.signature.return_type.types[-1] == STATE
    assert "deploy" in repr(stepper.deploy) and math.isfinite(inverse(2.0))
