"""numba's internals that the kernels use, in one place, looked up once and checked.

A :class:`~tetherlib.core.kernel.Kernel` is typed and lowered straight into the library of the
dispatcher being compiled, as numba compiles its own builtins.  numba's public API has no word for
that, so this module reaches past it, and nothing else in tetherlib does:

* a typing template and a lowering for the kernel object (``numba.core.typing.templates``,
  ``numba.core.imputils.lower_builtin``);
* the compile step itself (``numba.core.compiler.compile_internal`` with ``Flags``, the caller's
  flags read from ``numba.core.targetconfig.ConfigStack``), into the target context's
  ``active_code_library``, and the call emitted by ``call_internal``;
* numba's compile events (``numba.core.event``), for the CLI's one line when a first run compiles;
* optionally, a code library's ``_optimize_functions``, set aside while a kernel is lowered into it,
  so that LLVM optimises the kernel once, with the whole dispatcher, not also on its own first.

Every name is looked up and its shape checked when this module is imported.  :data:`INLINE` says
whether all of the first two groups are there; when they are not (a numba release that renamed one),
or when ``TETHERLIB_PLAIN_NJIT=1`` is set, kernels are compiled as ordinary ``@njit`` functions with
their explicit signatures instead (:func:`~tetherlib.core.kernel.kernel`): the same operations and
so the same bits, at the cost of a slower first compile.  Without ``_optimize_functions`` kernels are
just optimised twice (:data:`OPTIMISE_ONCE` is False); that is never wrong either.
"""

import contextlib
import inspect
import os

from numba import types

REASON = ""
"""Why kernels are compiled as plain ``@njit`` functions ("" when they are compiled in place)."""

try:
    from numba.core import compiler, targetconfig
    from numba.core.base import BaseContext
    from numba.core.codegen import CPUCodeLibrary
    from numba.core.imputils import lower_builtin
    from numba.core.typing.templates import ConcreteTemplate, infer_global

    _needed = {
        "compiler.compile_internal": (compiler, "compile_internal",
                                      ["typingctx", "targetctx", "library", "func", "args", "return_type",
                                       "flags", "locals"]),
        "compiler.Flags": (compiler, "Flags", None),
        "targetconfig.ConfigStack": (targetconfig, "ConfigStack", None),
        "BaseContext.active_code_library": (BaseContext, "active_code_library", None),
        "BaseContext.call_internal": (BaseContext, "call_internal", ["self", "builder", "fndesc", "sig", "args"]),
    }
    for _name, (_owner, _attribute, _parameters) in _needed.items():
        _found = getattr(_owner, _attribute, None)
        if _found is None:
            raise ImportError(f"numba has no {_name}")
        if _parameters is not None and list(inspect.signature(_found).parameters) != _parameters:
            raise ImportError(f"numba's {_name} takes other arguments")
    for _flag in ("no_compile", "no_cpython_wrapper", "no_cfunc_wrapper", "nrt"):
        if not hasattr(compiler.Flags, _flag):
            raise ImportError(f"numba's compiler.Flags has no {_flag}")
except ImportError as _error:
    REASON = f"{_error}"

if os.environ.get("TETHERLIB_PLAIN_NJIT", "").strip() not in ("", "0"):
    REASON = "TETHERLIB_PLAIN_NJIT is set"

INLINE = not REASON
"""Whether kernels are compiled into their callers' libraries (else: plain ``@njit`` functions)."""

OPTIMISE_ONCE = INLINE and callable(getattr(CPUCodeLibrary, "_optimize_functions", None))
"""Whether a library's per-module function passes can be set aside while a kernel is lowered into it."""


def register(key, signature, lower):
    """Make numba type calls of the object ``key`` by ``signature`` and lower them with ``lower``
    (``lower(context, builder, signature, args)``), as numba's builtins are registered."""
    template = type(f"Typing_{key.__qualname__}", (ConcreteTemplate,), {"key": key, "cases": [signature]})
    infer_global(key, types.Function(template))
    lower_builtin(key, *signature.args)(lower)


def active_library(context):
    """The code library the target ``context`` is lowering into now."""
    return context.active_code_library


def compile_into(context, library, py_func, signature):
    """Type and lower ``py_func`` with ``signature`` into ``library``; its function descriptor.

    No CPython or C-callback wrapper; reference counting of arrays as in the calling kernel's flags.  Where
    :data:`OPTIMISE_ONCE`, the library's function passes are skipped for the module added here (the module
    already has the target's data layout, all that those passes set before optimising); the module passes over
    the linked whole still run, so LLVM optimises the kernel once, with its caller.  Optimisation changes no
    floating-point operation (numba asks for no fast math), so the bits are those of an ``@njit`` function.
    """
    flags = compiler.Flags()
    flags.no_compile = flags.no_cpython_wrapper = flags.no_cfunc_wrapper = True
    stack = targetconfig.ConfigStack()
    flags.nrt = bool(stack) and stack.top().is_set("nrt") and stack.top().nrt
    set_aside = OPTIMISE_ONCE and "_optimize_functions" not in vars(library)  # not already, by an outer kernel
    if set_aside:
        library._optimize_functions = _linked_as_lowered
    try:
        return compiler.compile_internal(context.typing_context, context, library, py_func, signature.args,
                                         signature.return_type, flags, locals={}).fndesc
    finally:
        if set_aside:
            del library._optimize_functions


def call(context, builder, fndesc, signature, args):
    """Emit a call of the compiled function ``fndesc`` (errors propagate to the caller)."""
    return context.call_internal(builder, fndesc, signature, args)


def _linked_as_lowered(module):
    """In place of a library's ``_optimize_functions`` while a kernel compiles into it: nothing."""


def compiles_announced(on_start):
    """A context manager in which ``on_start()`` is called once when numba starts compiling (not for a dispatcher
    loaded from its on-disk cache); where numba has no event API, it is never called."""
    try:
        from numba.core import event
    except ImportError:
        return contextlib.nullcontext()

    class Announce(event.Listener):
        said = False

        def on_start(self, event):
            if not self.said:
                self.said = True
                on_start()

        def on_end(self, event):
            pass

    return event.install_listener("numba:compile", Announce())
