"""numba's internals that the kernels use, in one place, looked up once and checked.

A :class:`~tetherlib.core.kernel.Kernel` is typed and lowered straight into the library of the
dispatcher being compiled, as numba compiles its own builtins.  numba's public API has no word for
that, so this module reaches past it, and nothing else in tetherlib does:

* a typing template and a lowering for the kernel object (``numba.core.typing.templates``,
  ``numba.core.imputils.lower_builtin``);
* the compile step itself (``numba.core.compiler.compile_internal`` with ``Flags``, the caller's
  flags read from ``numba.core.targetconfig.ConfigStack``), into the target context's
  ``active_code_library``, and the call emitted by ``call_internal``; where numba's
  ``CompilerBase``, ``DefaultPassBuilder`` and passes are as expected, with numba's nopython
  pipeline less the passes for features no kernel uses (:data:`KERNEL_COMPILER`);
* numba's compile events (``numba.core.event``), for the CLI's one line when a first run compiles;
* optionally, a code library's ``_optimize_functions``, set aside once a kernel is lowered into it,
  so that LLVM optimises the kernel (and the dispatcher's own function) once, with the whole
  dispatcher, not also on its own first; its ``_optimize_final_module``, where the dispatcher counts
  no references, reduced to numba's full module passes (without the cheap round before them, which
  only gathers reference counts for numba's pruning); and its ``_final_module``, whose kernel
  functions are made ``linkonce_odr``, so that LLVM drops each once it is inlined everywhere
  (:func:`compile_into`);
* ``numba.np.linalg.ensure_blas``, replaced for the moment numba first loads its implementations
  (:func:`registries_loaded`), so that learning whether SciPy's BLAS is there does not import
  ``scipy.linalg`` (a fifth of a second of every first map, cold or warm);
* ``numba.core.typing.npydecl.NumpyRulesArrayOperator.generic``, wrapped so that an operator on
  scalars is turned down at once, not after NumPy's loop for it has been looked up
  (:func:`scalar_operators_skip_numpy_rules`);
* numba's cache classes (``numba.core.caching``: ``FunctionCache``, its implementation's
  ``_locator_classes``, the cache file's ``_index_name``), for a cache whose files do not depend on the
  folder the package is in (:func:`kernel_cache`), so that a fresh clone or a reinstalled package loads
  the kernels another copy of the same sources compiled, or the package's own (:data:`SHIPPED_KERNELS`).

Every name is looked up and its shape checked when this module is imported.  :data:`INLINE` says
whether all of the first two groups are there; when they are not (a numba release that renamed one),
or when ``TETHERLIB_PLAIN_NJIT=1`` is set, kernels are compiled as ordinary ``@njit`` functions with
their explicit signatures instead (:func:`~tetherlib.core.kernel.kernel`): the same operations and
so the same bits, at the cost of a slower first compile.  Without ``_optimize_functions`` kernels are
just optimised twice (:data:`OPTIMISE_ONCE` is False); that is never wrong either.
"""

import contextlib
import functools
import importlib.machinery
import importlib.util
import inspect
import os
import sys

from numba import types

REASON = ""
"""Why kernels are compiled as plain ``@njit`` functions ("" when they are compiled in place)."""

try:
    from numba.core import compiler, targetconfig
    from numba.core.base import BaseContext
    from llvmlite import binding as ll
    from numba.core.codegen import CPUCodegen, CPUCodeLibrary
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

def scalar_operators_skip_numpy_rules():
    """Make numba's typing template for NumPy's operators turn down operands with no array among them at once.

    numba types ``x * y`` by trying every template of ``operator.mul``; the one for arrays
    (``NumpyRulesArrayOperator``) finds NumPy's ufunc loop for the operands' types before it checks that one of
    them is an array, and returns None when none is -- 1 400 lookups, about 0.2 s of CPU, in a first map.  The
    wrapper returns None before the lookup when no operand (an optional one as its type) is array-like: the same
    answer for the same operands (for scalars, the template raised a typing error or returned None; numba reads
    both as "not this template"), so typing and the machine code are as before.  numba's own in-place and unary
    operator templates already check first.  Done once; where the class is not as expected, nothing is changed.
    """
    try:
        from numba.core.typing import npydecl
    except ImportError:
        return False
    template = getattr(npydecl, "NumpyRulesArrayOperator", None)
    generic = vars(template).get("generic") if isinstance(template, type) else None
    if generic is None or getattr(generic, "skips_scalars", False):
        return generic is not None
    if list(inspect.signature(generic).parameters) != ["self", "args", "kws"]:
        return False
    array_like, optional = types.ArrayCompatible, types.Optional

    def generic_skipping_scalars(self, args, kws):
        if not any(isinstance(arg.type if isinstance(arg, optional) else arg, array_like) for arg in args):
            return None
        return generic(self, args, kws)

    generic_skipping_scalars.skips_scalars = True
    generic_skipping_scalars.wrapped = generic
    generic_skipping_scalars.__doc__ = generic.__doc__
    template.generic = generic_skipping_scalars
    return True


