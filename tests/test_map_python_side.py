"""A map's Python side: the memoised options and grid, and the helper threads of the batch kernel."""

import math
import threading

import numpy as np
import pytest

import tetherlib
from tetherlib.core import batch
from tetherlib.core.equations import LINEAR
from tetherlib.core.grid import attitude_angles, reduce_grid, reduced_square_grid
from tetherlib.options import Options, cached_options

SETTINGS = dict(rtol=1e-6, atol=1e-9, initial_length=1e-5, max_steps=100_000, formulation="cartesian",
                gravity="linear", length_ratio=None, mass_fraction=None, tether_mass_ratio=0.0, drag=0.0,
                step_deg=5.0, use_symmetry=True, engine="cpu", eccentricity=0.0, true_anomaly_deg=0.0)


def test_cached_options_are_the_options_of_those_settings():
    first = cached_options(**SETTINGS)
    assert first == Options(**SETTINGS)
    assert cached_options(**SETTINGS) is first  # memoised
    # by type as well as value: 1e-9 and a numpy float are other keys, True is not 1
    assert cached_options(**{**SETTINGS, "atol": np.float64(1e-9)}) == first
    assert cached_options(**{**SETTINGS, "max_steps": 100}) != first


def test_negative_zero_is_kept_not_taken_for_zero():
    cached_options(**SETTINGS)  # 0.0 memoised
    options = cached_options(**{**SETTINGS, "drag": -0.0})
    assert math.copysign(1.0, options.drag) == -1.0  # as Options(drag=-0.0) keeps it


@pytest.mark.parametrize("name, value", [("rtol", 0.5), ("drag", -1.0), ("step_deg", 7.0), ("use_symmetry", 1),
                                         ("max_steps", 1.0e5), ("gravity", "newton")])
def test_bad_settings_give_the_options_error_every_time(name, value):
    with pytest.raises(ValueError) as expected:
        Options(**{**SETTINGS, name: value})
    for _ in range(2):
        with pytest.raises(ValueError) as got:
            cached_options(**{**SETTINGS, name: value})
        assert str(got.value) == str(expected.value)


def test_the_memory_budget_is_checked_at_every_call(monkeypatch):
    cached_options(**{**SETTINGS, "step_deg": 0.5})  # memoised under the default budget
    monkeypatch.setenv("TETHERLIB_MEMORY_BUDGET_GIB", "1e-6")
    with pytest.raises(ValueError) as expected:
        Options(**{**SETTINGS, "step_deg": 0.5})
    with pytest.raises(ValueError) as got:
        cached_options(**{**SETTINGS, "step_deg": 0.5})
    assert str(got.value) == str(expected.value) and "TETHERLIB_MEMORY_BUDGET_GIB" in str(got.value)


def test_the_memoised_grid_is_the_reduced_grid_with_its_radians():
    for step, use_symmetry, fold in ((5.0, True, True), (10.0, True, False), (15.0, False, True)):
        angles = attitude_angles(step)
        fresh = reduce_grid(angles, angles, use_symmetry=use_symmetry, fold=fold)
        grid = reduced_square_grid(step, use_symmetry, fold)
        assert reduced_square_grid(step, use_symmetry, fold) is grid
        for name in ("pitch_deg", "roll_deg", "task_pitch_deg", "task_roll_deg", "source", "weight"):
            np.testing.assert_array_equal(getattr(grid, name), getattr(fresh, name), strict=True)
        pitch, roll = grid.task_radians
        np.testing.assert_array_equal(pitch, np.radians(fresh.task_pitch_deg), strict=True)
        np.testing.assert_array_equal(roll, np.radians(fresh.task_roll_deg), strict=True)
        assert not (pitch.flags.writeable or roll.flags.writeable or grid.task_parameter.flags.writeable)
        assert grid.task_parameter.dtype == np.int64 and not grid.task_parameter.any()


def _batch(count=300):
    rng = np.random.default_rng(33)
    inputs = (np.array([1.8332, 0.6]), np.array([2.1891, 0.05]), np.zeros(2), rng.integers(0, 2, count),
              rng.uniform(-1.5, 1.5, count), rng.uniform(0.0, 1.5, count))
    outputs = (np.empty(count), np.empty(count, np.int8), np.empty(count, np.int64), np.empty(count),
               np.empty((count, 6)))
    return inputs, outputs


def _deploy(inputs, outputs):
    batch.deploy_many(*inputs, 1e-5, 1e-6, 1e-9, 100_000, LINEAR, 0.0, 0.5, 0.0, 0.0, 0.0, 0, *outputs)


def test_an_error_on_a_helper_thread_reaches_the_caller_and_the_helpers_go_on(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    inputs, serial = _batch()
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    _deploy(inputs, serial)
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    real = batch.deploy_range_for(LINEAR)

    def failing_on_helpers(*arguments):
        if threading.current_thread() is not threading.main_thread():
            raise ZeroDivisionError("on a helper")
        return real(*arguments)

    monkeypatch.setattr(batch, "deploy_range_for", lambda model: failing_on_helpers)
    with pytest.raises(ZeroDivisionError, match="on a helper"):
        _deploy(*_batch())
    monkeypatch.setattr(batch, "deploy_range_for", lambda model: real)
    inputs, outputs = _batch()
    _deploy(inputs, outputs)
    for got, want in zip(outputs, serial):
        np.testing.assert_array_equal(got, want, strict=True)


def test_batches_from_several_python_threads_take_turns_with_the_serial_bits(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    inputs, serial = _batch()
    _deploy(inputs, serial)
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    results, errors = [], []

    def run():
        try:
            for _ in range(5):
                outputs = _batch()[1]
                _deploy(inputs, outputs)
                results.append(outputs)
        except BaseException as error:  # noqa: B036
            errors.append(error)

    threads = [threading.Thread(target=run) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors and len(results) == 15
    for outputs in results:
        for got, want in zip(outputs, serial):
            np.testing.assert_array_equal(got, want, strict=True)


def test_a_map_on_two_threads_has_the_bits_of_one(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    one = tetherlib.deployment_map(1.8332, 2.1891, rtol=1e-6, atol=1e-9)
    monkeypatch.setattr(batch, "thread_count", lambda: 2)
    two = tetherlib.deployment_map(1.8332, 2.1891, rtol=1e-6, atol=1e-9)
    for name in ("final_length", "outcome", "steps", "duration", "end_pitch_deg", "end_roll_rate"):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name), strict=True)
