"""One kernel source, several compiled versions: a Python function re-created with other globals.

A kernel keeps its Python function (``kernel.py_func``, :mod:`~tetherlib.core.kernel`), as a numba
dispatcher does.  :func:`rebuild` re-creates such a function with the very same code object but some of
the names it loads as globals bound to other objects, typically other kernels.  Two users:

* :mod:`~tetherlib.core.batch` compiles the stepper once per model of the equations of motion, the
  model's right-hand side in place of the generic one (the model is then a compile-time constant);
* :mod:`~tetherlib.core.cuda` compiles every kernel function for numba.cuda, each callee replaced
  by its CUDA device function.
"""

import types


def rebuild(function, replacements, share_globals=False):
    """``function`` re-created with the same code and closure but ``replacements`` patched into its globals.

    With ``share_globals`` (and no replacements) the copy reads the very globals of ``function``, as it would, not
    a copy of them: a second name for the same function (:func:`~tetherlib.core.kernel.cached_njit`).
    """
    if share_globals:
        if replacements:
            raise ValueError("a copy that shares its globals takes no replacements")
        namespace = function.__globals__
    else:
        namespace = dict(function.__globals__)
        namespace.update(replacements)
    copy = types.FunctionType(function.__code__, namespace, function.__name__, function.__defaults__,
                              function.__closure__)
    copy.__qualname__ = function.__qualname__
    copy.__doc__ = function.__doc__
    copy.__kwdefaults__ = function.__kwdefaults__
    return copy


def global_names(code):
    """Every global name ``code`` (or a code object nested in it) may load."""
    names, stack = set(), [code]
    while stack:
        code = stack.pop()
        names.update(code.co_names)
        stack.extend(const for const in code.co_consts if isinstance(const, types.CodeType))
    return sorted(names)