SCALAR_OPERATORS_SKIP_NUMPY_RULES = scalar_operators_skip_numpy_rules()
"""Whether :func:`scalar_operators_skip_numpy_rules` could be applied (numba as expected)."""

OPTIMISE_ONCE = INLINE and callable(getattr(CPUCodeLibrary, "_optimize_functions", None))
"""Whether a library's per-module function passes can be set aside once a kernel is lowered into it."""

FULL_PASSES_ONLY = (INLINE and callable(getattr(CPUCodeLibrary, "_optimize_final_module", None))
                    and callable(getattr(CPUCodegen, "_module_pass_manager", None)))
"""Whether a library's final optimisation can be reduced to numba's full module passes (see :func:`compile_into`)."""


def _kernel_compiler():
    """numba's ``Compiler`` with the passes of its nopython pipeline that a kernel never needs left out, or None where
    numba's pipeline is not as expected (then :func:`compile_into` runs numba's own).

    Kernels are plain functions of floats, integers, booleans, tuples and arrays: no ``with`` block, no closure,
    no ``literally`` or ``literal_unroll``, no parfor, no string, no arithmetic on whole arrays.  numba's passes
    for those (:func:`_kernel_skips`; ``NopythonRewrites`` is the rewrite of string-literal indexing and the fusion
    of array expressions) find nothing to do in a kernel, but each walks its IR, and some recompute its use-def
    chains; left out, the IR typed and lowered is the same, hence the machine code.  A kernel that used a
    ``with`` block, a closure, ``literally`` or ``literal_unroll`` would fail to compile (an error, never other
    bits); string-literal indexing or arithmetic on whole arrays would be compiled without numba's rewrite of it
    (the same operations, unfused).
    """
    try:
        from numba.core import compiler_machinery, typed_passes, untyped_passes
    except ImportError:
        return None
    skipped = tuple(getattr(module, name, None) for module, name in _kernel_skips(untyped_passes, typed_passes))
    builder = getattr(compiler, "DefaultPassBuilder", None)
    base = getattr(compiler, "CompilerBase", None)
    if None in skipped or builder is None or not isinstance(base, type) or not hasattr(base, "define_pipelines"):
        return None

    class KernelCompiler(base):
        def define_pipelines(self):
            full = builder.define_nopython_pipeline(self.state)
            manager = compiler_machinery.PassManager("kernel")
            for pass_class, description in full.passes:
                if pass_class not in skipped:
                    manager.add_pass(pass_class, description)
            manager.finalize()
            return [manager]

    return KernelCompiler


def _kernel_skips(untyped_passes, typed_passes):
    """The (module, name) of the passes :func:`_kernel_compiler` leaves out."""
    return ((untyped_passes, "WithLifting"), (untyped_passes, "InlineClosureLikes"),
            (untyped_passes, "MakeFunctionToJitFunction"), (untyped_passes, "FindLiterallyCalls"),
            (untyped_passes, "LiteralUnroll"), (typed_passes, "NopythonRewrites"),
            (typed_passes, "DumpParforDiagnostics"))


KERNEL_COMPILER = _kernel_compiler() if INLINE else None
"""The pipeline :func:`compile_into` compiles kernels with (None: numba's own, ``compile_internal``), and the maps'
dispatchers (``pipeline_class``, :func:`tetherlib.core.batch.deploy_range_for`), which use none of those features
either."""


