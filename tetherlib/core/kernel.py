"""Kernels: float-only functions that numba compiles into the dispatcher that calls them.

numba compiles each ``@njit`` function as a library of its own -- typed, lowered to LLVM IR, then
optimised and emitted as machine code -- and a caller links the callee's IR in, to optimise and emit
it again: once per level of calls, and the stepper is four levels deep.  A :class:`Kernel` is typed
and lowered straight into the library of the dispatcher being compiled (as numba compiles its own
builtins, but without a library of its own), so LLVM optimises and emits a map's whole stepper once.
The operations are the same, and so are the bits; the machine code is alike (LLVM inlines these calls
either way); a first map compiles in less time.  What this needs of numba's internals is in
:mod:`~tetherlib.core._numba`; where numba does not offer it, :func:`kernel` makes plain ``@njit``
functions instead.

A kernel has an explicit numba signature (kernels take and return floats, integers, booleans,
tuples of them and, at the top, arrays); a call from compiled code converts its arguments to it as
numba's builtins do, and one that cannot be converted is a typing error.  Called from Python, a
kernel runs its own ``@njit`` dispatcher (compiled on first use, cached on disk), or the plain
function under ``NUMBA_DISABLE_JIT=1``.  ``kernel.py_func`` is the Python function, for the engines
that recompile it (:mod:`~tetherlib.core.batch`, :mod:`~tetherlib.core.cuda`; :func:`python_function`).

Every dispatcher cached on disk is made by :func:`cached_njit`, whose cache files are named for the
sources of every kernel (:func:`source_hash`): numba's own check sees only the file of the function it
compiles, not those of the kernels compiled into it.
"""

import contextlib
import functools
import gc
import hashlib
import threading
import warnings
import weakref
from pathlib import Path

from numba import njit, types
from numba.extending import is_jitted

from . import _numba
from .rebuild import rebuild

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

    def __init__(self, py_func, signature, always_inline=False):
        functools.update_wrapper(self, py_func)
        self.py_func = py_func
        self.signature = signature
        self.always_inline = always_inline
        self._dispatcher = None
        self._lock = threading.Lock()
        self._compiled = weakref.WeakKeyDictionary()  # code library → the compiled function
        _numba.register(self, signature, self._lower)

    def _lower(self, context, builder, signature, args):
        """A call from a kernel being compiled: this function compiled into the same library (once), then called."""
        library = _numba.active_library(context)
        function = self._compiled.get(library)
        if function is None:
            function = self._compiled[library] = _numba.compile_into(context, library, self.py_func, self.signature,
                                                                     self.always_inline)
        return _numba.call(context, builder, function, signature, args)

    @property
    def dispatcher(self):
        """The ``@njit`` dispatcher for calls from Python (compiled on first call, cached on disk: :func:`cached_njit`)."""
        with self._lock:
            if self._dispatcher is None:
                self._dispatcher = cached_njit(self.py_func)
            return self._dispatcher

    def __call__(self, *args):
        dispatcher = self._dispatcher or self.dispatcher
        if uncompiled(dispatcher):
            return first_call(dispatcher, *args)
        return dispatcher(*args)

    def __repr__(self):
        return f"<kernel {self.__qualname__} {self.signature}>"


@contextlib.contextmanager
def collector_paused():
    """Python's cyclic garbage collector off for the duration, then on again (if it was on).

    While numba compiles a map's stepper it makes hundreds of thousands of short-lived objects, and the
    collector would walk them hundreds of times; paused, one collection after the compilation frees them.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


class NumbaCacheWarning(RuntimeWarning):
    """numba's on-disk cache cannot be used: kernels are compiled for this process only."""


def first_call(dispatcher, *args):
    """``dispatcher(*args)`` for a dispatcher that has yet to compile: the collector paused meanwhile, and a numba
    cache that cannot be written (a full disk, a read-only folder) one :class:`NumbaCacheWarning`, not an error.

    numba adds the compiled code to the dispatcher before it writes the cache file, so the call is then simply
    made again, with the code in memory.
    """
    if is_jitted(dispatcher):
        _numba.registries_loaded()
    with collector_paused():
        try:
            return dispatcher(*args)
        except OSError as error:
            if not (is_jitted(dispatcher) and dispatcher.signatures):  # not numba's cache: the call itself failed
                raise
            reason = error.strerror or str(error) or type(error).__name__
            target = f" ({error.filename})" if error.filename else ""
    warnings.warn(f"numba's cache cannot be written{target}: {reason}; kernels are compiled for this run only",
                  NumbaCacheWarning, stacklevel=3)
    return dispatcher(*args)


def uncompiled(dispatcher):
    """Whether the numba ``dispatcher`` has yet to compile (or load from numba's cache) anything; False for a plain
    function (``NUMBA_DISABLE_JIT=1``).  (Its ``overloads``, not its ``signatures``, which hash every argument type
    of every signature: 24 µs a map.)"""
    return is_jitted(dispatcher) and not dispatcher.overloads


SOURCES = Path(__file__).resolve().parent
"""The folder of the kernel sources: every ``*.py`` file in it is digested by :func:`source_hash`."""


@functools.lru_cache(maxsize=None)
def digest_sources(folder):
    """SHA-256 (hex) of the ``*.py`` files in ``folder``, names and contents, in name order (read once per process)."""
    digest = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def source_hash():
    """SHA-256 (hex) of the kernel sources, ``tetherlib/core/*.py``."""
    return digest_sources(str(SOURCES))


