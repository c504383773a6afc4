"""The batch kernel (:mod:`tetherlib.core.batch`): any number of threads, the same bits as one trajectory at a time."""

import math

import numpy as np
import pytest

from tetherlib.core import batch
from tetherlib.core.equations import ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL
from tetherlib.core.stepper import FAILED, FULL, STOPPED, deploy

RNG = np.random.default_rng(20)
COUNT = 300
# Three parameter sets, trajectories in random order: stops, full deployments and (few steps) failures.
LP0 = np.array([1.8332, 1.2, 0.6])
TENSION = np.array([2.1891, 0.3, 0.05])
DRAG = np.array([0.0, 0.2, 0.0])
TASK_PARAMETER = RNG.integers(0, 3, COUNT)
TASK_PITCH = RNG.uniform(-math.pi / 2, math.pi / 2, COUNT)
TASK_ROLL = RNG.uniform(0.0, math.pi / 2, COUNT)


def run_batch(model, length_ratio, mass_fraction, event_checks, max_steps=100_000, tether_mass=0.0, orbit=(0.0, 0.0)):
    outputs = (np.empty(COUNT), np.empty(COUNT, np.int8), np.empty(COUNT, np.int64), np.empty(COUNT),
               np.empty((COUNT, 6)))
    batch.deploy_many(LP0, TENSION, DRAG, TASK_PARAMETER, TASK_PITCH, TASK_ROLL, 1e-5, 1e-6, 1e-9, max_steps,
                      model, length_ratio, mass_fraction, tether_mass, *orbit, event_checks, *outputs)
    return outputs


def one_at_a_time(model, length_ratio, mass_fraction, event_checks, max_steps=100_000, tether_mass=0.0,
                  orbit=(0.0, 0.0)):
    """The generic :func:`deploy` (the model chosen at every stage), one trajectory per call."""
    rows = []
    for k in range(COUNT):
        p = TASK_PARAMETER[k]
        result = deploy(LP0[p], TENSION[p], DRAG[p], TASK_PITCH[k], TASK_ROLL[k], 1e-5, 1e-6, 1e-9, math.inf,
                        max_steps, model, length_ratio, mass_fraction, tether_mass, *orbit, event_checks,
                        np.empty(0), np.empty((0, 6)))
        rows.append(result)
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows], np.int8),
            np.array([r[2] for r in rows], np.int64), np.array([r[3] for r in rows]),
            np.array([r[5] for r in rows]))


@pytest.mark.parametrize("threads, per_thread, per_slice", [(1, 64, 1024), (2, 64, 1024), (3, 10, 7), (4, 1, 1)])
@pytest.mark.parametrize("model, length_ratio, mass_fraction, event_checks",
                         [(LINEAR, 0.0, 0.5, 0), (SPHERICAL, 0.0, 0.5, 0), (EXACT, 0.05, 0.3, 0), (LINEAR, 0.0, 0.5, 3)])
def test_every_thread_count_gives_the_serial_bits(monkeypatch, threads, per_thread, per_slice, model,
                                                  length_ratio, mass_fraction, event_checks):
    monkeypatch.setattr(batch, "thread_count", lambda: threads)
    monkeypatch.setattr(batch, "TRAJECTORIES_PER_THREAD", per_thread)
    monkeypatch.setattr(batch, "TRAJECTORIES_PER_SLICE", per_slice)  # (3, 10, 7): 12 slices, (4, 1, 1): 16
    expected = one_at_a_time(model, length_ratio, mass_fraction, event_checks)
    actual = run_batch(model, length_ratio, mass_fraction, event_checks)
    for got, want in zip(actual, expected):
        np.testing.assert_array_equal(got, want, strict=True)
    assert {STOPPED, FULL} <= set(actual[1].tolist())  # the batch mixes outcomes