def register(key, signature, lower):
    """Make numba type calls of the object ``key`` by ``signature`` and lower them with ``lower``
    (``lower(context, builder, signature, args)``), as numba's builtins are registered."""
    template = type(f"Typing_{key.__qualname__}", (ConcreteTemplate,), {"key": key, "cases": [signature]})
    infer_global(key, types.Function(template))
    lower_builtin(key, *signature.args)(lower)


def active_library(context):
    """The code library the target ``context`` is lowering into now."""
    return context.active_code_library


def compile_into(context, library, py_func, signature, always_inline=False):
    """Type and lower ``py_func`` with ``signature`` into ``library``; its function descriptor.

    No CPython or C-callback wrapper; reference counting of arrays and the error model as in the calling kernel's
    flags.  Where
    :data:`OPTIMISE_ONCE`, the library's function passes are skipped from now on, for the module added here and
    the dispatcher's own (the modules already have the target's data layout, all that those passes set before
    optimising); the module passes over the linked whole still run, so LLVM optimises the kernel once, with its
    caller.  Where :data:`FULL_PASSES_ONLY` and the caller counts no references (the lane kernel), those module
    passes are numba's full ones alone (:func:`_full_passes_only`).  The kernel's function is made
    ``linkonce_odr`` (:func:`_link_once`), and with ``always_inline`` LLVM's ``alwaysinline``: LLVM inlines it at every
    call, so that a loop over lanes that calls it is straight code, which it vectorises.  Optimisation changes no floating-point operation (numba asks for no
    fast math), so the bits are those of an ``@njit`` function; on the first default map the three take about a
    quarter of LLVM's time off (0.93 → 0.70 s of CPU, the fastest of five runs each).
    """
    flags = compiler.Flags()
    flags.no_compile = flags.no_cpython_wrapper = flags.no_cfunc_wrapper = True
    stack = targetconfig.ConfigStack()
    flags.nrt = bool(stack) and stack.top().is_set("nrt") and stack.top().nrt
    if stack and stack.top().is_set("error_model"):  # the caller's: "numpy" for the lane kernel (core/lanes.py)
        flags.error_model = stack.top().error_model
    if OPTIMISE_ONCE:  # from now on, for the kernels and the dispatcher's own module alike
        library._optimize_functions = _linked_as_lowered
    if FULL_PASSES_ONLY and not flags.nrt and "_optimize_final_module" not in vars(library):
        library._optimize_final_module = functools.partial(_full_passes_only, library)
    if KERNEL_COMPILER is None:
        fndesc = compiler.compile_internal(context.typing_context, context, library, py_func, signature.args,
                                           signature.return_type, flags, locals={}).fndesc
    else:  # as compile_internal does, with the kernel pipeline
        fndesc = KERNEL_COMPILER(context.typing_context, context, library, signature.args, signature.return_type,
                                 flags, {}).compile_extra(py_func).fndesc
    _link_once(library, fndesc.mangled_name, always_inline)
    return fndesc


def _link_once(library, name, always_inline=False):
    """Make the function ``name`` just compiled into ``library`` ``linkonce_odr``: its callers in the library (the
    only ones: each library compiles its own kernels) have it inlined or call it, and LLVM need neither optimise
    nor emit a copy of its own that nothing calls; with ``always_inline``, ``alwaysinline`` too.  Where numba's
    library is not as expected, nothing is changed."""
    module = getattr(library, "_final_module", None)
    try:
        function = module.get_function(name)
    except (AttributeError, NameError):
        return
    if not function.is_declaration and function.linkage == ll.Linkage.external:
        function.linkage = ll.Linkage.linkonce_odr
        if always_inline:
            function.add_function_attribute("alwaysinline")


def _full_passes_only(library):
    """In place of the ``_optimize_final_module`` of a library that counts no references: numba's full module passes
    alone (numba runs a cheap round first, to gather reference-count operations for its pruning; without reference
    counting there is nothing to gather, and the full passes optimise the module as they would after it)."""
    codegen = library._codegen
    manager, builder = codegen._module_pass_manager()
    manager.run(library._final_module, builder)


def call(context, builder, fndesc, signature, args):
    """Emit a call of the compiled function ``fndesc`` (errors propagate to the caller)."""
    return context.call_internal(builder, fndesc, signature, args)