def cached_njit(py_func, signature=None, **options):
    """``njit(signature, cache=True, **options)`` of ``py_func``, its on-disk cache named for the kernel sources.

    numba's cache checks only the source file of the function it compiles, but the kernels it calls are compiled
    into it from other files.  So the cache files are named after the function's qualified name with
    :func:`source_hash` and :func:`compile_mode` appended: an edit to any kernel source is a new name, hence a
    compilation, never the machine code of the old sources; nor is the machine code of kernels compiled as plain
    ``@njit`` functions (numba's default error model, no vector lanes) ever loaded where they are compiled in
    place.  (The files of older sources stay until ``make clean-numba-cache``.)  The cache is
    :func:`~tetherlib.core._numba.kernel_cache`: under ``NUMBA_CACHE_DIR``, one folder for every copy of the
    package, its stamp :func:`cache_stamp`, so a fresh clone loads what another copy of the same sources compiled
    on this CPU.
    """
    named = rebuild(py_func, {}, share_globals=True)
    named.__qualname__ = f"{py_func.__qualname__}_{source_hash()[:16]}_{compile_mode()}"
    try:
        dispatcher = njit(**options)(named)  # the cache set before anything compiles
        if not is_jitted(dispatcher):  # NUMBA_DISABLE_JIT=1: the plain function, as njit(signature) gives
            return dispatcher
        cache = _numba.kernel_cache(named, cache_stamp(named))
        if cache is None:
            dispatcher.enable_caching()
        else:
            dispatcher._cache = cache
    except RuntimeError as error:  # "cannot cache function ...: no locator available": no folder can be written
        if "cannot cache" not in str(error):
            raise
        warnings.warn(f"numba's cache cannot be used ({' '.join(str(error).split())}); kernels are compiled for this "
                      "run only", NumbaCacheWarning, stacklevel=2)
        return njit(signature, **options)(py_func) if signature is not None else njit(**options)(py_func)
    if signature is not None:  # as njit(signature) does: compiled now, and for that signature only
        dispatcher.compile(signature)
        dispatcher.disable_compile()
    return dispatcher


def compile_mode():
    """How this process compiles kernels, beside their sources (the last part of :func:`cached_njit`'s names):
    ``"inline"`` (compiled into their callers, :data:`~tetherlib.core._numba.INLINE`) or ``"plain"`` (ordinary
    ``@njit`` functions), with ``o`` where LLVM optimises a dispatcher's library once
    (:data:`~tetherlib.core._numba.OPTIMISE_ONCE`) and ``f`` where it runs only the full module passes
    (:data:`~tetherlib.core._numba.FULL_PASSES_ONLY`).  Each mode gives other machine code (the plain one numba's
    default error model too), so each has cache files of its own."""
    if not _numba.INLINE:
        return "plain"
    return "inline" + ("o" if _numba.OPTIMISE_ONCE else "") + ("f" if _numba.FULL_PASSES_ONLY else "")


def cache_stamp(py_func):
    """What a cached dispatcher of ``py_func`` was compiled from: SHA-256 (hex) of the kernel sources
    (:func:`source_hash`) and of ``py_func``'s own source file (where it is not one of them)."""
    path = Path(py_func.__code__.co_filename)
    own = digest_file(str(path)) if path.resolve().parent != SOURCES else ""
    return hashlib.sha256(f"{source_hash()}\0{own}".encode()).hexdigest()


@functools.lru_cache(maxsize=None)
def digest_file(path):
    """SHA-256 (hex) of the file at ``path`` ("" where it cannot be read; read once per process)."""
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ""


def kernel(signature, always_inline=False):
    """Decorator: the function as a :class:`Kernel` of numba signature ``signature``.

    With ``always_inline``, LLVM inlines it at every call from compiled code (``alwaysinline``), whatever its size: a
    loop over the lanes that calls it becomes straight code, which LLVM vectorises, without numba typing and lowering
    its body again at every call as ``njit(inline="always")`` would (:func:`tetherlib.core.fifth_root.power_of_error`).

    Where numba's internals are not as :mod:`~tetherlib.core._numba` expects (``_numba.INLINE`` is False), the
    function is compiled as an ordinary ``@njit`` function of that signature instead (at once; callers link it
    in): same bits, slower first compile.  :func:`is_kernel` tells either kind.
    """
    return lambda function: make_kernel(function, signature, always_inline)


def make_kernel(py_func, signature, always_inline=False):
    """A :class:`Kernel` of ``py_func`` and ``signature``, or its plain ``@njit`` stand-in (see :func:`kernel`)."""
    if _numba.INLINE:
        return Kernel(py_func, signature, always_inline)
    dispatcher = cached_njit(py_func, signature)
    dispatcher.signature = signature
    dispatcher.source_function = py_func
    return dispatcher


def is_kernel(value):
    """Whether ``value`` is a kernel made by :func:`kernel` (a :class:`Kernel` or its plain stand-in)."""
    return isinstance(value, Kernel) or (is_jitted(value) and hasattr(value, "source_function"))


def python_function(kernel):
    """The Python function of a kernel made by :func:`kernel`, for engines that rebuild and recompile it."""
    return kernel.py_func if isinstance(kernel, Kernel) else kernel.source_function
