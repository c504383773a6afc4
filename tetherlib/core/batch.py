"""Many independent deployments on all cores: the kernel behind every map and sweep.

:func:`deploy_range` is a serial numba loop over every ``stride``-th trajectory that releases the
GIL (``nogil``); :func:`deploy_many` runs one such slice per thread on a few Python threads.  Each
trajectory is independent of the others, so the results do not depend on the number of threads.
This replaces numba's ``prange``, whose parallel machinery costs seconds of compile time on the first
run and its OpenMP threads' spinning some CPU per map.

:func:`deploy_many` runs :func:`deploy_range_for` ``(model)``: the same code compiled once per model of the
equations of motion, on first use, with that model's right-hand side called directly where
:func:`~tetherlib.core.stepper.deploy` chooses one at every stage (:func:`~tetherlib.core.rebuild.rebuild`).
The results are the same bits; a map is faster, and the first one compiles only the model it uses.
It is the one numba dispatcher of a map: every kernel under it is compiled into it
(:mod:`~tetherlib.core.kernel`).  The generic :func:`deploy_one` (the model chosen at run time) is what
the CUDA engine rebuilds.
"""

import math
import os
import threading

import numpy as np
from numba import config, njit
from numba.extending import is_jitted
from numba.types import Array, float64, int8, int64, none

from . import _numba, stepper
from .equations import ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL
from .kernel import (FLOATS, STATES, cached_njit, first_call, is_kernel, kernel, make_kernel, python_function,
                     uncompiled)
from .lanes import INPUT as _IN
from .lanes import INPUT_INDEX as _IN_INDEX
from .lanes import INLINED_RIGHT_HAND_SIDES, VECTORISED, deploy_lanes, scratch
from .rebuild import global_names, rebuild
from .stepper import deploy

TRAJECTORIES_PER_THREAD = 64
"""Fewer trajectories than this per thread are not worth a thread's start-up (~20 µs a call)."""

SLICES_PER_THREAD = 4
"""Large batches are cut into up to this many slices per thread, handed out as threads finish (load balance)..."""
TRAJECTORIES_PER_SLICE = 1024
"""... of at least this many trajectories each (a map, 684 trajectories, is one slice per thread)."""




@kernel(none(int64, _IN, _IN, _IN, _IN_INDEX, _IN, _IN, float64, float64, float64, int64, int64, float64, float64,
             float64, float64, float64, int64, FLOATS, STATES, FLOATS, Array(int8, 1, "C"), Array(int64, 1, "C"),
             FLOATS, STATES))
def deploy_one(k, lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol, max_steps,
               model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks, no_times,
               no_states, final_length, outcome, steps, final_time, end_state):
    """Trajectory ``k`` of :func:`deploy_many`: its loop body, and one GPU thread of the CUDA engine."""
    p = task_parameter[k]
    result = deploy(lp0[p], tension[p], drag[p], task_pitch[k], task_roll[k], initial_length,
                    rtol, atol, math.inf, max_steps, model, length_ratio, mass_fraction, tether_mass,
                    eccentricity, anomaly, event_checks, no_times, no_states)
    final_length[k] = result[0]
    outcome[k] = result[1]
    steps[k] = result[2]
    final_time[k] = result[3]
    for i in range(6):
        end_state[k, i] = result[5][i]


deploy_range = deploy_lanes
"""The kernel of :func:`deploy_many`: trajectories ``first, first + stride, …``, :data:`~tetherlib.core.lanes.LANES`
at a time in SIMD lanes, without the GIL (:func:`tetherlib.core.lanes.deploy_lanes`; the same bits as
:func:`deploy_one` for each).

Its arguments: ``first, stride``, the scratch ``lanes, counters`` of one call
(:func:`~tetherlib.core.lanes.scratch`), then :func:`deploy_many`'s with ``no_times``, ``no_states`` (empty arrays,
shapes (0,) and (0, 6), made in Python, which spares the first run compiling ``np.empty``) after ``event_checks``.
"""


MODEL_NAMES = {SPHERICAL: "spherical", LINEAR: "linear", EXACT: "exact", MASSIVE: "massive", ECCENTRIC: "eccentric",
               ECCENTRIC_EXACT: "eccentric_exact"}
"""Model code → the suffix of its compiled functions' names (and of their files in numba's cache)."""

_by_model = {}
_by_model_lock = threading.Lock()


