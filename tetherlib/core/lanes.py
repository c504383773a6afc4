"""The lane kernel: :data:`LANES` deployments advanced together, so that the CPU's vector units do their arithmetic.

A map is hundreds of independent trajectories of a dozen steps each.  :func:`deploy_lanes` keeps :data:`LANES`
of them in flight in a structure of arrays, ``lanes[row + j]`` (row: a component of a lane's state, stage or
controller; ``j``: the lane), and takes every lane through one step attempt at a time:

* the step attempt itself -- six stage evaluations of the right-hand side, the stage sums, the solution, the
  error estimate and its norm, :func:`~tetherlib.core.stepper._attempt` -- for all lanes at once: the same scalar
  code for each lane in a loop over the lanes without a branch, which LLVM's loop vectoriser turns into one vector
  instruction per operation for four lanes (float64 on AVX2: ``vmulpd``, ``vaddpd``, ``vdivpd``, ``vsqrtpd`` on
  ``ymm`` registers), two of them for the :data:`LANES`;
* the controller's power of every lane's error norm, ``error_norm ** -0.2``, in vector arithmetic too
  (:func:`~tetherlib.core.fifth_root.power_of_error`, libm's ``pow`` to the bit where it vouches for its value;
  the lane calls ``pow`` where it does not);
* the rest, one lane at a time: the step-size controller, the step limit and underflow checks,
  the event search on an accepted step (:func:`~tetherlib.core.stepper._step_event`), a finished trajectory's
  results, and the start of the slice's next trajectory in the lane that finished (:func:`_refill`).  A lane
  with no trajectory left is masked: its column is still computed, and its results are never read.

Every lane does exactly the operations of the scalar stepper :func:`~tetherlib.core.stepper.deploy`, in the
same order, from the same kernels (``_start``, ``_attempt``, ``_shrunk_step``, ``_grown_step``,
``_step_event``): numba asks LLVM for no fast math, so it contracts nothing into FMA and reorders nothing, and a
packed IEEE operation gives each lane the bits of the scalar one.  The controller's power is the one operation
computed otherwise, to the bits of libm's ``pow`` wherever that errs by at most 0.54 ulp, as glibc's does (since
2.28; :mod:`~tetherlib.core.fifth_root`).  Final lengths, outcomes, step counts, event times and end states are
therefore the scalar kernel's bit for bit (``tests/test_lanes.py``).

:func:`deploy_lanes` has the arguments of :func:`tetherlib.core.batch.deploy_range` and two more, its scratch
(``lanes``, ``counters``: :func:`scratch`); :mod:`~tetherlib.core.batch` compiles it once per model, the model's
right-hand side in place of ``_f``.  The scalar stepper remains for single trajectories and the CUDA engine.
"""

import numpy as np
from numba import njit
from numba.types import Array, boolean, float64, int8, int64, none

from .equations import ECCENTRIC, ECCENTRIC_EXACT, MASSIVE, SPHERICAL
from .kernel import FLOATS, STATE, STATES, kernel
from .fifth_root import power_of_error
from .stepper import (ATTEMPT, FAILED, ORBIT_ARGS, _attempt, _event_suspected, _grown_step, _power, _shrunk_step, _start,
                      _step_event, _step_underflows, cartesian_from_spherical)

LANES = 8
"""Trajectories in flight together: the float64 lanes of two AVX2 vector registers (256 bits each).  Eight rather
than four, with the controller's power in vector arithmetic: a map takes about 4 % less CPU (``docs/lanes.md``)."""

