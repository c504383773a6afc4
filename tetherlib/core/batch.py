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
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import config, njit
from numba.extending import is_jitted
from numba.types import Array, float64, int8, int64, none

from . import stepper
from .equations import ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL
from .kernel import (FLOATS, STATES, cached_njit, first_call, is_kernel, kernel, make_kernel, python_function,
                     uncompiled)
from .rebuild import global_names, rebuild
from .stepper import deploy

TRAJECTORIES_PER_THREAD = 64
"""Fewer trajectories than this per thread are not worth a thread's start-up (~20 µs a call)."""

SLICES_PER_THREAD = 4
"""Large batches are cut into up to this many slices per thread, handed out as threads finish (load balance)..."""
TRAJECTORIES_PER_SLICE = 1024
"""... of at least this many trajectories each (a map, 684 trajectories, is one slice per thread)."""


_IN, _IN_INDEX = Array(float64, 1, "C", readonly=True), Array(int64, 1, "C", readonly=True)  # writable ones convert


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


@njit(nogil=True)  # not cached: maps run its copies of deploy_range_for
def deploy_range(first, stride, lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length,
                 rtol, atol, max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly,
                 event_checks, no_times, no_states, final_length, outcome, steps, final_time, end_state):
    """Trajectories ``first, first + stride, …`` of :func:`deploy_many` (same arguments), without the GIL.

    ``no_times``, ``no_states``: empty arrays, shapes (0,) and (0, 6), for :func:`~tetherlib.core.stepper.deploy`'s
    record of the steps (none); made in Python, which spares the first run compiling ``np.empty``.
    """
    for k in range(first, task_parameter.shape[0], stride):
        deploy_one(k, lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol,
                   max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks,
                   no_times, no_states, final_length, outcome, steps, final_time, end_state)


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
            built[function] = make_kernel(_rebuild_for(python, replacements, model), function.signature)
    return built[function]


def _rebuild_for(python, replacements, model):
    """:func:`~tetherlib.core.rebuild.rebuild`, the copy named for the model (its own entry in numba's cache)."""
    python = rebuild(python, replacements)
    python.__qualname__ = f"{python.__qualname__}_{MODEL_NAMES[model]}"
    return python


def deploy_range_for(model):
    """:func:`deploy_range` compiled for one model code: same arguments, same bits, built on first use.

    Its :func:`~tetherlib.core.stepper.deploy` and ``initial_step`` call the model's right-hand side
    (:data:`~tetherlib.core.stepper.RHS_OF_MODEL`) in place of ``_f``, which picks one by ``model`` at every
    stage (:func:`_for_model`).
    """
    if not is_jitted(deploy_range):  # NUMBA_DISABLE_JIT=1: plain Python, nothing to specialise
        return deploy_range
    with _by_model_lock:
        if model not in _by_model:
            python = _rebuild_for(deploy_range.py_func, {"deploy_one": _for_model(deploy_one, model, {})}, model)
            _by_model[model] = cached_njit(python, nogil=True, no_cfunc_wrapper=True)
        return _by_model[model]


_pool = (None, None, 0)
"""(process id, thread pool, its number of threads): started on first use, again in a forked child or for more threads."""
_pool_lock = threading.Lock()


def _thread_pool(workers):
    global _pool
    with _pool_lock:
        pid, pool, size = _pool
        if pool is None or pid != os.getpid() or size < workers:
            pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="tetherlib")
            _pool = (os.getpid(), pool, workers)
        return pool


def thread_count():
    """Threads :func:`deploy_many` uses: ``NUMBA_NUM_THREADS`` (numba's default: every core)."""
    return max(1, int(config.NUMBA_NUM_THREADS))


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
    arguments = (lp0, tension, drag, task_parameter, task_pitch, task_roll, float(initial_length), float(rtol),
                 float(atol), int(max_steps), int(model), float(length_ratio), float(mass_fraction),
                 float(tether_mass), float(eccentricity), float(anomaly), int(event_checks), np.empty(0), np.empty((0, 6)), final_length, outcome, steps,
                 final_time, end_state)
    deploy_range = deploy_range_for(int(model))
    if uncompiled(deploy_range):
        # Compiled (or loaded from numba's cache) here, by a call that integrates nothing, before any helper
        # starts: else whichever thread calls first compiles, and a compilation on a helper thread takes
        # markedly more page faults, hence system time.
        first_call(deploy_range, count, 1, *arguments)
    _run(deploy_range, arguments, count)


def _run(deploy_range, arguments, count):
    """:func:`deploy_many`'s trajectories, on as many threads as are worth it."""
    threads = min(thread_count(), count // TRAJECTORIES_PER_THREAD)
    if threads <= 1:
        deploy_range(0, 1, *arguments)
        return
    # Interleaved slices (neighbouring IPs cost alike, so every slice gets a fair share); a map has
    # one slice per thread, a large batch more, taken by whichever thread is free.
    slices = max(threads, min(threads * SLICES_PER_THREAD, count // TRAJECTORIES_PER_SLICE))
    handed_out = iter(range(slices))
    lock = threading.Lock()

    def work():
        while True:
            with lock:
                first = next(handed_out, None)
            if first is None:
                return
            deploy_range(first, slices, *arguments)

    helpers = [_thread_pool(threads - 1).submit(work) for _ in range(threads - 1)]
    work()
    for helper in helpers:
        helper.result()