def _for_model(function, model, built):
    """The kernel ``function`` as the stepper of one model calls it, memoised in ``built``.

    ``_f`` becomes the model's right-hand side; a kernel that calls a rebuilt one is rebuilt
    (:func:`~tetherlib.core.rebuild.rebuild`) under its own name; the others (``_locate``, ``_crossing``, ...)
    are the very kernels :func:`deploy_one` calls.
    """
    if function is stepper._f:
        function = stepper.RHS_OF_MODEL[model]
    if function not in built:
        python = python_function(function)
        replacements = {}
        for name in global_names(python.__code__):
            callee = python.__globals__.get(name)
            if is_kernel(callee) and (rebuilt := _for_model(callee, model, built)) is not callee:
                replacements[name] = rebuilt
        built[function] = function
        if replacements:
            built[function] = make_kernel(_rebuild_for(python, replacements, model), function.signature,
                                          getattr(function, "always_inline", False))
    return built[function]


def _rebuild_for(python, replacements, model):
    """:func:`~tetherlib.core.rebuild.rebuild`, the copy named for the model (its own entry in numba's cache)."""
    python = rebuild(python, replacements)
    python.__qualname__ = f"{python.__qualname__}_{MODEL_NAMES[model]}"
    return python


def _inlined(function, model, deep=False):
    """An ``njit(inline="always")`` copy of the kernel ``function``: numba inlines it into its caller's code (the lane
    kernel's vectorised step attempt, :data:`~tetherlib.core.lanes.VECTORISED`).  The kernels it calls stay kernels,
    compiled with the caller's error model (:func:`~tetherlib.core._numba.compile_into`), which LLVM inlines where
    they are small; for a model of :data:`~tetherlib.core.lanes.INLINED_RIGHT_HAND_SIDES` its right-hand side ``_f``
    and, with ``deep``, every kernel are inlined too."""
    python = python_function(function)
    inline_rhs = model in INLINED_RIGHT_HAND_SIDES
    replacements = {name: _inlined(callee, model, True) for name in global_names(python.__code__)
                    if is_kernel(callee := python.__globals__.get(name)) and (deep or (inline_rhs and name == "_f"))}
    return njit(inline="always")(rebuild(python, replacements))


def deploy_range_for(model):
    """:func:`deploy_range` compiled for one model code: same arguments, same bits, built on first use.

    Its :func:`~tetherlib.core.stepper.deploy` and ``initial_step`` call the model's right-hand side
    (:data:`~tetherlib.core.stepper.RHS_OF_MODEL`) in place of ``_f``, which picks one by ``model`` at every
    stage (:func:`_for_model`).  It is compiled with the kernels' pipeline
    (:data:`~tetherlib.core._numba.KERNEL_COMPILER`: none of numba's passes for features it does not use).
    """
    if not is_jitted(deploy_range):  # NUMBA_DISABLE_JIT=1: plain Python, nothing to specialise
        return deploy_range
    with _by_model_lock:
        if model not in _by_model:
            python, built = deploy_range.py_func, {}
            replacements = {name: _for_model(callee, model, built) for name in global_names(python.__code__)
                            if is_kernel(callee := python.__globals__.get(name))}
            for name in VECTORISED:
                replacements[name] = _inlined(replacements[name], model)
            python = _rebuild_for(python, replacements, model)
            pipeline = {} if _numba.KERNEL_COMPILER is None else {"pipeline_class": _numba.KERNEL_COMPILER}
            _by_model[model] = cached_njit(python, nogil=True, no_cfunc_wrapper=True, error_model="numpy", _nrt=False,
                                           **pipeline)
        return _by_model[model]


class _Helper:
    """One persistent helper thread of :func:`deploy_many`, woken for each job by a lock of its own.

    A bare lock (a futex) hands a job over and back in about half the time of a
    :class:`~concurrent.futures.ThreadPoolExecutor`'s queue, condition and future, and the thread sleeps in
    between (no spinning).  :meth:`start` a job, then :meth:`join` it (which returns what the job raised).
    """

    def __init__(self, name):
        self._wake = threading.Lock()
        self._wake.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._job = None
        self._error = None
        self.broken = False
        """Whether a :meth:`join` was interrupted (the job may still be running: the helper is not reused)."""
        threading.Thread(target=self._serve, name=name, daemon=True).start()

    def _serve(self):
        while True:
            self._wake.acquire()
            job, self._job = self._job, None
            if job is None:  # stop()
                return
            try:
                job()
            except BaseException as error:  # noqa: B036 (re-raised on the caller's thread by join)
                self._error = error
            self._done.release()

    def start(self, job):
        self._job = job
        self._wake.release()

    def join(self):
        """Wait for the job; what it raised, or None."""
        try:
            self._done.acquire()
        except BaseException:  # a KeyboardInterrupt while the job runs
            self.broken = True
            raise
        error, self._error = self._error, None
        return error

    def stop(self):
        """End the thread (it is waiting for a job)."""
        self._wake.release()