def _linked_as_lowered(module):
    """In place of a library's ``_optimize_functions`` once a kernel is compiled into it: nothing (the module passes
    over the linked whole optimise every function)."""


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


def registries_loaded():
    """numba's implementations loaded (``refresh`` of the CPU target, as before numba's first compilation or cache
    load), without importing ``scipy.linalg``; idempotent, cheap after the first call.

    When numba first loads its implementations, ``numba.np.arraymath`` asks whether BLAS is there by importing
    ``scipy.linalg.cython_blas``, which imports all of ``scipy.linalg``: about 0.2 s of CPU, for a flag that only
    ``np.correlate`` and ``np.convolve`` read.  Here numba's ``ensure_blas`` is, for that moment, a check that
    the extension module is installed (found, not imported) followed by numba's own integer-width check, so the
    flag is the same (unless that module is installed but cannot be imported); numba's ``ensure_blas`` is put
    back before anything else can call it (numba's compiler lock is held), and a BLAS-using function still
    imports SciPy when it is compiled.  Where numba's names are not as expected, numba loads as it would.
    """
    if "numba.np.arraymath" in sys.modules:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    with global_compiler_lock:
        if "numba.np.arraymath" in sys.modules:
            return
        try:
            from numba.np import linalg
        except ImportError:
            linalg = None
        original = getattr(linalg, "ensure_blas", None)
        width_checked = getattr(linalg, "_check_lapack_int_width", None)
        if not (callable(original) and callable(width_checked)):
            cpu_target.target_context.refresh()
            return

        def ensure_blas_found():
            if not _cython_blas_installed():
                raise ImportError("scipy 0.16+ is required for linear algebra")
            width_checked()

        linalg.ensure_blas = ensure_blas_found
        try:
            cpu_target.target_context.refresh()
        finally:
            linalg.ensure_blas = original
            arraymath = sys.modules.get("numba.np.arraymath")
            if getattr(arraymath, "ensure_blas", None) is ensure_blas_found:
                arraymath.ensure_blas = original


def _cython_blas_installed():
    """Whether ``scipy.linalg.cython_blas`` is installed: its extension file in SciPy's folder (nothing imported
    but ``scipy``'s top, which numba's own import has imported already)."""
    try:
        spec = importlib.util.find_spec("scipy")
    except (ImportError, ValueError):
        return False
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            if os.path.isfile(os.path.join(folder, "linalg", "cython_blas" + suffix)):
                return True
    return False


KERNEL_CACHE_FOLDER = "tetherlib-kernels"
"""The folder, under ``NUMBA_CACHE_DIR`` or numba's per-user cache folder, of the dispatchers :func:`kernel_cache`
caches (the same for every copy of the package)."""

SHIPPED_KERNELS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "kernels")
"""The package's own numba cache files (``tetherlib/data/kernels``): the dispatcher of the first default map, as
:func:`kernel_cache` files it, compiled on the development machine by ``tools/ship_kernels.py``.  Where a dispatcher
is not in the cache, :func:`kernel_cache` copies its shipped files there and loads them if numba's index takes
them: the same sources (the file name has their digest, the index its stamp), numba's version, Python's, and the
CPU's name and features.  On any other CPU the map compiles as before.  ``TETHERLIB_SHIPPED_KERNELS=0`` turns this
off (the benchmarks of the compile itself)."""


def shipped_kernels_enabled():
    """Whether :func:`kernel_cache` may take the package's own cache files (``TETHERLIB_SHIPPED_KERNELS`` is not 0)."""
    return os.environ.get("TETHERLIB_SHIPPED_KERNELS", "1").strip() != "0"


def _copy_shipped(cache_path, index_name):
    """Copy the shipped index ``index_name`` and its data files into ``cache_path`` if they are there and the cache
    has no index of that name; whether it did.  Each file is written to a temporary name and renamed, the index
    last, so a process reading the cache meanwhile sees all of them or none."""
    shipped_index = os.path.join(SHIPPED_KERNELS, index_name)
    if not shipped_kernels_enabled() or not os.path.isfile(shipped_index) or os.path.exists(
            os.path.join(cache_path, index_name)):
        return False
    stem = index_name[:-len(".nbi")]
    names = [name for name in os.listdir(SHIPPED_KERNELS) if name.startswith(stem + ".") and name.endswith(".nbc")]
    for name in names + [index_name]:
        temporary = os.path.join(cache_path, f".{name}.{os.getpid()}.tmp")
        try:
            with open(os.path.join(SHIPPED_KERNELS, name), "rb") as source, open(temporary, "wb") as target:
                target.write(source.read())
            os.replace(temporary, os.path.join(cache_path, name))
        except OSError:  # a full disk, a folder that cannot be written: numba compiles (and says why it cannot save)
            with contextlib.suppress(OSError):
                os.remove(temporary)
            return False
    return True


