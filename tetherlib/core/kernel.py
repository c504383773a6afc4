"""Kernels: float-only functions that numba compiles into the dispatcher that calls them.

numba compiles each ``@njit`` function as a library of its own -- typed, lowered to LLVM IR, then
optimised and emitted as machine code -- and a caller links the callee's IR in, to optimise and emit
it again: once per level of calls, and the stepper is four levels deep.  A :class:`Kernel` is typed
and lowered straight into the library of the dispatcher being compiled (as numba compiles its own
builtins, ``context.compile_internal``, but without a library of its own), so LLVM optimises and
emits a map's whole stepper once.  The operations are the same, and so are the bits; the machine
code is alike (LLVM inlines these calls either way); a first map compiles in less time (issue 15;
README, "First run").

A kernel has an explicit numba signature (kernels take and return floats, integers, booleans,
tuples of them and, at the top, arrays); a call from compiled code converts its arguments to it as
numba's builtins do, and one that cannot be converted is a typing error.  Called from Python, a
kernel runs its own ``@njit`` dispatcher (compiled on first use, cached on disk), or the plain
function under ``NUMBA_DISABLE_JIT=1``.  ``kernel.py_func`` is the Python function, for the engines
that recompile it (:mod:`~tetherlib.core.batch`, :mod:`~tetherlib.core.cuda`).
"""

import contextlib
import functools
import gc
import threading
import weakref

from numba import njit, types
from numba.core import compiler, targetconfig
from numba.core.dispatcher import Dispatcher
from numba.core.imputils import lower_builtin
from numba.core.typing.templates import ConcreteTemplate, infer_global

STATE = types.UniTuple(types.float64, 6)
"""A state or derivative: six floats."""
DENSE = types.UniTuple(STATE, 4)
"""The four coefficient 6-tuples of the stepper's continuous extension."""
FLOATS = types.Array(types.float64, 1, "C")
"""A writable contiguous array of floats (times, results)."""
STATES = types.Array(types.float64, 2, "C")
"""A writable contiguous n × 6 array of floats: states, one per row."""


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
        its own, which numba would optimise and emit on its own before linking it); its function descriptor.

        The function's IR is linked into the library as it was lowered: LLVM optimises it once, with the whole
        dispatcher, instead of also on its own first (the function passes numba runs on each module it adds, the
        library's ``_optimize_functions``, set aside here for the duration; 4 % of a first map's instructions).
        Optimisation passes change no floating-point operation (numba does not ask for fast math), so the bits
        are the same (``tests/test_kernel.py``).
        """
        flags = compiler.Flags()
        flags.no_compile = flags.no_cpython_wrapper = flags.no_cfunc_wrapper = True
        stack = targetconfig.ConfigStack()  # the calling kernel's flags: reference counting of arrays
        flags.nrt = bool(stack) and stack.top().is_set("nrt") and stack.top().nrt
        nested = "_optimize_functions" in vars(library)  # a kernel compiled inside another's compilation
        library._optimize_functions = _linked_as_lowered
        try:
            return compiler.compile_internal(context.typing_context, context, library, self.py_func,
                                             self.signature.args, self.signature.return_type, flags,
                                             locals={}).fndesc
        finally:
            if not nested:
                del library._optimize_functions

    @property
    def dispatcher(self):
        """The ``@njit`` dispatcher for calls from Python (compiled on first call)."""
        with self._lock:
            if self._dispatcher is None:
                self._dispatcher = njit(cache=True)(self.py_func)
            return self._dispatcher

    def __call__(self, *args):
        dispatcher = self._dispatcher or self.dispatcher
        if uncompiled(dispatcher):
            with collector_paused():
                return dispatcher(*args)
        return dispatcher(*args)

    def __repr__(self):
        return f"<kernel {self.__qualname__} {self.signature}>"


@contextlib.contextmanager
def collector_paused():
    """Python's cyclic garbage collector off for the duration, then on again (if it was on).

    While numba compiles a map's stepper, the collector would run some 300 times, walking the compiler's
    hundreds of thousands of young objects to free 28 000 (0.16 s of a first map's 2.6 s); paused, the first
    collection after the compilation frees 92 000 in 0.09 s, and peak memory is 2 MB higher (README, "First run").
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def uncompiled(dispatcher):
    """Whether the numba ``dispatcher`` has yet to compile (or load from numba's cache) anything; False for a plain
    function (``NUMBA_DISABLE_JIT=1``)."""
    return isinstance(dispatcher, Dispatcher) and not dispatcher.overloads


def _linked_as_lowered(module):
    """In place of a library's ``_optimize_functions`` while a kernel compiles: nothing (the module already has the
    target's data layout, which is all numba's function passes set before optimising)."""


def kernel(signature):
    """Decorator: the function as a :class:`Kernel` of numba signature ``signature``."""
    return lambda function: Kernel(function, signature)