class _Helpers:
    """The helper threads of :func:`deploy_many` (:class:`_Helper`), and the lock that gives them to one batch at a
    time (batches from several Python threads take turns, each on every core)."""

    def __init__(self, workers):
        self.helpers = [_Helper(f"tetherlib_{i}") for i in range(workers)]
        self.lock = threading.Lock()

    @property
    def broken(self):
        return any(helper.broken for helper in self.helpers)

    def stop(self):
        for helper in self.helpers:
            if not helper.broken:
                helper.stop()


_pool = (None, None, 0)
"""(process id, :class:`_Helpers`, their number of threads): started on first use, again in a forked child, for more
threads, or after an interrupted batch."""
_pool_lock = threading.Lock()


def _thread_pool(workers):
    global _pool
    with _pool_lock:
        pid, pool, size = _pool
        if pool is None or pid != os.getpid() or size < workers or pool.broken:
            if pool is not None and pid == os.getpid():
                with pool.lock:  # not while a batch uses them
                    pool.stop()
            pool = _Helpers(workers)
            _pool = (os.getpid(), pool, workers)
        return pool


def thread_count():
    """Threads :func:`deploy_many` uses: ``NUMBA_NUM_THREADS`` (numba's default: every core)."""
    return max(1, int(config.NUMBA_NUM_THREADS))


def _read_only(array):
    """``array``, or a read-only view of it: the kernel's inputs are always read-only arrays, so that maps (whose grid
    arrays are read-only), sweeps and attitude lists run one compiled specialisation of the lane kernel, not two
    (numba types a writable and a read-only array apart), and the shipped one serves them all."""
    if not array.flags.writeable:
        return array
    view = array.view()
    view.flags.writeable = False
    return view


def deploy_many(lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length,
                rtol, atol, max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly,
                event_checks, final_length, outcome, steps, final_time, end_state):
    """Integrate many independent deployments on :func:`thread_count` threads.

    Trajectory ``k`` uses parameter set ``task_parameter[k]`` (an index into
    ``lp0``, ``tension``, ``drag``) and the IP ``(task_pitch[k], task_roll[k])`` in
    radians; results go to ``final_length[k]``, ``outcome[k]``, ``steps[k]``, the time of the
    terminal event to ``final_time[k]`` and the Cartesian state there to ``end_state[k, :]`` (in the integrated
    variable: ν − ν₀ and d/dν for the eccentric models).  ``model``, ``length_ratio``, ``mass_fraction``,
    ``tether_mass``, ``eccentricity`` and ``anomaly`` (ν₀, rad) select the equations and ``event_checks`` is 0 for
    the library's event search (see :func:`tetherlib.core.stepper.deploy`).  Arrays must be contiguous, of float64
    (``task_parameter`` int64, ``outcome`` int8, ``steps`` int64).
    """
    count = task_parameter.shape[0]
    lp0, tension, drag, task_parameter, task_pitch, task_roll = (
        _read_only(array) for array in (lp0, tension, drag, task_parameter, task_pitch, task_roll))
    arguments = (lp0, tension, drag, task_parameter, task_pitch, task_roll, float(initial_length), float(rtol),
                 float(atol), int(max_steps), int(model), float(length_ratio), float(mass_fraction),
                 float(tether_mass), float(eccentricity), float(anomaly), int(event_checks), np.empty(0), np.empty((0, 6)), final_length, outcome, steps,
                 final_time, end_state)
    deploy_range = deploy_range_for(int(model))
    if uncompiled(deploy_range):
        # Compiled (or loaded from numba's cache) here, by a call that integrates nothing, before any helper
        # starts: else whichever thread calls first compiles, and a compilation on a helper thread takes
        # markedly more page faults, hence system time.
        first_call(deploy_range, count, 1, *(part[0] for part in scratch(1)), *arguments)
    _run(deploy_range, arguments, count)


def _run(deploy_range, arguments, count):
    """:func:`deploy_many`'s trajectories, on as many threads as are worth it."""
    threads = min(thread_count(), count // TRAJECTORIES_PER_THREAD)
    if threads <= 1:
        deploy_range(0, 1, *(part[0] for part in scratch(1)), *arguments)
        return
    # Interleaved slices (neighbouring IPs cost alike, so every slice gets a fair share); a map has
    # one slice per thread, a large batch more, taken by whichever thread is free.
    slices = max(threads, min(threads * SLICES_PER_THREAD, count // TRAJECTORIES_PER_SLICE))
    handed_out = iter(range(slices))
    lock = threading.Lock()
    lanes, counters = scratch(slices)

    def work():
        while True:
            with lock:
                first = next(handed_out, None)
            if first is None:
                return
            deploy_range(first, slices, lanes[first], counters[first], *arguments)

    pool = _thread_pool(threads - 1)
    with pool.lock:
        helpers = pool.helpers[:threads - 1]
        for helper in helpers:
            helper.start(work)
        try:
            work()
        finally:
            errors = [error for helper in helpers if (error := helper.join()) is not None]
        if errors:
            raise errors[0]
