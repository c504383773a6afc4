"""Running the batch kernel for validated :class:`~tetherlib.options.Options`: the arrays it fills.

The kernels (:func:`tetherlib.core.batch.deploy_many`, or :func:`tetherlib.core.cuda.deploy_many_cuda` for
``engine="cuda"``) integrate many independent deployments, trajectory ``k`` from the IP
(``task_pitch[k]``, ``task_roll[k]``) with parameter set ``task_parameter[k]``; the options say how.
"""

import contextlib
from typing import NamedTuple

import numpy as np

from .core.batch import deploy_many
from .orbit import from_anomaly, release_speed


class Integrated(NamedTuple):
    """What :func:`integrate_tasks` (one entry per trajectory) and :func:`integrate_reduced` (one row per parameter
    set, one column per trajectory of the grid) return."""

    final_length: np.ndarray
    outcome: np.ndarray
    steps: np.ndarray
    final_time: np.ndarray
    """t̃ at the terminal event (the mean anomaly elapsed on an eccentric orbit)."""
    end_state: np.ndarray
    """Rotating-frame Cartesian state at the event (a last axis of 6; rates per unit t̃)."""


@contextlib.contextmanager
def kernel_errors(lp0, tension):
    """Turn an arithmetic exception inside a kernel into one line (defence in depth: the inputs were checked
    against :func:`tetherlib._validation.kernel_limits`, which rules out the known ones)."""
    try:
        yield
    except (ArithmeticError, SystemError) as error:
        cause = error.__cause__ or error.__context__ or error
        raise ValueError(f"lp0, tension: the integrator failed ({type(cause).__name__}: {cause}) at lp0 in "
                         f"[{np.min(lp0):g}, {np.max(lp0):g}], tension in [{np.min(tension):g}, {np.max(tension):g}]; "
                         "the inputs are outside the range it handles") from None


def integrate_tasks(lp0, tension, task_parameter, task_pitch_deg, task_roll_deg, options, event_checks=0):
    """Integrate trajectory ``k`` from the IP (``task_pitch_deg[k]``, ``task_roll_deg[k]``) with the pair
    (``lp0[i]``, ``tension[i]``), ``i = task_parameter[k]``, for every ``k``.

    ``lp0`` and ``tension`` are equal-length arrays of checked pairs (:meth:`Options.check_kernel_range`), each
    with the options' drag; ``event_checks`` is 0 for the library's event search, n ≥ 1 to see the stop only at
    n sign checks per step (:func:`tetherlib.core.stepper.deploy`).  Returns an :class:`Integrated` with one
    entry per trajectory.  On an eccentric orbit the kernels integrate in the true anomaly: the release speeds go
    in as dL̃/dν, the times and end states come out in t̃ (:mod:`tetherlib.orbit`).
    """
    return _integrate(lp0, tension, task_parameter, np.deg2rad(task_pitch_deg), np.deg2rad(task_roll_deg), options,
                      event_checks)


def _integrate(lp0, tension, task_parameter, task_pitch, task_roll, options, event_checks):
    """:func:`integrate_tasks` with the IPs in radians."""
    count = task_parameter.size
    final_length = np.empty(count)
    outcome = np.empty(count, dtype=np.int8)
    steps = np.empty(count, dtype=np.int64)
    final_time = np.empty(count)
    end_state = np.empty((count, 6))
    kernel = deploy_many
    if options.engine == "cuda":
        from .core.cuda import deploy_many_cuda as kernel
    speeds = lp0.astype(float)
    if options.eccentric:
        speeds = release_speed(speeds, *options.kernel_orbit)
    with kernel_errors(lp0, tension):
        kernel(speeds, tension.astype(float), np.full(lp0.size, options.drag), task_parameter,
               task_pitch, task_roll, options.initial_length, options.rtol,
               options.atol, options.max_steps, *options.kernel_model, *options.kernel_orbit, event_checks,
               final_length, outcome, steps, final_time, end_state)
    if options.eccentric:
        final_time, end_state = from_anomaly(*options.kernel_orbit, final_time, end_state)
    return Integrated(final_length, outcome, steps, final_time, end_state)


def integrate_reduced(lp0, tension, reduced, options, event_checks=0):
    """Run every distinct trajectory of the grid ``reduced`` (:meth:`Options.reduced_grid`) for every pair.

    ``lp0``, ``tension`` are equal-length arrays, one entry per pair; ``event_checks`` as for
    :func:`integrate_tasks`.  Returns an :class:`Integrated` whose arrays have shape ``(n_pairs, n_tasks)``.
    """
    n_sets = lp0.size
    n_tasks = reduced.task_pitch_deg.size
    task_pitch, task_roll = reduced.task_radians
    if n_sets == 1:  # a map: the grid's own read-only arrays
        run = _integrate(lp0, tension, reduced.task_parameter, task_pitch, task_roll, options, event_checks)
    else:
        run = _integrate(lp0, tension, np.repeat(np.arange(n_sets), n_tasks), np.tile(task_pitch, n_sets),
                         np.tile(task_roll, n_sets), options, event_checks)
    shape = (n_sets, n_tasks)
    return Integrated(run.final_length.reshape(shape), run.outcome.reshape(shape), run.steps.reshape(shape),
                      run.final_time.reshape(shape), run.end_state.reshape(shape + (6,)))