# ``lanes`` (float64, ROWS × LANES values) holds rows of LANES values, one per lane, ``lanes[row + j]`` for lane
# ``j``; a 6-vector takes six rows, component i at ``row + i * LANES``.  The rows' offsets (row number × LANES) are
# constants, so that the compiler sees which reads and writes of a step attempt cannot overlap.
Y, K1, T, H, TENSION, DRAG = (LANES * row for row in (0, 6, 12, 13, 14, 15))
"""The state at the lane's time, its derivative, the time, the step size, T̃₀ and k̃ of the lane's trajectory."""
Y_NEW, K3, K4, K5, K6, K7, ERROR, FINITE, SEARCH = (LANES * row for row in (16, 22, 28, 34, 40, 46, 52, 53, 54))
"""What the last attempt gave (:data:`~tetherlib.core.stepper.ATTEMPT`; FINITE is 1.0 or 0.0) and whether the step,
if accepted, is to be searched for an event (1.0 or 0.0, :func:`~tetherlib.core.stepper._event_suspected`)."""
POWER, VOUCHED = (LANES * row for row in (55, 56))
"""The controller's power of the error norm and whether it is vouched for (1.0 or 0.0; else the lane calls
:func:`~tetherlib.core.stepper._power`): :func:`~tetherlib.core.fifth_root.power_of_error`."""
ROWS = 57
# The rows of ``counters`` (int64, shape (COUNTERS, LANES)).
TASK, ACCEPTED, ATTEMPTS, REJECTED = 0, 1, 2, 3
"""The lane's trajectory (−1: none, the lane is masked), its accepted steps and attempts, whether the last was
rejected (1) or not (0)."""
COUNTERS = 4
NAN_STATE = (np.nan, np.nan, np.nan, np.nan, np.nan, np.nan)
"""The end state of a failed run."""

LANE_FLOATS, LANE_COUNTERS = Array(float64, 1, "C"), Array(int64, 2, "C")
INPUT, INPUT_INDEX = Array(float64, 1, "C", readonly=True), Array(int64, 1, "C", readonly=True)
"""Read-only contiguous arrays (writable ones convert)."""


CACHE_LINE = 64
"""Bytes in a cache line of the CPUs this runs on (x86-64, ARM64)."""