def kernel_cache(py_func, stamp):
    """A numba cache for the dispatcher of ``py_func`` whose files are found by every copy of the same sources, or
    None where numba's cache classes are not as expected (then ``cache=True`` as usual).

    numba's own locators file a function's cache under the absolute path of its source folder (in that folder's
    ``__pycache__``, or a subfolder of ``NUMBA_CACHE_DIR`` or of numba's per-user cache folder named for the path),
    and stamp it with that one file's digest.  Here, in numba's order: with ``NUMBA_CACHE_DIR`` set,
    ``$NUMBA_CACHE_DIR/tetherlib-kernels``; else the source folder's ``__pycache__`` (as numba); where that cannot
    be written, ``tetherlib-kernels`` in numba's per-user cache folder (e.g. ``~/.cache/numba``).  In each the
    index's source stamp is ``stamp`` (the caller's digest of every source compiled into the dispatcher) in place of
    numba's; numba's index key adds the signature, the function's bytecode, the CPU's name and features and numba's
    version, and the file name the function's qualified name and Python's version: two copies share a compiled
    dispatcher only when all of those are equal.  A dispatcher the cache lacks is looked for among the package's
    own (:data:`SHIPPED_KERNELS`), under the same rules.
    """
    try:
        from numba.core import caching
    except ImportError:
        return None
    needed = ("FunctionCache", "CompileResultCacheImpl", "_CacheLocator")
    if not all(isinstance(getattr(caching, name, None), type) for name in needed) or not isinstance(
            getattr(caching.CompileResultCacheImpl, "_locator_classes", None), list):
        return None

    class Shared(caching._CacheLocator):
        """A folder of the caches of this package's dispatchers, the stamp the caller's digest."""

        def __init__(self, py_func, py_file, folder):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = folder

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return stamp

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def folder(cls, py_file):
            raise NotImplementedError

        @classmethod
        def from_function(cls, py_func, py_file):
            folder = cls.folder(py_file)
            if not folder or not os.path.exists(py_file):
                return None
            self = cls(py_func, py_file, folder)
            try:
                self.ensure_cache_path()
            except OSError:
                return None
            return self

    class UserProvided(Shared):
        @classmethod
        def folder(cls, py_file):
            from numba.core import config

            return config.CACHE_DIR and os.path.join(config.CACHE_DIR, KERNEL_CACHE_FOLDER)

    class InTree(Shared):
        @classmethod
        def folder(cls, py_file):
            return os.path.join(os.path.dirname(py_file), "__pycache__")

    class UserWide(Shared):
        @classmethod
        def folder(cls, py_file):
            from numba.misc.appdirs import AppDirs

            return os.path.join(AppDirs(appname="numba", appauthor=False).user_cache_dir, KERNEL_CACHE_FOLDER)

    implementation = type("KernelCacheImpl", (caching.CompileResultCacheImpl,),
                          {"_locator_classes": [UserProvided, InTree, UserWide]})

    class KernelCache(caching.FunctionCache):
        _impl_class = implementation

        def load_overload(self, sig, target_context):
            """numba's, its implementations loaded first without ``scipy.linalg`` (:func:`registries_loaded`): the
            first thing a dispatcher does when it compiles, whoever calls it; then, if that found nothing, the
            package's own files of the dispatcher (:data:`SHIPPED_KERNELS`), if numba's index takes them."""
            registries_loaded()
            found = super().load_overload(sig, target_context)
            index_name = getattr(getattr(self, "_cache_file", None), "_index_name", None)
            if found is None and isinstance(index_name, str) and _copy_shipped(self._cache_path, index_name):
                found = super().load_overload(sig, target_context)
            return found

    return KernelCache(py_func)
