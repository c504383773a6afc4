"""Kernels (tetherlib.core.kernel): compiled into the dispatcher that calls them, same results as Python."""

import gc
import json
import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError
from numba.types import float64

from tetherlib.core import stepper
from tetherlib.core.equations import cartesian_from_spherical, rhs_cartesian
from tetherlib.core.kernel import STATE, collector_paused, kernel, uncompiled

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


# Maps and trajectories through every model and event detector, each array as the hex of its bytes (so that
# -0.0 and 0.0, or two NaNs of different payload, are told apart).
STEPPER_RUNS = """
import tetherlib


def stepper_runs():
    runs = {}
    for name, options in (("linear", {}), ("spherical", {"formulation": "spherical"}), ("drag", {"drag": 0.3}),
                          ("exact", {"gravity": "exact", "length_ratio": 0.01, "mass_fraction": 0.8}),
                          ("massive", {"tether_mass_ratio": 0.2})):
        result = tetherlib.deployment_map(1.8332, 2.1891, step_deg=45, **options)
        runs[name] = [result.final_length, result.outcome, result.steps, result.duration]
    for checks in (0, 1, 3):
        result = tetherlib.trajectory(0.5, 0.1, 10, 20, event_checks=checks, rtol=1e-6, atol=1e-9)
        runs[f"trajectory, event_checks={checks}"] = [result.time, result.state]
    return {name: [array.tobytes().hex() for array in arrays] for name, arrays in runs.items()}
"""


def test_the_compiled_stepper_is_its_python_source_bit_for_bit():
    """numba's machine code (the kernels compiled into each model's dispatcher, optimised by LLVM once, min and
    max as kernels) against the very source run by CPython (``NUMBA_DISABLE_JIT=1``, in a process of its own)."""
    python = subprocess.run([sys.executable, "-c", STEPPER_RUNS + "import json; print(json.dumps(stepper_runs()))"],
                            env=dict(os.environ, NUMBA_DISABLE_JIT="1"), capture_output=True, text=True, check=True)
    assert_the_runs_of_this_process(json.loads(python.stdout))


def assert_the_runs_of_this_process(want):
    """``want``, the :data:`STEPPER_RUNS` of another process, equal to this process's, bit for bit."""
    namespace = {}
    exec(STEPPER_RUNS, namespace)
    got = namespace["stepper_runs"]()
    assert got.keys() == want.keys() and len(got) == 8
    for name in want:
        assert got[name] == want[name], name


SPECIAL = (0.0, -0.0, 1.5, -2.0, math.inf, -math.inf, math.nan)


def _bits(x):
    return struct.pack("<d", x)


def test_min_and_max_are_pythons_for_two_floats():
    """The kernels in place of numba's builtins: the first argument unless the second is smaller (larger), as
    Python's min and max, for signed zeros, infinities and NaN too."""
    pairs = [(a, b) for a in SPECIAL for b in SPECIAL]
    compiled = njit(lambda a, b: (stepper._min(a, b), stepper._max(a, b)))
    for a, b in pairs:
        low, high = compiled(a, b)
        assert (_bits(low), _bits(high)) == (_bits(min(a, b)), _bits(max(a, b))), (a, b)
        assert (_bits(stepper._min(a, b)), _bits(stepper._max(a, b))) == (_bits(min(a, b)), _bits(max(a, b)))


def test_the_collector_is_paused_for_the_duration_only_and_left_as_the_caller_had_it():
    with collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()
    with pytest.raises(ZeroDivisionError), collector_paused():
        1.0 / 0.0
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()  # a collector the caller switched off stays off
    finally:
        gc.enable()


def test_a_dispatcher_is_uncompiled_until_its_first_call_and_a_kernel_pauses_the_collector_for_it(monkeypatch):
    compiled = njit(lambda x: 2.0 * x)
    assert uncompiled(compiled) and not uncompiled(compiled.py_func)
    compiled(1.0)
    assert not uncompiled(compiled)
    seen = []

    def recording(x):
        seen.append(gc.isenabled())
        return x

    twice = kernel(float64(float64))(lambda x: 2.0 * x)
    monkeypatch.setattr(twice, "_dispatcher", recording)  # stands for its dispatcher: not a numba one
    assert twice(1.5) == 1.5 and seen == [True]
    fresh = njit(lambda x: 3.0 * x)
    monkeypatch.setattr(twice, "_dispatcher", fresh)
    monkeypatch.setattr(gc, "disable", lambda: seen.append("paused"))
    assert twice(1.5) == 4.5 and seen == [True, "paused"]


def test_where_numba_lacks_what_kernels_need_they_are_plain_njit_functions_with_the_same_bits():
    """numba's internals (tetherlib.core._numba) not as expected, as after a numba release changed one's arguments:
    every kernel is an ordinary ``@njit`` function of its signature, and every map and trajectory is the same bits."""
    renamed = ("import numba.core.compiler as compiler\noriginal = compiler.compile_internal\n"
               "compiler.compile_internal = lambda *arguments, **keywords: original(*arguments, **keywords)\n")
    report = ("from tetherlib.core import _numba, stepper\nfrom numba.extending import is_jitted\n"
              "import json; print(json.dumps([_numba.INLINE, _numba.REASON, is_jitted(stepper.deploy), "
              "stepper_runs()]))")
    plain = subprocess.run([sys.executable, "-c", renamed + STEPPER_RUNS + report], capture_output=True, text=True,
                           check=True)
    inline, reason, jitted, want = json.loads(plain.stdout)
    assert not inline and reason == "numba's compiler.compile_internal takes other arguments" and jitted
    assert_the_runs_of_this_process(want)


def test_numbas_internals_are_found_here():
    from tetherlib.core import _numba

    assert _numba.INLINE and _numba.OPTIMISE_ONCE and _numba.REASON == ""
    assert _numba.FULL_PASSES_ONLY and _numba.KERNEL_COMPILER is not None


def test_a_map_dispatcher_is_optimised_once_and_keeps_no_copy_of_an_inlined_kernel(tmp_path):
    """The lane kernel's library, compiled in a fresh process with an empty cache: no function passes of its own,
    the full module passes alone (it counts no references), and only the functions still called are left in it."""
    report = ("import json, tetherlib\n"
              "from tetherlib.core import _numba, batch\n"
              "tetherlib.deployment_map(1.8332, 2.1891, step_deg=30.0)\n"
              "compiled = batch.deploy_range_for(1)\n"
              "library = compiled.overloads[compiled.signatures[0]].library\n"
              "print(json.dumps([vars(library).get('_optimize_functions') is _numba._linked_as_lowered,\n"
              "                  getattr(vars(library).get('_optimize_final_module'), 'func', None)\n"
              "                  is _numba._full_passes_only,\n"
              "                  [f.name for f in library.get_defined_functions()]]))\n")
    run = subprocess.run([sys.executable, "-c", report], capture_output=True, text=True, check=True,
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), TETHERLIB_SHIPPED_KERNELS="0"))  # compiled here
    functions_passes_skipped, full_passes_only, defined = json.loads(run.stdout.splitlines()[-1])
    assert functions_passes_skipped and full_passes_only
    assert not any("_plus_times" in name or "_rms_norm" in name for name in defined)  # inlined, then dropped
    assert any("deploy_lanes_linear" in name for name in defined)
    assert isinstance(stepper.deploy, type(inverse))  # a Kernel, compiled into its callers
