"""Kernel functions: plain Python compiled by numba into the kernel that calls them.

numba compiles each ``@njit`` function on its own: its own LLVM module, optimised and turned into
machine code, then linked into each caller and optimised and turned into machine code again there,
once per level of calls.  A :class:`Kernel` is compiled where it is called instead, the way numba
compiles its own library functions (``context.compile_internal``): typed and lowered once for its
signature, its LLVM IR linked into the calling kernel, which alone is optimised and emitted, once.
The machine code is the same (LLVM inlines the same functions either way); a first map compiles in
less time (issue 15; README, "First run").

A kernel has an explicit numba signature (the kernels take and return floats, ints, booleans and
tuples of them, so it is short); calls from other kernels convert their arguments to it as numba's
builtins do.  Called from Python, a kernel runs its own ``@njit`` dispatcher (compiled on first use,
cached on disk) -- or the plain function under ``NUMBA_DISABLE_JIT=1``.  ``kernel.py_func`` is the
Python function, for the engines that recompile it (:mod:`~tetherlib.core.batch`, :mod:`~tetherlib.core.cuda`).
"""

import functools
import threading
import weakref

from numba import njit, types
from numba.core import compiler, targetconfig
from numba.core.imputils import lower_builtin
from numba.core.typing.templates import ConcreteTemplate, infer_global

STATE = types.UniTuple(types.float64, 6)
"""A state or derivative: six floats."""
DENSE = types.UniTuple(STATE, 4)
"""The four coefficient 6-tuples of the stepper's continuous extension."""


class Kernel:
    """A kernel function with numba signature ``signature`` (see the module's docstring)."""

    def __init__(self, py_func, signature):
        functools.update_wrapper(self, py_func)
        self.py_func = py_func
        self.signature = signature
        self._dispatcher = None
        self._lock = threading.Lock()
        self._compiled = weakref.WeakKeyDictionary()  # code library → the compiled function
        template = type(f"Typing_{py_func.__qualname__}", (ConcreteTemplate,), {"key": self, "cases": [signature]})
        infer_global(self, types.Function(template))
        lower_builtin(self, *signature.args)(self._lower)

    def _lower(self, context, builder, signature, args):
        """A call from a kernel being compiled: this function compiled into the same library (once), then called."""
        library = context.active_code_library
        function = self._compiled.get(library)
        if function is None:
            function = self._compiled[library] = self._compile(context, library)
        return context.call_internal(builder, function, signature, args)

    def _compile(self, context, library):
        """Type and lower the function into ``library`` (as numba's ``compile_subroutine``, without a library of
        its own, which numba would optimise and emit on its own before linking it); its function descriptor."""
        flags = compiler.Flags()
        flags.no_compile = flags.no_cpython_wrapper = flags.no_cfunc_wrapper = True
        stack = targetconfig.ConfigStack()  # the calling kernel's flags: reference counting of arrays
        flags.nrt = bool(stack) and stack.top().is_set("nrt") and stack.top().nrt
        return compiler.compile_internal(context.typing_context, context, library, self.py_func, self.signature.args,
                                         self.signature.return_type, flags, locals={}).fndesc

    @property
    def dispatcher(self):
        """The ``@njit`` dispatcher for calls from Python (compiled on first call)."""
        with self._lock:
            if self._dispatcher is None:
                self._dispatcher = njit(cache=True)(self.py_func)
            return self._dispatcher

    def __call__(self, *args):
        return self.dispatcher(*args)

    def __repr__(self):
        return f"<kernel {self.__qualname__} {self.signature}>"


def kernel(signature):
    """Decorator: the function as a :class:`Kernel` of numba signature ``signature``."""
    return lambda function: Kernel(function, signature)