def scratch(slices):
    """The scratch of ``slices`` calls of :func:`deploy_lanes` at a time: ``(lanes, counters)``, index 0 one per call.

    Each call's rows are followed by a cache line's worth of padding, so that no cache line holds two calls' scratch:
    threads working on neighbouring slices never write to one line (which would bounce it between their cores at
    every step: false sharing), wherever numpy puts the arrays.
    """
    floats = np.empty((slices, ROWS * LANES + CACHE_LINE // 8))[:, :ROWS * LANES]
    counters = np.empty((slices, COUNTERS + CACHE_LINE // (8 * LANES), LANES), np.int64)[:, :COUNTERS]
    return floats, counters


@kernel(STATE(LANE_FLOATS, int64, int64))
def _column(lanes, row, j):
    """The 6-vector in rows ``row … row + 5`` of lane ``j``."""
    at = row + j
    return (lanes[at], lanes[at + LANES], lanes[at + 2 * LANES], lanes[at + 3 * LANES], lanes[at + 4 * LANES],
            lanes[at + 5 * LANES])


@kernel(none(LANE_FLOATS, int64, int64, STATE))
def _put_column(lanes, row, j, vector):
    """Write the 6-vector ``vector`` to rows ``row … row + 5`` of lane ``j``."""
    for i in range(6):
        lanes[row + i * LANES + j] = vector[i]


@kernel(none(LANE_FLOATS, int64, boolean, int64, ATTEMPT))
def _put_attempt(lanes, j, cartesian, event_checks, attempt):
    """Write what :func:`~tetherlib.core.stepper._attempt` gave for lane ``j`` to its rows, and whether the step is
    to be searched for an event."""
    y_new, k3, k4, k5, k6, k7, error_norm, finite = attempt
    search = _event_suspected(_column(lanes, Y, j), _column(lanes, K1, j), y_new, k7, cartesian, event_checks)[3]
    lanes[SEARCH + j] = 1.0 if search else 0.0
    _put_column(lanes, Y_NEW, j, y_new)
    _put_column(lanes, K3, j, k3)
    _put_column(lanes, K4, j, k4)
    _put_column(lanes, K5, j, k5)
    _put_column(lanes, K6, j, k6)
    _put_column(lanes, K7, j, k7)
    lanes[ERROR + j] = error_norm
    lanes[FINITE + j] = 1.0 if finite else 0.0


VECTORISED = ("_attempt", "_put_attempt")
"""The kernels of :func:`deploy_lanes`'s step attempt of all lanes, which its per-model copies take inlined.

:func:`tetherlib.core.batch.deploy_range_for` replaces each by an ``njit(inline="always")`` copy, so that numba
inlines the attempt into the loop over the lanes (LLVM inlines small kernels itself, not this one, nor the large
right-hand sides of :data:`INLINED_RIGHT_HAND_SIDES`, which numba inlines too); the lane kernel
and every kernel compiled into it have its error model (``"numpy"``: a division by zero gives ±∞ or NaN, where
numba's default would test every divisor and raise): the loop body is then straight code without a call or a
branch to an exception, which LLVM's loop vectoriser turns into vector instructions, one per operation for all
lanes.
"""


INLINED_RIGHT_HAND_SIDES = (MASSIVE, ECCENTRIC, ECCENTRIC_EXACT)
"""Models whose right-hand side is too large for LLVM to inline into the attempt (six calls of it): numba inlines it
(the eccentric ones with their straight-line :func:`~tetherlib.core.equations.orbit_phase`, so that they vectorise).
Inlining costs compile time (numba copies and types it again at each call), so the others are left to LLVM."""


@kernel(int64(LANE_FLOATS, LANE_COUNTERS, int64, int64, int64, INPUT, INPUT, INPUT, INPUT_INDEX, INPUT, INPUT,
              float64, float64, float64, *ORBIT_ARGS))
def _refill(lanes, counters, j, following, stride, lp0, tension, drag, task_parameter, task_pitch, task_roll,
            initial_length, rtol, atol, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    """Start trajectory ``following`` in lane ``j`` (or mask the lane if there is none left); the next one's index."""
    if following >= task_parameter.shape[0]:
        counters[TASK, j] = -1
        return following
    k = following
    p = task_parameter[k]
    y, k1, h = _start(lp0[p], tension[p], drag[p], task_pitch[k], task_roll[k], initial_length, rtol, atol, model,
                      length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    _put_column(lanes, Y, j, y)
    _put_column(lanes, K1, j, k1)
    lanes[T + j] = 0.0
    lanes[H + j] = h  # deploy_one's max_step is ∞, and min(h, ∞) is h
    lanes[TENSION + j] = tension[p]
    lanes[DRAG + j] = drag[p]
    counters[TASK, j] = k
    counters[ACCEPTED, j] = 0
    counters[ATTEMPTS, j] = 0
    counters[REJECTED, j] = 0
    return following + stride


@kernel(none(LANE_FLOATS, LANE_COUNTERS, int64, float64, int64, float64, STATE, boolean, FLOATS,
             Array(int8, 1, "C"), Array(int64, 1, "C"), FLOATS, STATES))
def _finish(lanes, counters, j, length, result, time, state, cartesian, final_length, outcome, steps, final_time,
            end_state):
    """Write lane ``j``'s trajectory's results (``state`` in the integrated form) to row ``counters[TASK, j]``."""
    k = counters[TASK, j]
    final_length[k] = length
    outcome[k] = result
    steps[k] = counters[ACCEPTED, j]
    final_time[k] = time
    end = state if cartesian else cartesian_from_spherical(state)
    for i in range(6):
        end_state[k, i] = end[i]


@njit(nogil=True)  # not cached: maps run its copies, one per model (tetherlib.core.batch.deploy_range_for)
def deploy_lanes(first, stride, lanes, counters, lp0, tension, drag, task_parameter, task_pitch, task_roll,
                 initial_length, rtol, atol, max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity,
                 anomaly, event_checks, no_times, no_states, final_length, outcome, steps, final_time, end_state):
    """Trajectories ``first, first + stride, …`` of :func:`~tetherlib.core.batch.deploy_many`, :data:`LANES` at a time.

    Parameters
    ----------
    first, stride : int
        The slice of the trajectories to integrate.
    lanes, counters : arrays, shapes (ROWS, LANES) float64 and (COUNTERS, LANES) int64
        Scratch (:func:`scratch`), one pair per concurrent call; their contents on entry do not matter.
    lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol, max_steps, model, \
length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks
        As :func:`~tetherlib.core.batch.deploy_many`.
    no_times, no_states : arrays, shapes (0,) and (0, 6)
        Unused (the signature of :func:`~tetherlib.core.batch.deploy_range`).
    final_length, outcome, steps, final_time, end_state : arrays
        The results, row ``k`` for trajectory ``k``, as :func:`~tetherlib.core.stepper.deploy` gives them with
        ``max_step`` = ∞ and nothing recorded.
    """
    cartesian = model != SPHERICAL
    orbit = (model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    tasks = (lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol)
    results = (final_length, outcome, steps, final_time, end_state)
    following = first
    for j in range(LANES):
        following = _refill(lanes, counters, j, following, stride, *tasks, *orbit)
    while True:
        running = 0
        for j in range(LANES):  # the step limit and the underflow check, before the attempt as in deploy
            while counters[TASK, j] >= 0 and (counters[ATTEMPTS, j] >= max_steps
                                              or _step_underflows(lanes[T + j], lanes[H + j])):
                _finish(lanes, counters, j, np.nan, FAILED, lanes[T + j], NAN_STATE, True, *results)
                following = _refill(lanes, counters, j, following, stride, *tasks, *orbit)
            if counters[TASK, j] >= 0:
                counters[ATTEMPTS, j] += 1
                running += 1
        if running == 0:
            return
        # The step attempt of every lane, masked ones too (their results are not read): vector code.
        for j in range(LANES):
            _put_attempt(lanes, j, cartesian, event_checks, _attempt(_column(lanes, Y, j), _column(lanes, K1, j), lanes[T + j], lanes[H + j],
                                            lanes[TENSION + j], lanes[DRAG + j], rtol, atol, model, length_ratio,
                                            mass_fraction, tether_mass, eccentricity, anomaly))
        for j in range(LANES):  # the controller's powers of the error norms: vector code too
            lanes[POWER + j], lanes[VOUCHED + j] = power_of_error(lanes[ERROR + j])
        for j in range(LANES):
            if counters[TASK, j] < 0:
                continue
            h, error_norm, finite = lanes[H + j], lanes[ERROR + j], lanes[FINITE + j] != 0.0
            power = lanes[POWER + j] if lanes[VOUCHED + j] != 0.0 else _power(error_norm)
            if not finite or error_norm >= 1.0:
                lanes[H + j] = _shrunk_step(h, power, finite)
                counters[REJECTED, j] = 1
                continue
            counters[ACCEPTED, j] += 1
            if lanes[SEARCH + j] != 0.0:
                sigma, length, result, state = _step_event(
                    _column(lanes, Y, j), h, _column(lanes, K1, j), _column(lanes, K3, j), _column(lanes, K4, j),
                    _column(lanes, K5, j), _column(lanes, K6, j), _column(lanes, K7, j), _column(lanes, Y_NEW, j),
                    cartesian, event_checks)
                if sigma <= 1.0:
                    _finish(lanes, counters, j, length, result, lanes[T + j] + sigma * h, state, cartesian, *results)
                    following = _refill(lanes, counters, j, following, stride, *tasks, *orbit)
                    continue
            lanes[T + j] += h
            _put_column(lanes, Y, j, _column(lanes, Y_NEW, j))
            _put_column(lanes, K1, j, _column(lanes, K7, j))
            lanes[H + j] = _grown_step(h, error_norm, power, counters[REJECTED, j] != 0)
            counters[REJECTED, j] = 0
