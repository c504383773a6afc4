"""The first map's start (issue 33): what ``import tetherlib`` loads, numba's first load of its implementations
without ``scipy.linalg``, and numba's NumPy operator template turning scalars down at once -- each the same answer
as numba's own."""

import json
import os
import subprocess
import sys

import pytest
from numba import types

import tetherlib
from tetherlib.core import _numba

LAZY_MODULES = ("tetherlib.sweeps", "tetherlib.cache", "tetherlib.distributed", "tetherlib.full_deployment",
                "tetherlib.parameters", "tetherlib._streams")


def _python(code, **env):
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          env=dict({k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}, **env))
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_import_loads_what_a_first_map_needs_and_every_public_name_still_resolves():
    report = _python("import json, sys, tetherlib\n"
                     f"before = sorted(m for m in {LAZY_MODULES!r} if m in sys.modules)\n"
                     "names = {n: getattr(tetherlib, n).__module__ if callable(getattr(tetherlib, n)) else None "
                     "for n in tetherlib.__all__}\n"
                     "plotting = hasattr(tetherlib, 'plotting')\n"  # never loaded by `import tetherlib` (matplotlib)
                     "print(json.dumps([before, names, sorted(set(tetherlib.__all__) - set(dir(tetherlib))), "
                     "plotting]))")
    before, names, undir, plotting = report
    assert before == [] and undir == [] and not plotting
    assert names["sweep"] == "tetherlib.sweeps" and names["onset_speed"] == "tetherlib.full_deployment"
    assert names["trajectory"] == "tetherlib.trajectory" and names["to_nondimensional"] == "tetherlib.parameters"
    from tetherlib import full_deployment, parameters, sweeps

    assert tetherlib.sweep is sweeps.sweep and tetherlib.Sweep is sweeps.Sweep
    assert tetherlib.polar_final_length is full_deployment.polar_final_length
    assert tetherlib.effective_mass is parameters.effective_mass
    assert tetherlib.sweeps is sweeps and callable(tetherlib.trajectory)  # the function, not its submodule
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        tetherlib.no_such_name


NUMBA_ALONE = """
import json, numba.np.arraymath as arraymath, numba.np.linalg as linalg
print(json.dumps([arraymath._HAVE_BLAS]))
"""

FIRST_MAP = """
import json, sys, numpy as np, numba, tetherlib
tetherlib.deployment_map(1.0, 1.0, step_deg=45)
import numba.np.arraymath as arraymath, numba.np.linalg as linalg
loaded = "scipy.linalg" in sys.modules
same = arraymath.ensure_blas is linalg.ensure_blas and linalg.ensure_blas.__qualname__ == "ensure_blas"
dot = numba.njit(lambda a, b: np.dot(a, b))(np.ones(3), np.arange(3.0))
print(json.dumps([arraymath._HAVE_BLAS, loaded, same, float(dot), "scipy.linalg" in sys.modules]))
"""


def test_a_first_map_does_not_import_scipy_linalg_and_numba_learns_the_same_about_blas(tmp_path):
    """numba alone (its arraymath imported as numba does) against a first map: the same BLAS flag, numba's own
    ensure_blas back in place, scipy.linalg not imported until a function that uses BLAS compiles."""
    env = {"NUMBA_CACHE_DIR": str(tmp_path)}
    (alone,) = _python(NUMBA_ALONE, **env)
    have_blas, loaded, same, dot, loaded_after_dot = _python(FIRST_MAP, **env)
    assert have_blas == alone and not loaded and same
    assert dot == 3.0 and loaded_after_dot


def test_the_operator_template_answers_as_numbas_own():
    """Every operand pair, scalars and arrays, optional or not: the wrapped template's answer is numba's own."""
    from numba.core.registry import cpu_target
    from numba.core.typing import npydecl

    assert _numba.SCALAR_OPERATORS_SKIP_NUMPY_RULES
    generic = npydecl.NumpyRulesArrayOperator.generic
    assert generic.skips_scalars
    context = cpu_target.typing_context
    context.refresh()
    array = types.Array(types.float64, 1, "C")
    operands = [types.float64, types.int64, types.boolean, types.Optional(types.float64), array,
                types.Optional(array), types.UniTuple(types.float64, 2), types.Array(types.int64, 2, "F")]
    import operator

    compared = 0
    for op in (operator.add, operator.mul, operator.truediv, operator.lt, operator.pow):
        template = type("T", (npydecl.NumpyRulesArrayOperator,), {"key": op})(context)
        for left in operands:
            for right in operands:
                answers = []
                for template_generic in (generic.wrapped, generic):
                    try:
                        answers.append(template_generic(template, (left, right), {}))
                    except Exception:  # noqa: BLE001 -- numba reads a raising template as "not this one"
                        answers.append("raises")
                want, got = answers
                assert got == want or (want == "raises" and got is None), (op, left, right, want, got)
                compared += 1
    assert compared == 5 * len(operands) ** 2