def test_the_massive_model_batch_gives_the_generic_bits(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    expected = one_at_a_time(MASSIVE, 0.0, 0.4, 0, tether_mass=0.3)
    for got, want in zip(run_batch(MASSIVE, 0.0, 0.4, 0, tether_mass=0.3), expected):
        np.testing.assert_array_equal(got, want, strict=True)


@pytest.mark.parametrize("model, length_ratio, mass_fraction", [(ECCENTRIC, 0.0, 0.5), (ECCENTRIC_EXACT, 0.05, 0.3)])
def test_the_eccentric_model_batches_give_the_generic_bits(monkeypatch, model, length_ratio, mass_fraction):
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    orbit = (0.1, 1.2)
    expected = one_at_a_time(model, length_ratio, mass_fraction, 0, orbit=orbit)
    for got, want in zip(run_batch(model, length_ratio, mass_fraction, 0, orbit=orbit), expected):
        np.testing.assert_array_equal(got, want, strict=True)
    circular = run_batch(EXACT if length_ratio else LINEAR, length_ratio, mass_fraction, 0)
    assert np.max(np.abs(expected[0] - circular[0])) > 1e-4  # the orbit is in there


def _reachable(function, seen=None):
    """Every kernel that ``function`` (a kernel or a dispatcher) can call, itself included (through its globals)."""
    from tetherlib.core.kernel import Kernel

    seen = set() if seen is None else seen
    if function not in seen:
        seen.add(function)
        python = function.py_func
        for name in python.__code__.co_names:
            if isinstance(callee := python.__globals__.get(name), Kernel):
                _reachable(callee, seen)
    return seen


def test_a_models_kernel_reaches_that_models_equations_only():
    """What the first default map compiles: the linear right-hand side, not the other three nor ``_f``."""
    from numba.core.dispatcher import Dispatcher

    from tetherlib.core import equations, stepper
    from tetherlib.core.kernel import Kernel

    generic = {d.py_func.__qualname__ for d in _reachable(batch.deploy_range)}
    assert {"_f", "rhs", "rhs_cartesian", "rhs_exact", "rhs_massive"} <= generic
    for model, own in ((LINEAR, "rhs_cartesian"), (EXACT, "rhs_exact"), (MASSIVE, "rhs_massive"), (SPHERICAL, "rhs")):
        compiled = batch.deploy_range_for(model)
        assert batch.deploy_range_for(model) is compiled  # built once
        below = _reachable(compiled) - {compiled}
        names = {function.py_func.__name__ for function in below}
        equations_of_motion = names & {"_f", "rhs", "rhs_cartesian", "rhs_exact", "rhs_massive"}
        assert equations_of_motion == {own}, (model, names)
        # ... with the very code of the generic kernels; the one dispatcher is the top (the rest compiles into it)
        assert isinstance(compiled, Dispatcher) and all(isinstance(function, Kernel) for function in below)
        rhs_code = {function.py_func.__code__ for function in below if function.py_func.__name__ == own}
        assert rhs_code == {getattr(equations, own).py_func.__code__}
        assert compiled.py_func.__code__ is batch.deploy_range.py_func.__code__
        # kernels that do not depend on the model are shared by all four
        assert stepper._locate in below and stepper._plus_times in below
    assert stepper.RHS_OF_MODEL.keys() == batch.MODEL_NAMES.keys()


def test_failed_runs_come_back_as_failed(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    final_length, outcome, steps, _, end_state = run_batch(LINEAR, 0.0, 0.5, 0, max_steps=10)
    failed = outcome == FAILED
    assert failed.any() and np.isnan(final_length[failed]).all() and np.isnan(end_state[failed]).all()
    np.testing.assert_array_equal(final_length, one_at_a_time(LINEAR, 0.0, 0.5, 0, max_steps=10)[0])


def test_the_thread_pool_is_started_again_in_a_forked_child(monkeypatch):
    pool = batch._thread_pool(1)
    assert batch._thread_pool(1) is pool
    monkeypatch.setattr(batch, "_pool", (-1, pool, 1))  # as a child of fork() finds it: the threads are gone
    assert batch._thread_pool(1) is not pool


def test_an_empty_batch_is_a_no_op():
    empty = (np.empty(0), np.empty(0, np.int8), np.empty(0, np.int64), np.empty(0), np.empty((0, 6)))
    batch.deploy_many(LP0, TENSION, DRAG, np.empty(0, np.int64), np.empty(0), np.empty(0), 1e-5, 1e-6, 1e-9,
                      100, LINEAR, 0.0, 0.5, 0.0, 0.0, 0.0, 0, *empty)


def test_a_first_batch_compiles_on_the_calling_thread_before_any_helper_starts(monkeypatch):
    """The first call integrates nothing (``first`` = the count), on the caller's thread, with the collector
    paused if that dispatcher has yet to compile; only then do the helpers start on their slices."""
    import gc
    import threading

    calls = []

    class Recording:  # deploy_range_for's dispatcher, as far as deploy_many sees it
        compiled = False

        def __call__(self, first, stride, *arguments):
            calls.append((first, stride, threading.current_thread() is threading.main_thread(), gc.isenabled()))
            self.compiled = True

    dispatcher = Recording()
    monkeypatch.setattr(batch, "deploy_range_for", lambda model: dispatcher)
    monkeypatch.setattr(batch, "uncompiled", lambda dispatcher: not dispatcher.compiled)
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    run_batch(LINEAR, 0.0, 0.5, 0)
    assert calls[0] == (COUNT, 1, True, False)
    assert sorted(call[:2] for call in calls[1:]) == [(0, 2), (1, 2)] and all(call[3] for call in calls[1:])
    calls.clear()
    run_batch(LINEAR, 0.0, 0.5, 0)  # compiled: no empty call
    assert sorted(call[:2] for call in calls) == [(0, 2), (1, 2)] and gc.isenabled()
